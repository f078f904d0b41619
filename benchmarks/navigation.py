"""Navigation benchmark: KiteRunner and its ablations in closed loop on held-out parks, measured as in the paper.

    python benchmarks/navigation.py [--kinds structured,unstructured] [--park-seed 1000] [--trials 20]
                                    [--methods kiterunner,lp-only,gp-only] [--sampler ddpm] [--workers 2]
                                    [--out runs/bench_navigation] [--speed-only]

It makes its own held-out data (exploration graph, orthophoto and tasks of each park) and resumes an interrupted
run from OUT. Targets (issue "KiteRunner drives itself"): KiteRunner PE <= 1.05 in both parks, IC <= 1 per trial
structured and <= 2 unstructured, success >= 90 %; each ablation worse than KiteRunner on PE and IC with p < 0.05;
one planning cycle <= 250 ms (DDPM-50) and <= 80 ms (DDIM-10) for one trial, <= 60 ms per trial batched with
DDPM-50; 20 KiteRunner trials of one park in <= 20 minutes. Prints the tables and a final JSON line.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

TARGETS = {"pe": 1.05, "ic_structured": 1.0, "ic_unstructured": 2.0, "success": 0.9, "p": 0.05,
           "cycle_ddpm_ms": 250.0, "cycle_ddim_ms": 80.0, "cycle_ddpm_batched_ms": 60.0, "trials20_min": 20.0}


def planning_cycle_ms(assets, kind: str, seed: int, sampler: str, batch: int, cycles: int = 12) -> float:
    """Median wall time per trial of one planning cycle for `batch` KiteRunner trials in lockstep, on real
    observations of the park (the first cycles, which load models and maps, are left out)."""
    import torch

    from kiterunner.navigation import NavigationTask, Observation, make_policy
    from kiterunner.world import ParkConfig, ParkEnv

    torch.set_num_threads(1)
    spec = assets.tasks[0]
    env = ParkEnv(park_config=ParkConfig(kind=kind, seed=seed), action_mode="waypoint", camera_hz=5.0)
    obs, _ = env.reset(seed=0, options={"start": spec.start})
    policies = [make_policy("kiterunner", sampler=sampler, seed=k) for k in range(batch)]
    for p in policies:
        p.reset(NavigationTask(spec.instruction, assets.graph_dir, assets.orthophoto))
    times = []
    period = policies[0].config.plan_period_s
    for c in range(cycles + 2):
        o = Observation.from_env(obs)
        o = Observation(o.rgb, o.gps, o.heading, o.time + c * period)  # a planning cycle every call
        t0 = time.perf_counter()
        actions = type(policies[0]).act_batch(policies, [o] * batch)
        if c >= 2:
            times.append((time.perf_counter() - t0) * 1000 / batch)
        obs, *_ = env.step(np.asarray(actions[0].waypoint))
    env.close()
    return float(np.median(times))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kinds", default="structured,unstructured")
    ap.add_argument("--park-seed", type=int, default=1000)
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--tasks", type=int, default=4)
    ap.add_argument("--methods", default="kiterunner,lp-only,gp-only")
    ap.add_argument("--sampler", choices=("ddpm", "ddim"), default="ddpm")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--blind-agents", action="store_true", help="agents do not wait for the robot (older runs)")
    ap.add_argument("--out", default="runs/bench_navigation")
    ap.add_argument("--speed-only", action="store_true", help="only the planning-cycle timings")
    args = ap.parse_args(argv)

    from kiterunner.evaluation.navigation import HarnessConfig, prepare_park, run_evaluation, summary_line
    from kiterunner.evaluation.tables import summarise
    from kiterunner.outputs import prepare_output_dir

    kinds = [k.strip() for k in args.kinds.split(",") if k.strip()]
    methods = tuple(m.strip() for m in args.methods.split(",") if m.strip())
    result: dict = {"benchmark": "navigation", "park_seed": args.park_seed, "trials": args.trials,
                    "sampler": args.sampler, "targets": TARGETS, "kinds": {}}
    for kind in kinds:
        out = prepare_output_dir(Path(args.out) / kind, "navigation eval")
        cfg = HarnessConfig(kind=kind, park_seed=args.park_seed, methods=methods, trials=args.trials,
                            tasks=args.tasks, workers=args.workers, policy={"sampler": args.sampler},
                            agents_yield=not args.blind_agents)
        assets = prepare_park(cfg, out)
        if kind == kinds[0]:
            result["cycle_ms"] = {
                "ddpm50_one_trial": planning_cycle_ms(assets, kind, args.park_seed, "ddpm", 1),
                "ddim10_one_trial": planning_cycle_ms(assets, kind, args.park_seed, "ddim", 1),
                "ddpm50_per_trial_batch16": planning_cycle_ms(assets, kind, args.park_seed, "ddpm", 16, cycles=6),
            }
            print("planning cycle (ms):", json.dumps(result["cycle_ms"]))
        if args.speed_only:
            continue
        t0 = time.time()
        records = run_evaluation(cfg, out)
        wall = time.time() - t0
        summary = summarise(records, reference=methods[0])
        entry = {"methods": summary_line(records), "wall_min": round(wall / 60, 1)}
        tests = summary["tests"].get(kind, {})
        entry["p_values"] = {m: {k: (t[k]["p_value"] if t.get(k) else None) for k in ("ic", "pe", "et")}
                             for m, t in tests.items()}
        result["kinds"][kind] = entry
        print(f"\n{kind} park {args.park_seed}: {wall / 60:.1f} min of wall time (this run; resumed trials excluded)")
        print((out / "table1.md").read_text())
        print((out / "table2.md").read_text())
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
