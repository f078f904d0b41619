"""Local Planner targets: planning-call latency on 2 threads, and (with --quality) quality on held-out parks.

    python benchmarks/local_planner.py [--checkpoint DIR] [--threads 2] [--repeats 21]
    python benchmarks/local_planner.py --quality        # also ADE ratio, obstacle hits, localisation (~10-15 min)
    python benchmarks/local_planner.py --data DIR...    # the same on existing held-out dataset folders

A planning call = encode the context and subgoal once, then denoise 8 candidates as one batch. Timings are
medians (the machine is shared, so also look at the spread).
--quality collects its own held-out data first: `--per-park` expert drives in each park of `--seeds` (>= 1000,
never trained on) of both kinds, with kiterunner.data.collect, into `--data-dir`/<kind> (default under runs/,
named by the settings). The collection resumes and is reused once complete. Then the evaluation of
`kiterunner lp eval` runs on it (on 1 thread, that command's default). Prints a table of the targets, the
evaluation's full table and a final JSON line.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.local_planner import default_weights
from kiterunner.local_planner.model import LocalPlanner

TARGETS_MS = {"ddpm": (50, 300.0), "ddim": (10, 60.0)}
RUNS = Path(__file__).resolve().parent.parent / "runs" / "benchmarks"


def time_planning(model: LocalPlanner, sampler: str, steps: int, repeats: int, candidates: int = 8) -> list[float]:
    rng = np.random.default_rng(0)
    size = 96  # the dataset's frame size: resizing is part of the call
    frames = [rng.integers(0, 255, (size, size, 3), dtype=np.uint8) for _ in range(model.config.context_frames)]
    goal = rng.integers(0, 255, (size, size, 3), dtype=np.uint8)
    times = []
    for i in range(repeats + 2):
        t0 = time.perf_counter()
        model.plan(frames, goal, (2.5, 0.3, 0.1), candidates, sampler, steps, seed=i)
        if i >= 2:  # two warm-up calls
            times.append((time.perf_counter() - t0) * 1000.0)
    return times


def held_out_seeds(text: str) -> tuple[int, ...]:
    """The park seeds of --seeds; refused unless all are held out."""
    from kiterunner.data.collect import parse_seed_range
    from kiterunner.evaluation.local_planner import HELD_OUT_MIN_SEED

    seeds = parse_seed_range(text)
    if min(seeds) < HELD_OUT_MIN_SEED:
        raise ConfigError(f"--seeds must be held-out parks (>= {HELD_OUT_MIN_SEED}), got {min(seeds)}")
    return seeds


def held_out_collection(out: Path, seeds: tuple[int, ...], per_park: int, workers: int) -> list[Path]:
    """Collect (or finish collecting) the held-out drives of each kind into OUT/<kind>; returns those folders.
    A folder holding other drives is refused: the figures would not be of the requested set."""
    from kiterunner.catalogue import KINDS
    from kiterunner.data.collect import CollectConfig, collect, trajectory_name
    from kiterunner.data.visualnav import VisualNavDataset

    folders = []
    for kind in KINDS:
        folder = out / kind
        collect(CollectConfig(kind=kind, seeds=seeds, per_park=per_park, workers=workers), folder)
        names = VisualNavDataset(folder, on_error="skip").names
        extra = sorted(set(names) - {trajectory_name(kind, s, i) for s in seeds for i in range(per_park)})
        if extra:
            raise ConfigError(f"{folder} also holds other drives ({', '.join(extra[:3])}, ...); give another "
                              "--data-dir")
        folders.append(folder)
    return folders


def _row(name: str, value: float | None, text: Callable[[float], str], goal: str,
         ok: Callable[[float], bool] | None) -> tuple[str, str, str, str]:
    """A target row; value None (nothing to measure) reads n/a and fails its target; ok None: no target."""
    if value is None:
        return name, "n/a", goal, "NO"
    return name, text(value), goal, "-" if ok is None else ("yes" if ok(value) else "NO")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", default=str(default_weights()))
    p.add_argument("--threads", type=int, default=2, help="torch threads for the timings (the evaluation uses 1)")
    p.add_argument("--repeats", type=int, default=21)
    src = p.add_mutually_exclusive_group()
    src.add_argument("--quality", action="store_true", help="collect held-out drives and measure the quality targets")
    src.add_argument("--data", nargs="+", default=None,
                     help="measure the quality targets on these existing held-out dataset folders")
    p.add_argument("--data-dir", default=None, help="--quality: cache folder of the collection "
                   "(default runs/benchmarks/local_planner_heldout_<seeds>_x<per-park>)")
    p.add_argument("--seeds", default="1000-1002", help="--quality: held-out park seeds of each kind")
    p.add_argument("--per-park", type=int, default=16, help="--quality: expert drives per park (default 16)")
    p.add_argument("--workers", type=int, default=1, help="--quality: collection worker processes")
    p.add_argument("--frame-stride", type=int, default=20, help="plan at every n-th frame (default 20)")
    p.add_argument("--max-trajectories", type=int, default=None)
    p.add_argument("--include-manoeuvres", action="store_true",
                   help="also score planning calls whose future overlaps a deliberate bump")
    args = p.parse_args()
    try:
        seeds = held_out_seeds(args.seeds) if args.quality else ()
    except ConfigError as exc:
        p.error(str(exc))
    torch.set_num_threads(args.threads)
    model = LocalPlanner.from_pretrained(args.checkpoint)
    result: dict = {"threads": args.threads, "parameters": sum(q.numel() for q in model.parameters())}
    rows = []
    for sampler, (steps, target) in TARGETS_MS.items():
        times = time_planning(model, sampler, steps, args.repeats)
        med = statistics.median(times)
        result[f"{sampler}{steps}_median_ms"] = med
        result[f"{sampler}{steps}_ok"] = med <= target
        rows.append(_row(f"{sampler.upper()} {steps} steps, 8 candidates", med,
                         lambda v, times=times: f"{v:.1f} ms median ({min(times):.1f}-{max(times):.1f})",
                         f"<= {target:.0f} ms", lambda v, target=target: v <= target))
    table = None
    if args.quality or args.data:
        from kiterunner.evaluation.local_planner import EvalConfig, evaluate, format_table

        data = args.data
        if args.quality:
            out = Path(args.data_dir or RUNS / f"local_planner_heldout_{args.seeds}_x{args.per_park}")
            t0 = time.perf_counter()
            try:
                data = held_out_collection(out, seeds, args.per_park, args.workers)
            except KiterunnerError as exc:
                p.error(str(exc))
            result.update({"collect_minutes": (time.perf_counter() - t0) / 60, "seeds": list(seeds),
                           "per_park": args.per_park})
        torch.set_num_threads(1)  # as `kiterunner lp eval` runs by default; on a shared machine 2 threads thrash
        t0 = time.perf_counter()
        q = evaluate(model, data, EvalConfig(frame_stride=args.frame_stride, max_trajectories=args.max_trajectories,
                                             include_manoeuvres=args.include_manoeuvres))
        result.update({"data": [str(Path(d).resolve()) for d in data], "eval_minutes": (time.perf_counter() - t0) / 60,
                       "held_out_seeds": q["park_seeds"], "quality": q})
        table = format_table(q)
        ratio, hits = q["ade_ratio_to_baseline"], q["candidate_hit_rate"]
        explored, own = q["localisation_exploration_views_accuracy"], q["localisation_own_frames_accuracy"]
        rows += [
            _row("min-over-8 ADE / straight line to the GPS subgoal", ratio,
                 lambda v: f"{v:.3f} ({q['min_ade_m']:.3f} / {q['baseline_ade_m']:.3f} m)", "<= 0.5",
                 lambda v: v <= 0.5),
            _row("candidates leaving free ground", hits, lambda v: f"{100 * v:.2f}%", "<= 5%", lambda v: v <= 0.05),
            _row("nearest node chosen, separate exploration's views", explored, lambda v: f"{100 * v:.1f}%",
                 ">= 90%", lambda v: v >= 0.9),
            _row("nearest node chosen, drive's own frames (easier)", own, lambda v: f"{100 * v:.1f}%", "-", None),
        ]
    w, v = max(len(r[0]) for r in rows), max(len(r[1]) for r in rows)
    print(f"{'target':<{w}}  {'measured':<{v}}  {'goal':<9}  ok")
    for name, value, goal, ok in rows:
        print(f"{name:<{w}}  {value:<{v}}  {goal:<9}  {ok}")
    if table:
        print(f"\n{table}")
    print(json.dumps(result, allow_nan=False))


if __name__ == "__main__":
    main()
