"""Evaluation of the Local Planner on held-out parks (`kiterunner lp eval`).

Per planning call (every `frame_stride`-th frame of every trajectory, subgoal k ~ U{min_goal_steps..max_goal_steps}
frames ahead, goal-conditioned mode):
- min-over-N ADE / FDE (metres) of the N candidates against the expert's next H waypoints (robot frame, true pose);
- the straight-line-to-subgoal baseline: it drives straight towards the subgoal at the expert's mean speed over
  the trajectory (its mean distance per frame), so waypoint i (at i*waypoint_stride frames) lies
  i*waypoint_stride*speed along the unit direction to the subgoal. Only the direction comes from the subgoal
  position, so noise in its distance is not amplified. It uses the same subgoal position the model is given (from
  the recorded GPS fixes and compass: `baseline_ade_m`, over the calls where both fixes exist; the ratio compares
  the model on those calls), and also the true one (`oracle_baseline_ade_m`, a bound the model never sees);
- obstacle hits: a candidate hits if the polyline from the robot through its waypoints, placed with the true pose,
  leaves the ground-truth traversable area of the park (kiterunner.world's traversability map, inflated by the
  robot radius); the expert's own future is scored the same way for reference;
- diversity: mean pairwise distance between candidates (mean over waypoints), metres.
Calls whose future (the prediction reach) overlaps a deliberate bump or its recovery (the side file's `manoeuvres`)
are left out unless `include_manoeuvres`: the planner is not trained to imitate them. Their count is reported.

Localisation, two ways; a Localiser (window, hysteresis) is run over the drive's frames in order, and the raw argmin
over the same window without hysteresis and the flicker count are reported too:
- against a separate exploration's views (what the robot faces: a graph recorded on another drive): a route node
  every `view_spacing_m` of the drive's travel, rendered from that place with a small pose offset (N(0,
  `view_offset_m`) per axis, kept only on free ground; N(0, `view_heading_deg`) in heading) at a random time, so
  the pedestrians are elsewhere. It is right when it picks the node nearest to the robot's true position;
- against the drive's own frames (easier: some query frames are node images): a node every `node_every` frames;
  right when it picks a node whose frame is (one of) the closest in time to the current frame.

Only this evaluation code reads the simulator's ground truth; the planner itself sees dataset files.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np
import torch
from tqdm import tqdm

from kiterunner.catalogue import HELD_OUT_MIN_SEED
from kiterunner.data.visualnav import TrajectoryRecord, VisualNavDataset
from kiterunner.errors import ConfigError, DatasetError
from kiterunner.geo import to_robot_frame, to_world_frame
from kiterunner.graph.build import subsample_by_travel
from kiterunner.local_planner.config import LocalPlannerConfig
from kiterunner.local_planner.data import FrameStore, gps_track, in_manoeuvre, load_dataset
from kiterunner.local_planner.localise import Localiser
from kiterunner.local_planner.model import LocalPlanner, localisation_row

if TYPE_CHECKING:
    from kiterunner.world import ParkRenderer, TraversabilityMap


VIEW_TIME_SPAN_S = 600.0  # exploration views are rendered at a random time in 0..this (drives start in it too)


@dataclass(frozen=True)
class EvalConfig:
    """Settings of the evaluation (see the module docstring); node spacings in frames or metres as named."""

    frame_stride: int = 10
    num_candidates: int = 8
    sampler: str = "ddpm"
    steps: int | None = None
    batch_calls: int = 16
    include_manoeuvres: bool = False
    node_every: int = 4
    localise_stride: int = 3
    window: int = 3
    margin: float = 1.0
    patience: int = 1
    view_spacing_m: float = 4.0
    view_offset_m: float = 0.5
    view_heading_deg: float = 10.0
    seed: int = 0
    max_trajectories: int | None = None
    allow_training_parks: bool = False  # only tests on tiny collections may set this

    def __post_init__(self) -> None:
        for name in ("frame_stride", "num_candidates", "batch_calls", "node_every", "localise_stride", "window",
                     "patience"):
            if getattr(self, name) < 1:
                raise ConfigError(f"EvalConfig.{name} must be at least 1, got {getattr(self, name)}")
        if self.sampler not in ("ddpm", "ddim"):
            raise ConfigError(f"sampler must be 'ddpm' or 'ddim', got {self.sampler!r}")
        if self.max_trajectories is not None and self.max_trajectories < 1:
            raise ConfigError("max_trajectories must be at least 1")
        if not (math.isfinite(self.view_spacing_m) and self.view_spacing_m > 0):
            raise ConfigError(f"EvalConfig.view_spacing_m must be positive, got {self.view_spacing_m}")
        for name in ("view_offset_m", "view_heading_deg"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0):
                raise ConfigError(f"EvalConfig.{name} must be a non-negative number, got {getattr(self, name)}")

    @property
    def denoising_steps(self) -> int | None:
        return self.steps if self.steps is not None else (10 if self.sampler == "ddim" else None)


def _park_key(r: TrajectoryRecord) -> tuple:
    park = (r.extras or {}).get("park")
    if not park:
        raise DatasetError(f"trajectory {r.name!r} has no park kind/seed in its side file: cannot score obstacles")
    try:
        return str(park["kind"]), int(park["seed"]), float((r.extras.get("geo_frame") or {}).get("width_m", 200.0))
    except (KeyError, TypeError, ValueError):
        raise DatasetError(f"trajectory {r.name!r}: its side file's park {park!r} needs a kind and an integer "
                           "seed") from None


def _parks(records: list[TrajectoryRecord]) -> dict:
    """(park, traversability map) of every park the records drive in, by _park_key."""
    from kiterunner.world import ParkConfig, generate_park, traversability_map

    out = {}
    for key in dict.fromkeys(_park_key(r) for r in records):
        park = generate_park(ParkConfig(kind=key[0], seed=key[1], size_m=key[2]))
        out[key] = park, traversability_map(park)
    return out


def exploration_views(renderer: ParkRenderer, tmap: TraversabilityMap, positions: np.ndarray, yaws: np.ndarray,
                      cfg: EvalConfig, rng: np.random.Generator) -> tuple[np.ndarray, list[np.ndarray]]:
    """Route nodes along a drive as a separate exploration would have recorded them (see the module docstring):
    their positions [M, 2] (local metres) and first-person views."""
    travel = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(positions, axis=0), axis=1))])
    idx = subsample_by_travel(travel, cfg.view_spacing_m)
    xy = positions[idx] + rng.normal(0.0, cfg.view_offset_m, (len(idx), 2))
    off = ~np.asarray(tmap.is_free(xy[:, 0], xy[:, 1]), bool)
    xy[off] = positions[idx][off]
    yaw = yaws[idx] + rng.normal(0.0, math.radians(cfg.view_heading_deg), len(idx))
    times = rng.uniform(0.0, VIEW_TIME_SPAN_S, len(idx))
    return xy, [renderer.fpv(float(x), float(y), float(a), t=float(t)) for (x, y), a, t in zip(xy, yaw, times)]


def _contexts(store: FrameStore, mcfg: LocalPlannerConfig, ts: np.ndarray) -> torch.Tensor:
    """The model's context frames (oldest first) ending at each frame of ts, of a one-drive store: [T, C, 3, S, S]."""
    offsets = mcfg.context_stride * np.arange(-mcfg.context_size, 1)
    frames = store.get(np.zeros(len(ts) * len(offsets), int), np.clip(ts[:, None] + offsets, 0, None).ravel())
    return frames.view(len(ts), len(offsets), 3, mcfg.image_size, mcfg.image_size)


def _localise(model: LocalPlanner, node_images: list[np.ndarray], store: FrameStore, node_cost: np.ndarray,
              cfg: EvalConfig, tally: Counter) -> None:
    """Run a Localiser over the route `node_images` along a drive's frames in order (every localise_stride-th);
    a pick at frame t is right when its node_cost[t] ([num_frames, nodes], lower is nearer the truth) is lowest."""
    localiser = Localiser(model, node_images, window=cfg.window, margin=cfg.margin, patience=cfg.patience)
    tally["nodes"] += len(node_images)
    history: list[int] = []
    for t in range(0, len(node_cost), cfg.localise_stride):
        node = localiser.update(_contexts(store, model.config, np.array([t]))[0])
        cost = node_cost[t]
        raw = min(localiser.last_distances, key=localiser.last_distances.get)
        tally["right"] += int(cost[node] == cost.min())
        tally["raw_right"] += int(cost[raw] == cost.min())
        tally["calls"] += 1
        if len(history) >= 2 and node != history[-1] and node == history[-2]:
            tally["flickers"] += 1
        if not history or node != history[-1]:
            history.append(node)


def _records(root: str | Path, split: str, on_error: str) -> list[TrajectoryRecord]:
    if split != "all":
        return load_dataset(root, split, on_error=on_error)[0]
    records = list(VisualNavDataset(root, on_error=on_error))
    if not records:
        raise DatasetError(f"no usable trajectories in {root}")
    return records


def evaluate(model: LocalPlanner, data: str | Path | Sequence[str | Path], cfg: EvalConfig | None = None,
             split: str = "all", on_error: str = "skip", progress: bool = True) -> dict:
    """The figures of the module docstring over the trajectories of one dataset folder or several (e.g. one per
    park kind); JSON-ready, with null where nothing was measured."""
    from kiterunner.world import ParkRenderer

    cfg = cfg or EvalConfig()
    mcfg = model.config
    roots = [data] if isinstance(data, (str, Path)) else list(data)
    records = [r for root in roots for r in _records(root, split, on_error)]
    records = sorted(records, key=lambda r: r.name)[: cfg.max_trajectories]
    training = sorted({k[1] for k in map(_park_key, records) if k[1] < HELD_OUT_MIN_SEED})
    if training and not cfg.allow_training_parks:
        raise ConfigError(f"the data drive in training parks (seeds {training[:5]}{'...' if len(training) > 5 else ''}"
                          f"); the Local Planner is evaluated on held-out parks, seeds >= {HELD_OUT_MIN_SEED}")
    for r in records:  # malformed GPS is refused by name before any work starts
        try:
            gps_track(r.extras or {}, r.num_frames, r.positions, r.yaws)
        except DatasetError as exc:
            raise DatasetError(f"trajectory {r.name!r}: {exc}") from None
    parks = _parks(records)
    rng = np.random.default_rng(cfg.seed)
    view_rng = np.random.default_rng([cfg.seed, 1])  # its own stream: the planning calls draw the same subgoals
    generator = torch.Generator().manual_seed(cfg.seed)
    model.eval()
    reach = mcfg.horizon * mcfg.waypoint_stride
    per_call = defaultdict(list)
    in_manoeuvres = 0
    skipped: list[tuple[str, str]] = []
    own, explored = Counter(), Counter()
    bar = tqdm(total=len(records), desc="eval lp", unit="traj", disable=not progress)
    for key, group in itertools.groupby(sorted(records, key=_park_key), key=_park_key):  # one renderer per park
        park, tmap = parks[key]
        group = list(group)
        height, width = group[0].load_image(0).shape[:2]
        with ParkRenderer(park, width, height) as renderer:
            for r in group:
                try:
                    store = FrameStore.load([r], mcfg.image_size, progress=False)
                except (OSError, ValueError) as exc:  # a corrupt frame: leave this trajectory out, as a missing one
                    warnings.warn(f"skipping trajectory {r.name!r}: a frame is unreadable ({exc})", stacklevel=2)
                    skipped.append((r.name, f"unreadable frame: {exc}"))
                    bar.update()
                    continue
                bumpy = in_manoeuvre(r)
                calls = []
                for t in range(0, r.num_frames - reach, cfg.frame_stride):
                    overlaps = bool(bumpy[t:t + reach + 1].any())
                    in_manoeuvres += overlaps
                    if cfg.include_manoeuvres or not overlaps:
                        calls.append(t)
                _plan_and_score(model, store, r, calls, tmap, cfg, rng, generator, per_call)
                # Localisation against a separate exploration's views of the places along this drive ...
                node_xy, views = exploration_views(renderer, tmap, r.positions, r.yaws, cfg, view_rng)
                _localise(model, views, store, np.linalg.norm(r.positions[:, None] - node_xy[None], axis=-1), cfg,
                          explored)
                # ... and against nodes taken from this drive's own frames.
                nodes = np.arange(0, r.num_frames, cfg.node_every)
                _localise(model, list(store.frames[torch.from_numpy(nodes)].permute(0, 2, 3, 1).numpy()), store,
                          np.abs(np.arange(r.num_frames)[:, None] - nodes[None]), cfg, own)
                bar.update()
    bar.close()
    seeds = sorted({s for (_, s, _) in parks})
    n = len(per_call["ade"])
    if n == 0:
        raise DatasetError(f"no trajectory in {', '.join(map(str, roots))} has {reach} frames (the prediction reach) "
                           "to score" + ("" if cfg.include_manoeuvres else " outside bump manoeuvres"))
    mean = {k: _mean(per_call[k]) for k in ("ade", "fde", "baseline_ade", "baseline_fde", "oracle_ade", "ade_with_fix",
                                            "hit", "expert_hit", "baseline_hit", "diversity")}
    result = {
        "trajectories": len(records), "planning_calls": n, "calls_in_manoeuvres": in_manoeuvres,
        "calls_in_manoeuvres_skipped": 0 if cfg.include_manoeuvres else in_manoeuvres,
        "manoeuvres_included": cfg.include_manoeuvres,
        "park_seeds": seeds, "held_out": all(s >= HELD_OUT_MIN_SEED for s in seeds), "skipped": skipped,
        "candidates": cfg.num_candidates, "sampler": cfg.sampler,
        "steps": cfg.denoising_steps or mcfg.diffusion_train_steps,
        "min_ade_m": mean["ade"], "min_fde_m": mean["fde"], "baseline_ade_m": mean["baseline_ade"],
        "baseline_fde_m": mean["baseline_fde"], "oracle_baseline_ade_m": mean["oracle_ade"],
        "calls_with_fix": len(per_call["baseline_ade"]),
        "ade_ratio_to_baseline": _ratio(mean["ade_with_fix"], mean["baseline_ade"]),
        "ade_ratio_to_oracle_baseline": _ratio(mean["ade"], mean["oracle_ade"]),
        "candidate_hit_rate": mean["hit"], "expert_hit_rate": mean["expert_hit"],
        "baseline_hit_rate": mean["baseline_hit"], "diversity_m": mean["diversity"],
    }
    for name, tally in (("exploration_views", explored), ("own_frames", own)):
        result.update({
            f"localisation_{name}_accuracy": _ratio(tally["right"], tally["calls"]),
            f"localisation_{name}_raw_accuracy": _ratio(tally["raw_right"], tally["calls"]),
            f"localisation_{name}_calls": tally["calls"], f"localisation_{name}_nodes": tally["nodes"],
            f"localisation_{name}_flickers": tally["flickers"],
        })
    return result


def _plan_and_score(model: LocalPlanner, store: FrameStore, r: TrajectoryRecord, calls: list[int],
                    tmap: TraversabilityMap, cfg: EvalConfig, rng: np.random.Generator, generator: torch.Generator,
                    per_call: dict) -> None:
    """Plan at the frames `calls` of drive r (in batches, subgoals drawn from rng) and score every call."""
    mcfg = model.config
    gps_xy, compass, valid = gps_track(r.extras or {}, r.num_frames, r.positions, r.yaws)
    for start in range(0, len(calls), cfg.batch_calls):
        ts = np.array(calls[start:start + cfg.batch_calls])
        ks = np.minimum(rng.integers(mcfg.min_goal_steps, mcfg.max_goal_steps + 1, len(ts)), r.num_frames - 1 - ts)
        ctx = _contexts(store, mcfg, ts)
        goal = store.get(np.zeros(len(ts), int), ts + ks)
        loc = np.zeros((len(ts), 5), np.float32)
        gps_goal = np.zeros((len(ts), 2))
        fix_ok = np.zeros(len(ts), bool)
        for i, (t, k) in enumerate(zip(ts, ks)):
            rel = to_robot_frame(gps_xy[t + k], gps_xy[t], float(compass[t]))
            gps_goal[i] = rel
            fix_ok[i] = valid[t] and valid[t + k]
            if fix_ok[i]:
                loc[i] = localisation_row(rel[0], rel[1], float(compass[t + k] - compass[t]), mcfg)
        enc = model.encode(ctx, goal, torch.from_numpy(loc), torch.zeros(len(ts), dtype=torch.bool))
        cands = model.sample(enc, cfg.num_candidates, cfg.sampler, cfg.denoising_steps, generator).numpy()
        for i, (t, k) in enumerate(zip(ts, ks)):
            _score_call(per_call, cands[i], r, int(t), int(k), gps_goal[i], bool(fix_ok[i]), tmap, mcfg)


def _mean(values: list) -> float | None:
    return float(np.mean(values)) if len(values) else None


def _ratio(a: float | None, b: float | None) -> float | None:
    """a / b, or None (JSON null) when either is missing or b is 0."""
    return None if a is None or not b else float(a) / float(b)


def _score_call(out: dict, cands: np.ndarray, r, t: int, k: int, gps_goal: np.ndarray, fix_ok: bool, tmap, mcfg
                ) -> None:
    steps = t + mcfg.waypoint_stride * np.arange(1, mcfg.horizon + 1)
    pose, yaw = r.positions[t], float(r.yaws[t])
    expert = to_robot_frame(r.positions[steps], pose, yaw)
    err = np.linalg.norm(cands - expert[None], axis=-1)  # [N, H]
    out["ade"].append(err.mean(1).min())
    out["fde"].append(err[:, -1].min())
    speed = float(np.linalg.norm(np.diff(r.positions, axis=0), axis=1).mean())  # metres per frame
    along = (mcfg.waypoint_stride * speed * np.arange(1, mcfg.horizon + 1))[:, None]

    def straight_towards(goal: np.ndarray) -> np.ndarray:
        return along * goal[None] / max(float(np.linalg.norm(goal)), 1e-6)

    baseline = straight_towards(gps_goal)
    oracle = straight_towards(to_robot_frame(r.positions[t + k], pose, yaw))
    if fix_ok:  # without both fixes the baseline has no subgoal position; compare on the calls that have them
        out["baseline_ade"].append(np.linalg.norm(baseline - expert, axis=-1).mean())
        out["baseline_fde"].append(np.linalg.norm(baseline[-1] - expert[-1]))
        out["ade_with_fix"].append(err.mean(1).min())
    out["oracle_ade"].append(np.linalg.norm(oracle - expert, axis=-1).mean())

    def hits(path_robot: np.ndarray) -> bool:
        world = to_world_frame(path_robot, pose, yaw)
        return not tmap.path_free(np.vstack([pose[None], world]))

    out["hit"].append(np.mean([hits(c) for c in cands]))
    out["expert_hit"].append(float(hits(expert)))
    out["baseline_hit"].append(float(hits(baseline)))
    n = len(cands)
    if n > 1:
        pair = np.linalg.norm(cands[:, None] - cands[None], axis=-1).mean(-1)
        out["diversity"].append(pair.sum() / (n * (n - 1)))
    else:
        out["diversity"].append(0.0)


def _fmt(value: float | None, spec: str, scale: float = 1.0, unit: str = "") -> str:
    return "n/a" if value is None else f"{scale * value:{spec}}{unit}"


def format_table(result: dict) -> str:
    """The figures of evaluate() as a two-column table, each labelled with what it measures."""
    r, n = result, result["candidates"]
    bumpy = (f"{r['calls_in_manoeuvres']} scored (included on request)" if r["manoeuvres_included"]
             else f"{r['calls_in_manoeuvres_skipped']} left out")
    rows = [
        ("trajectories / planning calls scored", f"{r['trajectories']} / {r['planning_calls']}"),
        ("planning calls whose future overlaps a deliberate bump", bumpy),
        ("park seeds (all held out)", f"{r['park_seeds']} ({'yes' if r['held_out'] else 'NO'})"),
        ("sampler", f"{r['sampler']} {r['steps']} steps, {n} candidates"),
        (f"min-over-{n} ADE / FDE to the expert (m)", f"{_fmt(r['min_ade_m'], '.3f')} / {_fmt(r['min_fde_m'], '.3f')}"),
        ("straight line to the GPS subgoal: ADE / FDE (m)",
         f"{_fmt(r['baseline_ade_m'], '.3f')} / {_fmt(r['baseline_fde_m'], '.3f')} ({r['calls_with_fix']} calls "
         "with both fixes)"),
        ("straight line to the true subgoal: ADE (m)", _fmt(r["oracle_baseline_ade_m"], ".3f")),
        ("ADE ratio to the GPS straight line (target <= 0.5)", _fmt(r["ade_ratio_to_baseline"], ".3f")),
        ("ADE ratio to the true-subgoal straight line", _fmt(r["ade_ratio_to_oracle_baseline"], ".3f")),
        ("candidates leaving free ground (target <= 5%)", _fmt(r["candidate_hit_rate"], ".2f", 100, "%")),
        ("expert / GPS straight line leaving free ground (reference)",
         f"{_fmt(r['expert_hit_rate'], '.2f', 100, '%')} / {_fmt(r['baseline_hit_rate'], '.2f', 100, '%')}"),
        ("candidate diversity: mean pairwise distance (m)", _fmt(r["diversity_m"], ".3f")),
    ]
    for name, label, target in (("exploration_views", "localisation against a separate exploration's views",
                                 " (target >= 90%)"),
                                ("own_frames", "localisation against the drive's own frames (easier)", "")):
        key = f"localisation_{name}"
        rows += [
            (f"{label}: nearest node chosen{target}", _fmt(r[f"{key}_accuracy"], ".1f", 100, "%")),
            ("  without hysteresis / flickers / calls / nodes",
             f"{_fmt(r[f'{key}_raw_accuracy'], '.1f', 100, '%')} / {r[f'{key}_flickers']} / {r[f'{key}_calls']} / "
             f"{r[f'{key}_nodes']}"),
        ]
    w = max(len(a) for a, _ in rows)
    return "\n".join(f"{a:<{w}}  {b}" for a, b in rows)
