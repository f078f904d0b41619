"""KiteRunner (the paper's Ours(LP+GP)) and its two ablations, as configurations of one policy (sensing, stuck
detection, the planning cycle and route following are the shared `navigation.base.RouteFollowingPolicy`).

Each planning cycle (every `plan_period_s`):
1. the pose estimate (GPS in the map CRS, compass) and localisation along the VLP route (`RouteFollower`);
2. candidates: the Local Planner's 8 diffusion samples from the recent frames (fed at the rate the planner was
   trained at, from its checkpoint), the subgoal's image and the subgoal's offset from the GPS/compass estimate
   (`candidates="local_planner"`), or a fixed lattice of arcs (`candidates="arc_lattice"`: Ours(GP)), or both
   (`candidates="local_planner+arc_lattice"`: the map may then also pick an arc where every sample runs into
   something it rates undrivable);
3. scoring: the Global Planner's Score = sum_i P_m P_w on its probability map of the UAV orthophoto, with P_w
   weighting towards the route point `goal_ahead_m` ahead (`scoring="map"`), optionally times the trained path
   head's probability (`scoring="map+path_head"`), or P_w alone without any map (`scoring="goal_only"`: Ours(LP),
   which therefore drives the candidate that best heads for the route); with `camera_gate` the camera clearance
   model (`kiterunner.clearance`) also drops candidates it sees running into something, the arc lattice standing
   in when it drops them all (`kiterunner-clearance`);
4. the best candidate is tracked until the next plan: the action is its point `track_m` of arc length ahead.
It stops when it believes it is at the last landmark's node. A black camera frame makes a map-scoring method plan
on the lattice alone for that cycle (and a method without a map stop); GPS dropouts are carried by the pose filter;
every such event is reported in `status()`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np
import torch

from kiterunner.clearance.model import candidate_blocked
from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.geo import arc_lattice
from kiterunner.global_planner.config import ScoreConfig
from kiterunner.global_planner.runtime import goal_weight_scores
from kiterunner.graph.graph import TopologicalGraph
from kiterunner.local_planner.model import localisation_tensor
from kiterunner.navigation.base import FollowingConfig, RouteFollowingPolicy, camera_blind, check_sampler, sampler_steps
from kiterunner.navigation.policy import Action, NavigationTask, Observation

CANDIDATES = ("local_planner", "arc_lattice", "local_planner+arc_lattice")
SCORINGS = ("map", "map+path_head", "goal_only")


@dataclass(frozen=True)
class KiteRunnerConfig(FollowingConfig):
    candidates: str = "local_planner"
    scoring: str = "map"
    sampler: str = "ddpm"  # the paper's DDPM with its 50 steps; "ddim" with `denoising_steps` (10) is the fast option
    denoising_steps: int | None = None
    num_candidates: int = 8
    # The arc lattice (Ours(GP), and the blind-camera fallback): arcs of these curvatures at the lattice speed.
    lattice_curvatures: int = 13
    lattice_max_curvature: float = 1.5  # 1/m
    lattice_step_m: float = 0.34  # waypoint spacing: the Local Planner's typical speed x its waypoint period
    lattice_waypoints: int = 8
    # Safety gate of the map score: candidates passing a waypoint whose P_m is below this are dropped while any
    # candidate stays above it everywhere (0 turns the gate off: the paper's plain sum).
    min_traversability: float = 0.3
    # The camera clearance gate (`kiterunner.clearance`): candidates whose nearest clearance arc the camera rates
    # blocked with probability above `max_blocked` are dropped too; when every Local Planner sample is dropped, the
    # arc lattice is tried under the same gates, then the samples (and then the arcs) under the camera's alone (the
    # map's gate, at a GPS fix metres off, is the less reliable of the two), before the plain best score.
    camera_gate: bool = False
    clearance: str | None = None  # checkpoint folder (None: the shipped weights)
    max_blocked: float = 0.5
    # Graph edges the map adds: node pairs closer than this whose straight segment the Global Planner's map rates
    # drivable (P_m >= map_edge_probability all along) are joined, so routes need not follow the exploration's
    # lanes in a staircase (0: route on the exploration's edges only, as the paper does).
    map_edge_radius_m: float = 9.0
    map_edge_probability: float = 0.6
    local_planner: str | None = None  # checkpoint folders (None: the shipped weights)
    global_planner: str | None = None
    score: ScoreConfig = field(default_factory=ScoreConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.candidates not in CANDIDATES:
            raise ConfigError(f"KiteRunnerConfig.candidates must be one of {CANDIDATES}, got {self.candidates!r}")
        if self.scoring not in SCORINGS:
            raise ConfigError(f"KiteRunnerConfig.scoring must be one of {SCORINGS}, got {self.scoring!r}")
        if "arc_lattice" in self.candidates and self.scoring == "goal_only":
            raise ConfigError("arc-lattice candidates without a map would be steered by the goal alone; "
                              "score them with the map")
        check_sampler("KiteRunnerConfig", self.sampler, self.denoising_steps)
        for name in ("num_candidates", "lattice_curvatures", "lattice_waypoints"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ConfigError(f"KiteRunnerConfig.{name} must be a positive integer, got {v!r}")
        if not (isinstance(self.min_traversability, (int, float)) and 0.0 <= self.min_traversability < 1.0):
            raise ConfigError(f"KiteRunnerConfig.min_traversability must be within [0, 1), got {self.min_traversability!r}")
        if not (isinstance(self.max_blocked, (int, float)) and 0.0 < self.max_blocked < 1.0):
            raise ConfigError(f"KiteRunnerConfig.max_blocked must be within (0, 1), got {self.max_blocked!r}")
        if self.camera_gate and self.scoring == "goal_only":
            raise ConfigError("the camera gate works with the map's scores; give it scoring='map'")
        if not (isinstance(self.map_edge_radius_m, (int, float)) and 0.0 <= self.map_edge_radius_m <= 50.0):
            raise ConfigError(f"KiteRunnerConfig.map_edge_radius_m must be within 0-50 m, got {self.map_edge_radius_m!r}")
        if not (isinstance(self.map_edge_probability, (int, float)) and 0.0 < self.map_edge_probability < 1.0):
            raise ConfigError("KiteRunnerConfig.map_edge_probability must be within (0, 1), got "
                              f"{self.map_edge_probability!r}")
        for name in ("lattice_max_curvature", "lattice_step_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"KiteRunnerConfig.{name} must be a positive number, got {v!r}")
        if isinstance(self.score, dict):
            object.__setattr__(self, "score", ScoreConfig(**self.score))
        elif not isinstance(self.score, ScoreConfig):
            raise ConfigError(f"KiteRunnerConfig.score must be a ScoreConfig, got {type(self.score).__name__}")

    @property
    def steps(self) -> int | None:
        return sampler_steps(self.sampler, self.denoising_steps)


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


@functools.lru_cache(maxsize=2)
def _clearance(path: str | None):
    from kiterunner.clearance import load_clearance

    return load_clearance(path)


@functools.lru_cache(maxsize=4)
def _global_map(gp_path: str | None, orthophoto: str, mtime_ns: int, path_head: bool):
    from kiterunner.global_planner.runtime import GlobalMap

    model, stats = _global_planner(gp_path)
    return GlobalMap(model, stats, orthophoto, path_head=path_head)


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


class LocalPlannerCandidates:
    """The Local Planner as KiteRunner's planner: `num_candidates` diffusion samples from the recent frames, the
    subgoal image and the subgoal's offset from the GPS/compass estimate; its distance head localises. `extra`
    [K, H, 2]: fixed robot-frame candidates appended to every trial's samples."""

    def __init__(self, lp, num_candidates: int, sampler: str, steps: int | None,
                 extra: np.ndarray | None = None) -> None:
        self.lp = lp
        c = lp.config
        self.image_size, self.context_frames, self.context_stride = c.image_size, c.context_frames, c.context_stride
        self.frame_period_s = c.frame_period_s
        self.num_candidates, self.sampler, self.steps = num_candidates, sampler, steps
        if extra is not None and extra.shape[1:] != (c.horizon, 2):
            raise ConfigError(f"the extra candidates have shape {extra.shape[1:]} each, the Local Planner's "
                              f"({c.horizon}, 2): give the lattice the planner's waypoint count")
        self.extra = extra
        # Only trials asking for the same samples share a batched call.
        self.batch_key = (id(lp), num_candidates, sampler, steps, None if extra is None else extra.tobytes())

    def localisation(self, offsets: Sequence[tuple[float, float, float] | None]) -> torch.Tensor:
        return localisation_tensor(list(offsets), self.lp.config)

    def predict_distance(self, context: torch.Tensor, goals: torch.Tensor,
                         localisation: torch.Tensor | None) -> torch.Tensor:
        return self.lp.predict_distance(context, goals, localisation)

    def propose(self, context: torch.Tensor, goal: torch.Tensor, localisation: torch.Tensor | None,
                generator: Sequence[torch.Generator]) -> np.ndarray:
        enc = self.lp.encode(context, goal, localisation, torch.zeros(len(context), dtype=torch.bool))
        samples = self.lp.sample(enc, self.num_candidates, self.sampler, self.steps, generator).numpy()
        if self.extra is None:
            return samples
        extra = np.broadcast_to(self.extra, (len(samples), *self.extra.shape))
        return np.concatenate([samples, extra.astype(samples.dtype)], axis=1)


class KiteRunnerPolicy(RouteFollowingPolicy):
    """KiteRunner and its ablations (see the module docstring); `name` is set by the registry."""

    name = "kiterunner"

    def __init__(self, config: KiteRunnerConfig | None = None, **overrides) -> None:
        cfg = config or KiteRunnerConfig()
        cfg = replace(cfg, **overrides) if overrides else cfg
        self.uses_map = cfg.scoring != "goal_only"
        self.lattice = arc_lattice(cfg.lattice_curvatures, cfg.lattice_max_curvature, cfg.lattice_step_m,
                                   cfg.lattice_waypoints)
        # The Local Planner is needed for its candidates, and for its temporal-distance head (localisation).
        planner = None
        if cfg.candidates != "arc_lattice":
            extra = self.lattice if cfg.candidates == "local_planner+arc_lattice" else None
            planner = LocalPlannerCandidates(_local_planner(cfg.local_planner), cfg.num_candidates, cfg.sampler,
                                             cfg.steps, extra)
        super().__init__(cfg, planner)
        self.clearance = _clearance(cfg.clearance) if cfg.camera_gate else None
        self._rgb: np.ndarray | None = None

    def _begin(self, o: Observation) -> tuple[Action | None, object]:
        self._rgb = o.rgb  # the frame the camera gate judges a plan by
        return super()._begin(o)

    def _load_map(self, task: NavigationTask):
        if not self.uses_map:
            return None
        ortho = Path(task.orthophoto)
        if not ortho.is_file():
            raise KiterunnerError(f"the orthophoto {ortho} does not exist")
        return _global_map(self.config.global_planner, str(ortho.resolve()), ortho.stat().st_mtime_ns,
                           self.config.scoring == "map+path_head")

    def _adjacency(self, graph_key: tuple[str, int], nodes: np.ndarray):
        cfg = self.config
        if self.map is None or cfg.map_edge_radius_m <= 0:
            return None
        return _map_adjacency(*graph_key, self.graph, nodes, self.map, cfg.map_edge_radius_m, cfg.map_edge_probability)

    def _plan_without_planner(self, blind: bool) -> Action:
        if blind and self.map is None:
            return super()._plan_without_planner(blind)
        self._choose(self.lattice)
        return self._hold()

    def _choose(self, candidates: np.ndarray) -> None:
        cfg, f = self.config, self.follower
        pose = self.pose.pose
        goal = f.point_ahead(cfg.follower.goal_ahead_m)
        gated_by = None
        if not self.uses_map:
            scores = goal_weight_scores(candidates, pose, goal, cfg.score)
        elif self.clearance is None or camera_blind(self._rgb):
            scores = self._map_scores(candidates, pose, goal)
            safe = self._map_safe(candidates, pose)
            if safe.any():
                scores = np.where(safe, scores, -np.inf)
        else:
            candidates, scores, gated_by = self._camera_gated(candidates, pose, goal)
        best = int(np.argmax(scores))
        self._track(candidates[best])
        self._info.update(candidates=np.asarray(candidates), scores=np.asarray(scores), chosen=best,
                          goal_xy=goal.tolist(), gated_by=gated_by)

    def _map_scores(self, candidates: np.ndarray, pose, goal: np.ndarray) -> np.ndarray:
        cfg = self.config
        return self.map.score(candidates, pose, goal, cfg.score, use_path_head=cfg.scoring == "map+path_head")

    def _map_safe(self, candidates: np.ndarray, pose) -> np.ndarray:
        """bool [K]: the candidates the map's safety gate passes (all of them with the gate off)."""
        if self.config.min_traversability <= 0:
            return np.ones(len(candidates), dtype=bool)
        return self.map.min_probability(candidates, pose) >= self.config.min_traversability

    def _camera_gated(self, samples: np.ndarray, pose, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
        """(candidates, scores with the dropped ones at -inf, which gates they passed) under the camera gate (see
        KiteRunnerConfig.camera_gate): the first of these sets with a member passing its gates is driven."""
        cfg, net = self.config, self.clearance
        arc_p = net.blocked_probability([self._rgb])[0]
        sets = [("samples", samples), ("lattice", self.lattice)] if "arc_lattice" not in cfg.candidates else \
            [("samples", samples)]
        judged = []
        for name, cands in sets:
            free = candidate_blocked(arc_p, net.arcs, net.config.arc_step_m, cands) <= cfg.max_blocked
            judged.append((name, cands, free, self._map_safe(cands, pose)))
        for want_map in (True, False):
            for name, cands, free, drivable in judged:
                ok = free & drivable if want_map else free
                if ok.any():
                    scores = np.where(ok, self._map_scores(cands, pose, goal), -np.inf)
                    return cands, scores, f"{name}: camera" + (" and map" if want_map else "")
        return samples, self._map_scores(samples, pose, goal), "none passed"
