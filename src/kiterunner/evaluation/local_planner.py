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
Localisation: route nodes every `node_every` frames of each trajectory; a Localiser (window, hysteresis) is run
over the frames in order; it is right when it picks a node whose frame is (one of) the closest in time to the
current frame. The raw argmin over the same window without hysteresis and the flicker count are reported too.

Only this evaluation code reads the simulator's ground truth; the planner itself sees dataset files.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from kiterunner.data.visualnav import VisualNavDataset
from kiterunner.errors import ConfigError, DatasetError
from kiterunner.geo import to_robot_frame, to_world_frame
from kiterunner.local_planner.data import FrameStore, gps_track, load_dataset, localisation_row
from kiterunner.local_planner.localise import Localiser
from kiterunner.local_planner.model import LocalPlanner

HELD_OUT_MIN_SEED = 1000


@dataclass(frozen=True)
class EvalConfig:
    frame_stride: int = 10
    num_candidates: int = 8
    sampler: str = "ddpm"
    steps: int | None = None
    batch_calls: int = 16
    node_every: int = 4
    localise_stride: int = 3
    window: int = 3
    margin: float = 1.0
    patience: int = 1
    seed: int = 0
    max_trajectories: int | None = None

    def __post_init__(self) -> None:
        for name in ("frame_stride", "num_candidates", "batch_calls", "node_every", "localise_stride", "window",
                     "patience"):
            if getattr(self, name) < 1:
                raise ConfigError(f"EvalConfig.{name} must be at least 1, got {getattr(self, name)}")
        if self.sampler not in ("ddpm", "ddim"):
            raise ConfigError(f"sampler must be 'ddpm' or 'ddim', got {self.sampler!r}")
        if self.max_trajectories is not None and self.max_trajectories < 1:
            raise ConfigError("max_trajectories must be at least 1")

    @property
    def denoising_steps(self) -> int | None:
        return self.steps if self.steps is not None else (10 if self.sampler == "ddim" else None)


def _park_maps(records) -> dict:
    from kiterunner.world import ParkConfig, generate_park, traversability_map

    maps = {}
    for r in records:
        park = (r.extras or {}).get("park")
        if not park:
            raise DatasetError(f"trajectory {r.name!r} has no park kind/seed in its side file: cannot score obstacles")
        size = float((r.extras.get("geo_frame") or {}).get("width_m", 200.0))
        key = (park["kind"], int(park["seed"]), size)
        if key not in maps:
            maps[key] = traversability_map(generate_park(ParkConfig(kind=key[0], seed=key[1], size_m=size)))
    return maps


def _park_key(r) -> tuple:
    p = r.extras["park"]
    return p["kind"], int(p["seed"]), float((r.extras.get("geo_frame") or {}).get("width_m", 200.0))


def evaluate(model: LocalPlanner, data_dir: str, cfg: EvalConfig | None = None, split: str = "all",
             on_error: str = "skip", progress: bool = True) -> dict:
    cfg = cfg or EvalConfig()
    mcfg = model.config
    if split == "all":
        ds = VisualNavDataset(data_dir, on_error=on_error)
        records = list(ds)
        if not records:
            raise DatasetError(f"no usable trajectories in {data_dir}")
    else:
        records, _ = load_dataset(data_dir, split, on_error=on_error)
    records = sorted(records, key=lambda r: r.name)[: cfg.max_trajectories]
    maps = _park_maps(records)
    rng = np.random.default_rng(cfg.seed)
    generator = torch.Generator().manual_seed(cfg.seed)
    model.eval()
    reach = mcfg.horizon * mcfg.waypoint_stride
    offsets = mcfg.context_stride * np.arange(-mcfg.context_size, 1)
    per_call = defaultdict(list)
    loc_right = loc_raw_right = loc_calls = flicker = 0
    for r in tqdm(records, desc="eval lp", unit="traj", disable=not progress):
        store = FrameStore.load([r], mcfg.image_size, progress=False)
        tmap = maps[_park_key(r)]
        gps_xy, compass, valid = gps_track(r.extras or {}, r.num_frames, r.positions, r.yaws)
        calls = list(range(0, r.num_frames - reach, cfg.frame_stride))
        for start in range(0, len(calls), cfg.batch_calls):
            ts = np.array(calls[start:start + cfg.batch_calls])
            ks = np.minimum(rng.integers(mcfg.min_goal_steps, mcfg.max_goal_steps + 1, len(ts)), r.num_frames - 1 - ts)
            ctx = store.get(np.zeros(len(ts) * len(offsets), int), np.clip(ts[:, None] + offsets, 0, None).ravel())
            ctx = ctx.view(len(ts), len(offsets), 3, mcfg.image_size, mcfg.image_size)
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
        # Localisation along this trajectory's own route.
        nodes = np.arange(0, r.num_frames, cfg.node_every)
        node_imgs = store.frames[torch.from_numpy(nodes)].permute(0, 2, 3, 1).numpy()
        localiser = Localiser(model, list(node_imgs), window=cfg.window, margin=cfg.margin, patience=cfg.patience)
        history = []
        for t in range(0, r.num_frames, cfg.localise_stride):
            ctx = store.get(np.zeros(len(offsets), int), np.clip(t + offsets, 0, None))
            node = localiser.update(ctx)
            gap = np.abs(nodes - t)
            best = gap.min()
            loc_right += int(gap[node] == best)
            raw = min(localiser.last_distances, key=localiser.last_distances.get)
            loc_raw_right += int(gap[raw] == best)
            loc_calls += 1
            if len(history) >= 2 and node != history[-1] and node == history[-2]:
                flicker += 1
            if not history or node != history[-1]:
                history.append(node)
    seeds = sorted({s for (_, s, _) in maps})
    n = len(per_call["ade"])
    if n == 0:
        raise DatasetError(f"no trajectory in {data_dir} is longer than the prediction reach of {reach} frames")
    mean = {k: float(np.mean(v)) for k, v in per_call.items()}
    return {
        "trajectories": len(records), "planning_calls": n, "park_seeds": seeds,
        "held_out": all(s >= HELD_OUT_MIN_SEED for s in seeds), "candidates": cfg.num_candidates,
        "sampler": cfg.sampler, "steps": cfg.denoising_steps or mcfg.diffusion_train_steps,
        "min_ade_m": mean["ade"], "min_fde_m": mean["fde"], "baseline_ade_m": mean["baseline_ade"],
        "baseline_fde_m": mean["baseline_fde"], "oracle_baseline_ade_m": mean["oracle_ade"],
        "calls_with_fix": len(per_call["baseline_ade"]),
        "ade_ratio_to_baseline": mean["ade_with_fix"] / max(mean["baseline_ade"], 1e-9),
        "ade_ratio_to_oracle_baseline": mean["ade"] / max(mean["oracle_ade"], 1e-9),
        "candidate_hit_rate": mean["hit"], "expert_hit_rate": mean["expert_hit"],
        "baseline_hit_rate": mean["baseline_hit"], "diversity_m": mean["diversity"],
        "localisation_accuracy": loc_right / max(loc_calls, 1),
        "localisation_raw_accuracy": loc_raw_right / max(loc_calls, 1), "localisation_calls": loc_calls,
        "localisation_flickers": flicker,
    }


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


def format_table(result: dict) -> str:
    rows = [
        ("trajectories / planning calls", f"{result['trajectories']} / {result['planning_calls']}"),
        ("park seeds (held out)", f"{result['park_seeds']} ({result['held_out']})"),
        ("sampler", f"{result['sampler']} {result['steps']} steps, {result['candidates']} candidates"),
        (f"min-over-{result['candidates']} ADE / FDE (m)", f"{result['min_ade_m']:.3f} / {result['min_fde_m']:.3f}"),
        ("straight line, GPS subgoal: ADE / FDE (m)", f"{result['baseline_ade_m']:.3f} / {result['baseline_fde_m']:.3f}"),
        ("straight line, true subgoal: ADE (m)", f"{result['oracle_baseline_ade_m']:.3f}"),
        ("ADE ratio vs baseline (target <= 0.5)", f"{result['ade_ratio_to_baseline']:.3f}"),
        ("ADE ratio vs true-subgoal baseline", f"{result['ade_ratio_to_oracle_baseline']:.3f}"),
        ("candidates hitting obstacles (target <= 5%)", f"{100 * result['candidate_hit_rate']:.2f}%"),
        ("expert / baseline hitting (reference)",
         f"{100 * result['expert_hit_rate']:.2f}% / {100 * result['baseline_hit_rate']:.2f}%"),
        ("candidate diversity (m)", f"{result['diversity_m']:.3f}"),
        ("nearest node chosen (target >= 90%)", f"{100 * result['localisation_accuracy']:.1f}%"),
        ("  without hysteresis / flickers",
         f"{100 * result['localisation_raw_accuracy']:.1f}% / {result['localisation_flickers']}"),
    ]
    w = max(len(a) for a, _ in rows)
    return "\n".join(f"{a:<{w}}  {b}" for a, b in rows)
