"""The route-following policy every method shares: KiteRunner, its ablations and the baselines differ only in their
planner (what proposes candidate trajectories, and whose temporal-distance head localises along the route) and in
how they choose among the candidates.

Each control step: the GPS/compass pose estimate; the camera frame kept at the rate the planner was trained at;
stuck detection (the view barely changes while the plan drives forward: turn on the spot and route around the
edge). Each planning cycle (every `plan_period_s`): localisation along the VLP route (`RouteFollower`), arrival,
turning on the spot towards a subgoal far off the heading, then the planner's request: the recent frames, the
subgoal image and (for a planner that uses it) the subgoal's offset from the GPS/compass estimate. `act_batch`
gathers the requests of every trial in lockstep and makes one batched planner call per planner. The chosen
candidate is tracked until the next plan: the action is its point `track_m` of arc length ahead.
"""

from __future__ import annotations

import functools
import math
import time
from abc import abstractmethod
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol, Sequence

import numpy as np
import torch
from pyproj import Transformer

from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.geo import to_robot_frame
from kiterunner.graph.graph import TopologicalGraph
from kiterunner.graph.route import RouteConfig
from kiterunner.local_planner.model import prepare_images
from kiterunner.navigation.follower import FollowerConfig, PoseFilter, RouteFollower, crs_transformer
from kiterunner.navigation.policy import Action, NavigationPolicy, NavigationTask, Observation
from kiterunner.navigation.route import DEFAULT_MIN_MATCH_SCORE

SAMPLERS = ("ddpm", "ddim")
# Frame period of a method without a learned planner (its frames only feed the stuck test).
_NO_PLANNER_FRAME_PERIOD_S = 0.2


class Planner(Protocol):
    """The learned part of a route-following method, as the shared policy sees it."""

    image_size: int
    context_frames: int  # frames the planner sees: the past ones and the current one
    context_stride: int  # kept frames between two context frames
    frame_period_s: float  # the rate its training frames were recorded at
    batch_key: object  # planners with the same key share one batched call

    def localisation(self, offsets: Sequence[tuple[float, float, float] | None]) -> torch.Tensor | None:
        """(dx, dy, heading) of route nodes from the GPS/compass estimate -> the planner's input (None: unused)."""

    def predict_distance(self, context: torch.Tensor, goals: torch.Tensor,
                         localisation: torch.Tensor | None) -> torch.Tensor:
        """Temporal distance in frames [K] of goals [K,3,S,S] from one context [1,C,3,S,S]."""

    def propose(self, context: torch.Tensor, goal: torch.Tensor, localisation: torch.Tensor | None,
                generator: Sequence[torch.Generator]) -> np.ndarray:
        """Candidate trajectories [B, K, H, 2] (metres, robot frame) for B requests in one call (a generator each)."""


def check_sampler(owner: str, sampler: str, denoising_steps: int | None) -> None:
    """The diffusion sampler settings of a policy config (shared by every diffusion method)."""
    if sampler not in SAMPLERS:
        raise ConfigError(f"{owner}.sampler must be one of {SAMPLERS}, got {sampler!r}")
    if denoising_steps is not None and not (isinstance(denoising_steps, int) and denoising_steps >= 1):
        raise ConfigError(f"{owner}.denoising_steps must be a positive integer, got {denoising_steps!r}")


def sampler_steps(sampler: str, denoising_steps: int | None) -> int | None:
    """Denoising steps to run: the configured ones, DDIM's 10, or None (the model's full DDPM schedule)."""
    return denoising_steps if denoising_steps is not None else (10 if sampler == "ddim" else None)


@dataclass(frozen=True)
class FollowingConfig:
    """What every route-following method is configured by (a method's config adds its own fields)."""

    plan_period_s: float = 0.4
    track_m: float = 1.0  # the pursued point's arc length along the chosen candidate (sets the speed, ~1 m/s)
    # Stuck: the camera's last frames barely change while the plan drives forward. Then turn on the spot.
    stuck_frames: int = 5
    stuck_change: float = 0.004  # mean absolute change of the planner's frames (0-1) that counts as standing still
    stuck_turn_s: float = 1.2
    matcher: str = "kite"
    matcher_path: str | None = None
    extractor: str = "offline"
    min_match_score: float | None = DEFAULT_MIN_MATCH_SCORE
    route: RouteConfig = field(default_factory=RouteConfig)
    follower: FollowerConfig = field(default_factory=FollowerConfig)
    seed: int = 0

    def __post_init__(self) -> None:
        name = type(self).__name__
        if not (isinstance(self.stuck_frames, int) and self.stuck_frames >= 2):
            raise ConfigError(f"{name}.stuck_frames must be an integer >= 2, got {self.stuck_frames!r}")
        for key in ("plan_period_s", "track_m", "stuck_change", "stuck_turn_s"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"{name}.{key} must be a positive number, got {v!r}")
        for key, cls in (("route", RouteConfig), ("follower", FollowerConfig)):
            v = getattr(self, key)
            if isinstance(v, dict):
                object.__setattr__(self, key, cls(**v))
            elif not isinstance(v, cls):
                raise ConfigError(f"{name}.{key} must be a {cls.__name__}, got {type(v).__name__}")


# ----------------------------------------------------------------------------- shared, loaded once per process


@functools.lru_cache(maxsize=2)
def _matcher(name: str, path: str | None):
    from kiterunner.language.factory import load_matcher

    return load_matcher(name, path)


@functools.lru_cache(maxsize=8)
def _graph(folder: str, mtime_ns: int) -> TopologicalGraph:
    return TopologicalGraph.load(folder)


@functools.lru_cache(maxsize=16)
def _view_similarity(folder: str, mtime_ns: int, matcher: str, matcher_path: str | None, landmarks: tuple[str, ...]):
    """(node of each image, each image's cosine with each landmark) of the graph."""
    from kiterunner.graph.similarity import image_embeddings

    m = _matcher(matcher, matcher_path)
    node_of, emb = image_embeddings(_graph(folder, mtime_ns), m)
    return node_of, emb @ m.encode_texts(list(landmarks)).T


def _similarity(folder: str, mtime_ns: int, matcher: str, matcher_path: str | None, landmarks: tuple[str, ...]):
    """S [|V|, n]: each node's best view (the view similarities are computed once and kept)."""
    from kiterunner.graph.similarity import max_over_images

    return max_over_images(*_view_similarity(folder, mtime_ns, matcher, matcher_path, landmarks),
                           len(_graph(folder, mtime_ns)))


def point_along(trajectory: np.ndarray, metres: float) -> tuple[float, float]:
    """The point `metres` of arc length along a robot-frame trajectory [N,2] from the robot (its end if shorter)."""
    pts = np.vstack([np.zeros((1, 2)), np.asarray(trajectory, float)])
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    if cum[-1] <= metres:
        return float(pts[-1, 0]), float(pts[-1, 1])
    k = int(np.searchsorted(cum, metres, side="right") - 1)
    f = (metres - cum[k]) / max(seg[k], 1e-9)
    p = pts[k] + f * (pts[k + 1] - pts[k])
    return float(p[0]), float(p[1])


def camera_blind(rgb: np.ndarray) -> bool:
    """A frame that shows nothing: dark and featureless (a covered lens, a dead camera)."""
    a = np.asarray(rgb)
    return a.size == 0 or (float(a.mean()) < 12.0 and float(a.std()) < 4.0)


@dataclass
class _PlanRequest:
    context: torch.Tensor  # [C, 3, S, S]
    goal: torch.Tensor  # [3, S, S]
    localisation: torch.Tensor | None  # [5], or None for a planner on images only
    generator: torch.Generator  # the asking trial's own noise


class RouteFollowingPolicy(NavigationPolicy):
    """The shared policy (see the module docstring). A method sets `self.planner` (or None: no learned planner,
    GPS-only localisation) before `reset`, and implements `_choose`; it may give a map (`_load_map`), extra graph
    edges (`_adjacency`) and a plan without its planner (`_plan_without_planner`: a blind camera)."""

    def __init__(self, config: FollowingConfig, planner: Planner | None) -> None:
        self.config = config
        self.planner = planner
        self.generator = torch.Generator().manual_seed(config.seed)
        self.task: NavigationTask | None = None
        self.map = None
        self._events: list[str] = []
        self.compute_ms: list[float] = []

    # --- hooks of a method -------------------------------------------------------------------------------------

    def _load_map(self, task: NavigationTask):
        """The method's map of the task's area (None: it plans without one)."""
        return None

    def _adjacency(self, graph_key: tuple[str, int], nodes: np.ndarray):
        """Graph edges to route on (None: the exploration's own)."""
        return None

    @abstractmethod
    def _choose(self, candidates: np.ndarray) -> None:
        """Pick one of the candidates [K, H, 2] and set `_trajectory`, `_waypoint` (and `_info`)."""

    def _plan_without_planner(self, blind: bool) -> Action:
        """A planning cycle in which the planner cannot be asked (a black frame): stop where there is no map."""
        self._waypoint, self._trajectory = (0.0, 0.0), None
        return self._hold(status="camera blind, stopped")

    # --- episode ---------------------------------------------------------------------------------------------

    def reset(self, task: NavigationTask) -> None:
        from kiterunner.language import make_extractor

        cfg = self.config
        self.task = None  # set once everything below has worked
        graph_dir = Path(task.graph_dir)
        gjson = graph_dir / "graph.json"
        if not gjson.is_file():
            raise KiterunnerError(f"{graph_dir} is not a graph folder (no graph.json)")
        graph_key = (str(graph_dir.resolve()), gjson.stat().st_mtime_ns)  # a rebuilt graph is loaded anew
        self.graph = _graph(*graph_key)
        reading = make_extractor(cfg.extractor).parse_with_landmarks(task.instruction)
        self.landmarks, self.avoid = reading.phrases, reading.avoid_phrases
        S = _similarity(*graph_key, cfg.matcher, cfg.matcher_path, tuple(self.landmarks))
        avoid_S = _similarity(*graph_key, cfg.matcher, cfg.matcher_path, tuple(self.avoid)) if self.avoid else None
        self.map = self._load_map(task)
        map_crs = self.map.crs if self.map is not None else f"EPSG:{self.graph.crs_epsg}"
        to_map = crs_transformer(self.graph.crs_epsg, map_crs)
        nodes = to_map(self.graph.positions())
        if self.map is not None:
            inside = self.map.covers(nodes)
            if inside.mean() < 0.5:
                raise KiterunnerError(f"the graph {graph_dir} and the map {task.orthophoto} do not overlap: "
                                      f"{100 * inside.mean():.0f}% of the graph's nodes lie on the map")
        from rasterio.crs import CRS

        self._gps_to_map = Transformer.from_crs("EPSG:4326", CRS.from_user_input(map_crs).to_wkt(), always_xy=True)
        planner = self.planner
        prepare = ((lambda ims: prepare_images(ims, planner.image_size)) if planner
                   else (lambda ims: torch.zeros(len(ims), 1)))
        self.follower = RouteFollower(
            self.graph, self.landmarks, S, nodes, prepare, cfg.follower, cfg.route, cfg.min_match_score,
            distance_fn=planner.predict_distance if planner else None,
            localisation_features=planner.localisation if planner else None,
            adjacency=self._adjacency(graph_key, nodes), avoid=self.avoid, avoid_similarity=avoid_S,
            view_similarity=_view_similarity(*graph_key, cfg.matcher, cfg.matcher_path, tuple(self.landmarks)))
        self.pose = PoseFilter(cfg.follower.gps_alpha, cfg.follower.gps_beta, cfg.follower.gps_jump_m)
        span = (planner.context_frames - 1) * planner.context_stride + 1 if planner else 1
        self.frames: deque = deque(maxlen=span)
        self._recent: deque = deque(maxlen=cfg.stuck_frames)  # small grey frames for the stuck test, every method
        self._turn_until = -math.inf
        self._t0: float | None = None  # time of the first observation: messages count from it
        self._last_frame_t = -math.inf
        self._last_plan_t = -math.inf
        self._waypoint: tuple[float, float] = (0.0, 0.0)
        self._trajectory: np.ndarray | None = None
        self._done = False
        self._events: list[str] = []
        self._flags: set[str] = set()
        self._info: dict = {}
        self.compute_ms = []
        self.task = task

    def status(self) -> list[str]:
        return self._events + (self.follower.events if self.task is not None else [])

    def _note(self, key: str, message: str) -> None:
        if key not in self._flags:
            self._flags.add(key)
            self._events.append(message)

    # --- acting ----------------------------------------------------------------------------------------------

    def act(self, observation: Observation) -> Action:
        return type(self).act_batch([self], [observation])[0]

    @classmethod
    def act_batch(cls, policies: Sequence["RouteFollowingPolicy"], observations: Sequence[Observation]
                  ) -> list[Action]:
        if len(policies) != len(observations):
            raise ConfigError(f"{len(policies)} policies but {len(observations)} observations")
        requests: list[tuple[int, _PlanRequest, float]] = []
        actions: list[Action | None] = []
        for i, (p, o) in enumerate(zip(policies, observations)):
            t0 = time.perf_counter()
            action, request = p._begin(o)
            actions.append(action)
            if request is not None:
                requests.append((i, request, time.perf_counter() - t0))
            elif p._planned_now:
                p.compute_ms.append((time.perf_counter() - t0) * 1000)
        # One batched planner call for every trial that plans on its candidates now (each with its own noise).
        by_planner: dict[object, list] = {}
        for i, req, pre in requests:
            by_planner.setdefault(policies[i].planner.batch_key, []).append((i, req, pre))
        for group in by_planner.values():
            p0 = policies[group[0][0]]
            t0 = time.perf_counter()
            cands = p0._propose([req for _, req, _ in group])
            share = (time.perf_counter() - t0) / len(group)
            for (i, _, pre), c in zip(group, cands):
                t1 = time.perf_counter()
                policies[i]._choose(c)
                actions[i] = policies[i]._hold()
                policies[i].compute_ms.append((pre + share + time.perf_counter() - t1) * 1000)
        return actions

    def _propose(self, requests: list[_PlanRequest]) -> np.ndarray:
        locs = [r.localisation for r in requests]
        return self.planner.propose(torch.stack([r.context for r in requests]),
                                    torch.stack([r.goal for r in requests]),
                                    None if locs[0] is None else torch.stack(locs), [r.generator for r in requests])

    def _begin(self, o: Observation) -> tuple[Action | None, _PlanRequest | None]:
        """Sensing, localisation and, when it is time, the plan's request (None when the planner is not needed)."""
        self._planned_now = False
        if self.task is None:
            raise KiterunnerError("reset(task) must be called before act()")
        cfg, f, planner = self.config, self.follower, self.planner
        if self._t0 is None:
            self._t0 = o.time
        t = o.time - self._t0
        fix = None
        if o.has_fix:
            x, y = self._gps_to_map.transform(float(o.gps[1]), float(o.gps[0]))
            fix = np.array([x, y])
        else:
            self._note(f"gps{int(t // 10)}", f"t={t:.0f}s: no GPS fix; carrying the pose estimate")
        self.pose.update(fix, o.heading, o.time)
        if self.pose.jumped and f.route is not None:
            # Moved by someone: the frames seen before show another place, and the plan in hand starts elsewhere.
            self.frames.clear()
            self._recent.clear()
            self._turn_until = self._last_plan_t = -math.inf
            f.relocate(np.array(self.pose.pose[:2]), t, came_from=self.pose.jumped_from)
        blind = camera_blind(o.rgb)
        period = planner.frame_period_s if planner is not None else _NO_PLANNER_FRAME_PERIOD_S
        if not blind and o.time - self._last_frame_t >= period - 1e-6:
            if planner is not None:
                self.frames.append(prepare_images([np.asarray(o.rgb)], planner.image_size)[0])
            self._recent.append(np.asarray(o.rgb, dtype=np.float32)[::4, ::4].mean(axis=2) / 255.0)
            self._last_frame_t = o.time
        if self._done:
            return Action.stop(done=True), None
        pose = self.pose.pose
        if pose is None:
            self._note("nofix", f"t={t:.0f}s: waiting for a first GPS fix to plan the route")
            return Action.stop(status="waiting for a GPS fix"), None
        if f.route is None:
            f.plan(np.array(pose[:2]), t)
        if o.time < self._turn_until:
            return self._hold(status="stuck: turning away"), None
        if self._stuck():
            # Pushing against something the planners did not see: turn on the spot, towards the subgoal's side.
            self._note(f"stuck{int(t // 10)}", f"t={t:.0f}s: the view has not changed while driving "
                       "forward (stuck against something); turning away")
            self._turn_on_spot(_to_robot(f.route.positions[f.subgoal_index()], pose)[1])
            self._turn_until = o.time + cfg.stuck_turn_s
            self._recent.clear()
            f.block_ahead(np.array(pose[:2]), t)
            return self._hold(status="stuck: turning away"), None
        if o.time - self._last_plan_t < cfg.plan_period_s - 1e-6:
            return self._hold(), None
        self._last_plan_t = o.time
        self._planned_now = True
        fix_ok = self.pose.fix_age(o.time) <= cfg.follower.gps_timeout_s
        context = self._context() if planner is not None and self.frames else None
        if blind:
            self._note(f"blind{int(t // 10)}", f"t={t:.0f}s: the camera frame is black; "
                       + ("planning on the map alone" if self.map is not None else "stopping (no map to plan on)"))
            context = None
        f.localise(context, pose, fix_ok, t)
        seen = None if blind else f.last_landmark_in_reach(pose, fix_ok)
        if seen is not None:
            f.see_last_landmark(self._view_similarity(o.rgb, seen[0]), seen[1], t)
        if f.arrived(pose, fix_ok):
            self._done = True
            return Action.stop(done=True, status="arrived"), None
        sub = f.subgoal_index()
        sub_xy = f.route.positions[sub]
        rel = _to_robot(sub_xy, pose)
        self._info = {"route_index": f.current, "subgoal_index": sub, "subgoal_xy": sub_xy.tolist(),
                      "passed": f.passed, "pose_estimate": list(pose)}
        if math.degrees(abs(math.atan2(rel[1], rel[0]))) > cfg.follower.turn_in_place_deg:
            self._turn_on_spot(rel[1])
            return self._hold(status="turning towards the subgoal"), None
        if blind or planner is None:
            return self._plan_without_planner(blind), None
        loc = planner.localisation(f.node_offsets([sub], pose, fix_ok))
        return None, _PlanRequest(context, f.route.images[sub], None if loc is None else loc[0], self.generator)

    def _view_similarity(self, rgb: np.ndarray, words: str) -> float:
        """The VLP matcher's cosine between the camera frame and a landmark's words."""
        matcher = _matcher(self.config.matcher, self.config.matcher_path)
        return float(matcher.similarity([np.asarray(rgb, dtype=np.uint8)], [words])[0, 0])

    def _turn_on_spot(self, towards_left: float) -> None:
        """Rotate in place towards the side `towards_left` gives (> 0: left): the controller turns on the spot
        towards a point behind the robot."""
        self._waypoint, self._trajectory = (-1.0, math.copysign(0.5, towards_left)), None

    def _stuck(self) -> bool:
        """The last `stuck_frames` camera frames are all but identical while the plan drives forward."""
        cfg = self.config
        if len(self._recent) < cfg.stuck_frames or self._waypoint[0] < 0.3:
            return False
        frames = np.stack(self._recent)
        return float(np.abs(np.diff(frames, axis=0)).mean()) < cfg.stuck_change

    def _context(self) -> torch.Tensor:
        """The planner's context [C,3,S,S]: every `context_stride`-th kept frame, oldest first, the first frame
        repeated until enough have been seen (as in training, where indices are clamped at the drive's start)."""
        p = self.planner
        frames = list(self.frames)
        idx = [max(len(frames) - 1 - p.context_stride * i, 0) for i in reversed(range(p.context_frames))]
        return torch.stack([frames[i] for i in idx])

    def _track(self, trajectory: np.ndarray) -> None:
        """Follow this robot-frame trajectory until the next plan."""
        self._trajectory = np.asarray(trajectory, dtype=np.float64)
        self._waypoint = point_along(self._trajectory, self.config.track_m)

    def _hold(self, status: str | None = None) -> Action:
        info = dict(self._info)
        if status:
            info["status"] = status
        return Action(self._waypoint, done=False, trajectory=self._trajectory, info=info)


def _to_robot(xy: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    return to_robot_frame(np.asarray(xy, float)[None], np.array(pose[:2]), pose[2])[0]
