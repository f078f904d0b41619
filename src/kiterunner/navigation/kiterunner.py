"""KiteRunner (the paper's Ours(LP+GP)) and its two ablations, as configurations of one policy.

Each planning cycle (every `plan_period_s`):
1. the pose estimate (GPS in the map CRS, compass) and localisation along the VLP route (`RouteFollower`);
2. candidates: the Local Planner's 8 diffusion samples from the recent frames (fed at the rate the planner was
   trained at, from its checkpoint), the subgoal's image and the subgoal's offset from the GPS/compass estimate
   (`candidates="local_planner"`), or a fixed lattice of arcs (`candidates="arc_lattice"`: Ours(GP));
3. scoring: the Global Planner's Score = sum_i P_m P_w on its probability map of the UAV orthophoto, with P_w
   weighting towards the route point `goal_ahead_m` ahead (`scoring="map"`), optionally times the trained path
   head's probability (`scoring="map+path_head"`), or P_w alone without any map (`scoring="goal_only"`: Ours(LP),
   which therefore drives the candidate that best heads for the route);
4. the best candidate is tracked until the next plan: the action is its point `track_m` of arc length ahead.
It stops when it believes it is at the last landmark's node. A black camera frame makes a map-scoring method plan
on the lattice alone for that cycle (and a method without a map stop); GPS dropouts are carried by the pose filter;
every such event is reported in `status()`.
"""

from __future__ import annotations

import functools
import math
import time
from collections import deque
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from pyproj import Transformer

from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.geo import to_robot_frame
from kiterunner.global_planner.config import ScoreConfig
from kiterunner.global_planner.runtime import goal_weight_scores
from kiterunner.graph.graph import TopologicalGraph
from kiterunner.graph.route import RouteConfig
from kiterunner.local_planner.model import localisation_tensor, prepare_images
from kiterunner.navigation.follower import FollowerConfig, PoseFilter, RouteFollower, crs_transformer
from kiterunner.navigation.policy import Action, NavigationPolicy, NavigationTask, Observation
from kiterunner.navigation.route import DEFAULT_MIN_MATCH_SCORE

CANDIDATES = ("local_planner", "arc_lattice")
SCORINGS = ("map", "map+path_head", "goal_only")
SAMPLERS = ("ddpm", "ddim")


@dataclass(frozen=True)
class KiteRunnerConfig:
    candidates: str = "local_planner"
    scoring: str = "map"
    sampler: str = "ddpm"  # the paper's DDPM with its 50 steps; "ddim" with `denoising_steps` (10) is the fast option
    denoising_steps: int | None = None
    num_candidates: int = 8
    plan_period_s: float = 0.4
    track_m: float = 1.0  # the pursued point's arc length along the chosen candidate (sets the speed, ~1 m/s)
    # The arc lattice (Ours(GP), and the blind-camera fallback): arcs of these curvatures at the lattice speed.
    lattice_curvatures: int = 13
    lattice_max_curvature: float = 1.5  # 1/m
    lattice_step_m: float = 0.34  # waypoint spacing: the Local Planner's typical speed x its waypoint period
    lattice_waypoints: int = 8
    # Safety gate of the map score: candidates passing a waypoint whose P_m is below this are dropped while any
    # candidate stays above it everywhere (0 turns the gate off: the paper's plain sum).
    min_traversability: float = 0.3
    # Graph edges the map adds: node pairs closer than this whose straight segment the Global Planner's map rates
    # drivable (P_m >= map_edge_probability all along) are joined, so routes need not follow the exploration's
    # lanes in a staircase (0: route on the exploration's edges only, as the paper does).
    map_edge_radius_m: float = 9.0
    map_edge_probability: float = 0.6
    # Stuck: the camera's last frames barely change while the plan drives forward. Then turn on the spot.
    stuck_frames: int = 5
    stuck_change: float = 0.004  # mean absolute change of the planner's frames (0-1) that counts as standing still
    stuck_turn_s: float = 1.2
    local_planner: str | None = None  # checkpoint folders (None: the shipped weights)
    global_planner: str | None = None
    matcher: str = "kite"
    matcher_path: str | None = None
    extractor: str = "offline"
    min_match_score: float | None = DEFAULT_MIN_MATCH_SCORE
    route: RouteConfig = field(default_factory=RouteConfig)
    follower: FollowerConfig = field(default_factory=FollowerConfig)
    score: ScoreConfig = field(default_factory=ScoreConfig)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.candidates not in CANDIDATES:
            raise ConfigError(f"KiteRunnerConfig.candidates must be one of {CANDIDATES}, got {self.candidates!r}")
        if self.scoring not in SCORINGS:
            raise ConfigError(f"KiteRunnerConfig.scoring must be one of {SCORINGS}, got {self.scoring!r}")
        if self.candidates == "arc_lattice" and self.scoring == "goal_only":
            raise ConfigError("arc-lattice candidates without a map would be steered by the goal alone; "
                              "score them with the map")
        if self.sampler not in SAMPLERS:
            raise ConfigError(f"KiteRunnerConfig.sampler must be one of {SAMPLERS}, got {self.sampler!r}")
        if self.denoising_steps is not None and not (isinstance(self.denoising_steps, int) and self.denoising_steps >= 1):
            raise ConfigError(f"KiteRunnerConfig.denoising_steps must be a positive integer, got {self.denoising_steps!r}")
        for name in ("num_candidates", "lattice_curvatures", "lattice_waypoints"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ConfigError(f"KiteRunnerConfig.{name} must be a positive integer, got {v!r}")
        if not (isinstance(self.min_traversability, (int, float)) and 0.0 <= self.min_traversability < 1.0):
            raise ConfigError(f"KiteRunnerConfig.min_traversability must be within [0, 1), got {self.min_traversability!r}")
        if not (isinstance(self.map_edge_radius_m, (int, float)) and 0.0 <= self.map_edge_radius_m <= 50.0):
            raise ConfigError(f"KiteRunnerConfig.map_edge_radius_m must be within 0-50 m, got {self.map_edge_radius_m!r}")
        if not (isinstance(self.map_edge_probability, (int, float)) and 0.0 < self.map_edge_probability < 1.0):
            raise ConfigError("KiteRunnerConfig.map_edge_probability must be within (0, 1), got "
                              f"{self.map_edge_probability!r}")
        if not (isinstance(self.stuck_frames, int) and self.stuck_frames >= 2):
            raise ConfigError(f"KiteRunnerConfig.stuck_frames must be an integer >= 2, got {self.stuck_frames!r}")
        for name in ("plan_period_s", "track_m", "lattice_max_curvature", "lattice_step_m", "stuck_change",
                     "stuck_turn_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"KiteRunnerConfig.{name} must be a positive number, got {v!r}")
        for name, cls in (("route", RouteConfig), ("follower", FollowerConfig), ("score", ScoreConfig)):
            v = getattr(self, name)
            if isinstance(v, dict):
                object.__setattr__(self, name, cls(**v))
            elif not isinstance(v, cls):
                raise ConfigError(f"KiteRunnerConfig.{name} must be a {cls.__name__}, got {type(v).__name__}")

    @property
    def steps(self) -> int | None:
        return self.denoising_steps if self.denoising_steps is not None else (10 if self.sampler == "ddim" else None)


# ----------------------------------------------------------------------------- shared, loaded once per process


@functools.lru_cache(maxsize=2)
def _local_planner(path: str | None):
    from kiterunner.local_planner import default_weights
    from kiterunner.local_planner.model import LocalPlanner

    return LocalPlanner.from_pretrained(path or default_weights())


@functools.lru_cache(maxsize=2)
def _global_planner(path: str | None):
    from kiterunner.global_planner import load_planner

    return load_planner(path)


@functools.lru_cache(maxsize=4)
def _global_map(gp_path: str | None, orthophoto: str, mtime_ns: int, path_head: bool):
    from kiterunner.global_planner.runtime import GlobalMap

    model, stats = _global_planner(gp_path)
    return GlobalMap(model, stats, orthophoto, path_head=path_head)


@functools.lru_cache(maxsize=2)
def _matcher(name: str, path: str | None):
    from kiterunner.language.matching import load_matcher

    return load_matcher(name, path)


@functools.lru_cache(maxsize=8)
def _graph(folder: str, mtime_ns: int) -> TopologicalGraph:
    return TopologicalGraph.load(folder)


@functools.lru_cache(maxsize=16)
def _similarity(folder: str, mtime_ns: int, matcher: str, matcher_path: str | None, landmarks: tuple[str, ...]):
    from kiterunner.graph.similarity import similarity_matrix

    return similarity_matrix(_graph(folder, mtime_ns), _matcher(matcher, matcher_path), list(landmarks))


_MAP_ADJACENCY: dict = {}


def _map_adjacency(folder: str, mtime_ns: int, graph: TopologicalGraph, nodes: np.ndarray, global_map, radius_m: float,
                   min_probability: float):
    """The graph's adjacency plus the edges the map vouches for (see KiteRunnerConfig.map_edge_radius_m); kept per
    graph and map, as every trial of a park asks for the same."""
    key = (folder, mtime_ns, id(global_map), radius_m, min_probability)
    if key not in _MAP_ADJACENCY:
        from scipy import sparse
        from scipy.spatial import cKDTree

        known = {tuple(sorted(e)) for e in graph.nx.edges()}
        pairs = np.array([p for p in sorted(cKDTree(nodes).query_pairs(radius_m)) if p not in known],
                         dtype=np.int64).reshape(-1, 2)
        adj = graph.adjacency()
        if len(pairs):
            a, b = nodes[pairs[:, 0]], nodes[pairs[:, 1]]
            length = np.maximum(np.linalg.norm(b - a, axis=1), 1e-3)
            t = np.linspace(0.0, 1.0, int(np.ceil(radius_m / 0.25)) + 1)
            pts = a[:, None] + t[None, :, None] * (b - a)[:, None]
            ok = global_map.probability_at(pts.reshape(-1, 2)).reshape(len(pairs), -1).min(axis=1) >= min_probability
            u, v, d = pairs[ok, 0], pairs[ok, 1], length[ok]
            extra = sparse.csr_matrix((np.r_[d, d], (np.r_[u, v], np.r_[v, u])), shape=adj.shape)
            adj = (adj + extra).tocsr()
        _MAP_ADJACENCY.clear()  # one park at a time is plenty
        _MAP_ADJACENCY[key] = adj
    return _MAP_ADJACENCY[key]


def arc_lattice(curvatures: int, max_curvature: float, step_m: float, waypoints: int) -> np.ndarray:
    """[K, N, 2] robot-frame arcs of evenly spread curvatures in [-max, max], N waypoints `step_m` apart."""
    s = step_m * np.arange(1, waypoints + 1)
    out = []
    for k in np.linspace(-max_curvature, max_curvature, curvatures):
        if abs(k) < 1e-9:
            out.append(np.stack([s, np.zeros_like(s)], axis=1))
        else:
            out.append(np.stack([np.sin(k * s) / k, (1 - np.cos(k * s)) / k], axis=1))
    return np.asarray(out)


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
    localisation: torch.Tensor  # [5]
    generator: torch.Generator  # the asking trial's own noise


class KiteRunnerPolicy(NavigationPolicy):
    """KiteRunner and its ablations (see the module docstring); `name` is set by the registry."""

    name = "kiterunner"

    def __init__(self, config: KiteRunnerConfig | None = None, **overrides) -> None:
        cfg = config or KiteRunnerConfig()
        self.config = replace(cfg, **overrides) if overrides else cfg
        cfg = self.config
        self.uses_lp = cfg.candidates == "local_planner"
        self.uses_map = cfg.scoring != "goal_only"
        # The Local Planner is needed for its candidates, and for its temporal-distance head (localisation).
        self.lp = _local_planner(cfg.local_planner) if self.uses_lp else None
        self.lattice = arc_lattice(cfg.lattice_curvatures, cfg.lattice_max_curvature, cfg.lattice_step_m,
                                   cfg.lattice_waypoints)
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self.task: NavigationTask | None = None
        self._events: list[str] = []
        self.compute_ms: list[float] = []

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
        self.landmarks = make_extractor(cfg.extractor).extract(task.instruction)
        S = _similarity(*graph_key, cfg.matcher, cfg.matcher_path, tuple(self.landmarks))
        self.map = None
        map_crs = f"EPSG:{self.graph.crs_epsg}"
        if self.uses_map:
            ortho = Path(task.orthophoto)
            if not ortho.is_file():
                raise KiterunnerError(f"the orthophoto {ortho} does not exist")
            self.map = _global_map(cfg.global_planner, str(ortho.resolve()), ortho.stat().st_mtime_ns,
                                   cfg.scoring == "map+path_head")
            map_crs = self.map.crs
        to_map = crs_transformer(self.graph.crs_epsg, map_crs)
        nodes = to_map(self.graph.positions())
        if self.map is not None:
            inside = self.map.covers(nodes)
            if inside.mean() < 0.5:
                raise KiterunnerError(f"the graph {graph_dir} and the map {task.orthophoto} do not overlap: "
                                      f"{100 * inside.mean():.0f}% of the graph's nodes lie on the map")
        from rasterio.crs import CRS

        self._gps_to_map = Transformer.from_crs("EPSG:4326", CRS.from_user_input(map_crs).to_wkt(), always_xy=True)
        lp = self.lp
        prepare = (lambda ims: prepare_images(ims, lp.config.image_size)) if lp else (lambda ims: torch.zeros(len(ims), 1))
        adjacency = None
        if self.map is not None and cfg.map_edge_radius_m > 0:
            adjacency = _map_adjacency(*graph_key, self.graph, nodes, self.map, cfg.map_edge_radius_m,
                                       cfg.map_edge_probability)
        self.follower = RouteFollower(
            self.graph, self.landmarks, S, nodes, prepare, cfg.follower, cfg.route, cfg.min_match_score,
            distance_fn=(lambda c, g, loc: lp.predict_distance(c, g, loc)) if lp else None,
            localisation_features=(lambda feats: localisation_tensor(list(feats), lp.config)) if lp else None,
            adjacency=adjacency)
        self.pose = PoseFilter(cfg.follower.gps_alpha, cfg.follower.gps_beta)
        span = lp.config.context_size * lp.config.context_stride + 1 if lp else 1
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
    def act_batch(cls, policies: Sequence["KiteRunnerPolicy"], observations: Sequence[Observation]) -> list[Action]:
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
        # One batched Local Planner call for every trial that plans on its candidates now.
        by_model: dict[int, list] = {}
        for i, req, pre in requests:
            by_model.setdefault(id(policies[i].lp), []).append((i, req, pre))
        for group in by_model.values():
            p0 = policies[group[0][0]]
            t0 = time.perf_counter()
            cands = p0._sample([req for _, req, _ in group])
            share = (time.perf_counter() - t0) / len(group)
            for (i, _, pre), c in zip(group, cands):
                t1 = time.perf_counter()
                actions[i] = policies[i]._finish(c)
                policies[i].compute_ms.append((pre + share + time.perf_counter() - t1) * 1000)
        return actions

    def _begin(self, o: Observation) -> tuple[Action | None, _PlanRequest | None]:
        """Sensing, localisation and, when it is time, the plan's request (None when the LP is not needed)."""
        self._planned_now = False
        if self.task is None:
            raise KiterunnerError("reset(task) must be called before act()")
        cfg, f = self.config, self.follower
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
        blind = camera_blind(o.rgb)
        period = self.lp.config.frame_period_s if self.lp is not None else 0.2
        if not blind and o.time - self._last_frame_t >= period - 1e-6:
            if self.lp is not None:
                self.frames.append(prepare_images([np.asarray(o.rgb)], self.lp.config.image_size)[0])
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
        context = self._context() if self.lp is not None and self.frames else None
        if blind:
            self._note(f"blind{int(t // 10)}", f"t={t:.0f}s: the camera frame is black; "
                       + ("planning on the map alone" if self.map is not None else "stopping (no map to plan on)"))
            context = None
        f.localise(context, pose, fix_ok, t)
        if f.arrived(pose):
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
        if blind or not self.uses_lp:
            if blind and self.map is None:
                self._waypoint, self._trajectory = (0.0, 0.0), None
                return self._hold(status="camera blind, stopped"), None
            self._choose(self.lattice)
            return self._hold(), None
        offsets = f.node_offsets([sub], pose, fix_ok)[0]
        return None, _PlanRequest(context, f.route.images[sub], localisation_tensor([offsets], self.lp.config)[0],
                                  self.generator)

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
        c = self.lp.config
        frames = list(self.frames)
        idx = [max(len(frames) - 1 - c.context_stride * i, 0) for i in reversed(range(c.context_frames))]
        return torch.stack([frames[i] for i in idx])

    def _sample(self, requests: list[_PlanRequest]) -> np.ndarray:
        cfg = self.config
        context = torch.stack([r.context for r in requests])
        goal = torch.stack([r.goal for r in requests])
        loc = torch.stack([r.localisation for r in requests])
        enc = self.lp.encode(context, goal, loc, torch.zeros(len(requests), dtype=torch.bool))
        return self.lp.sample(enc, cfg.num_candidates, cfg.sampler, cfg.steps, [r.generator for r in requests]).numpy()

    def _finish(self, candidates: np.ndarray) -> Action:
        self._choose(candidates)
        return self._hold()

    def _choose(self, candidates: np.ndarray) -> None:
        cfg, f = self.config, self.follower
        pose = self.pose.pose
        goal = f.point_ahead(cfg.follower.goal_ahead_m)
        if self.uses_map:
            scores = self.map.score(candidates, pose, goal, cfg.score,
                                    use_path_head=cfg.scoring == "map+path_head")
            if cfg.min_traversability > 0:
                safe = self.map.min_probability(candidates, pose) >= cfg.min_traversability
                if safe.any():
                    scores = np.where(safe, scores, -np.inf)
        else:
            scores = goal_weight_scores(candidates, pose, goal, cfg.score)
        best = int(np.argmax(scores))
        self._trajectory = np.asarray(candidates[best], dtype=np.float64)
        self._waypoint = point_along(self._trajectory, cfg.track_m)
        self._info.update(candidates=np.asarray(candidates), scores=np.asarray(scores), chosen=best,
                          goal_xy=goal.tolist())

    def _hold(self, status: str | None = None) -> Action:
        info = dict(self._info)
        if status:
            info["status"] = status
        return Action(self._waypoint, done=False, trajectory=self._trajectory, info=info)


def _to_robot(xy: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
    return to_robot_frame(np.asarray(xy, float)[None], np.array(pose[:2]), pose[2])[0]
