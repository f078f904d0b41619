"""Local Planner targets: planning-call latency on 2 threads, and (with --data) quality on held-out parks.

    python benchmarks/local_planner.py [--checkpoint DIR] [--threads 2] [--repeats 21]
    python benchmarks/local_planner.py --data /work/data/sim_test      # also ADE ratio, obstacle hits, localisation

A planning call = encode the context and subgoal once, then denoise 8 candidates as one batch. Prints a table and
a final JSON line; timings are medians (the machine is shared, so also look at the spread).
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import torch

from kiterunner.local_planner.cli import DEFAULT_WEIGHTS
from kiterunner.local_planner.model import LocalPlanner

TARGETS_MS = {"ddpm": (50, 300.0), "ddim": (10, 60.0)}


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


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", default=str(DEFAULT_WEIGHTS))
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--repeats", type=int, default=21)
    p.add_argument("--data", default=None, help="held-out visualnav dataset for the quality targets")
    p.add_argument("--frame-stride", type=int, default=10)
    p.add_argument("--max-trajectories", type=int, default=None)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    model = LocalPlanner.from_pretrained(args.checkpoint)
    result: dict = {"threads": args.threads, "parameters": sum(q.numel() for q in model.parameters())}
    rows = []
    for sampler, (steps, target) in TARGETS_MS.items():
        times = time_planning(model, sampler, steps, args.repeats)
        med = statistics.median(times)
        result[f"{sampler}{steps}_median_ms"] = med
        result[f"{sampler}{steps}_ok"] = med <= target
        rows.append((f"{sampler.upper()} {steps} steps, 8 candidates", f"{med:.1f} ms median "
                     f"({min(times):.1f}-{max(times):.1f})", f"<= {target:.0f} ms", med <= target))
    if args.data:
        from kiterunner.evaluation.local_planner import EvalConfig, evaluate

        q = evaluate(model, args.data, EvalConfig(frame_stride=args.frame_stride,
                                                  max_trajectories=args.max_trajectories))
        result["quality"] = q
        rows += [
            ("min-over-8 ADE / straight-line ADE", f"{q['ade_ratio_to_baseline']:.3f} "
             f"({q['min_ade_m']:.3f} / {q['baseline_ade_m']:.3f} m)", "<= 0.5", q["ade_ratio_to_baseline"] <= 0.5),
            ("candidates hitting obstacles", f"{100 * q['candidate_hit_rate']:.2f}%", "<= 5%",
             q["candidate_hit_rate"] <= 0.05),
            ("true nearest node chosen", f"{100 * q['localisation_accuracy']:.1f}%", ">= 90%",
             q["localisation_accuracy"] >= 0.9),
        ]
        result["held_out_seeds"] = q["park_seeds"]
    w = max(len(r[0]) for r in rows)
    print(f"{'target':<{w}}  {'measured':<28}  {'goal':<8}  ok")
    for name, value, goal, ok in rows:
        print(f"{name:<{w}}  {value:<28}  {goal:<8}  {'yes' if ok else 'NO'}")
    print(json.dumps(result))


if __name__ == "__main__":
    main()
