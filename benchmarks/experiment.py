"""Experiment benchmark: the paper's Table I and II (ViNT, GNM, NoMaD, Ours(LP), Ours(GP), Ours(LP+GP)) in a held-out
park of each kind, through `kiterunner experiment`, with the issue's targets checked.

    python benchmarks/experiment.py [--trials 20] [--tasks 4] [--park-seed 1000] [--kinds structured,unstructured]
                                    [--methods ...] [--sampler ddpm] [--workers 2] [--out runs/bench_experiment]

It makes its own held-out data (each park's exploration graph, orthophoto and tasks) and resumes an interrupted run
from OUT. Targets (issue "Baselines GNM, ViNT and NoMaD, and the paper's experiment in one command"): Ours(LP+GP)
better than every baseline on PE and IC in both parks with p < 0.05; its PE improvement over the best baseline at
least the paper's (5.6 % structured, 12.8 % unstructured); the whole experiment in <= 2 hours on these 2 cores; the
baselines trained with the Local Planner's budget (steps and batch size from each shipped training.json).
Prints the tables, the timings and a final JSON line.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

BASELINES = ("vint", "gnm", "nomad")
TARGETS = {"p": 0.05, "pe_gain_structured": 0.056, "pe_gain_unstructured": 0.128, "wall_h": 2.0}


def check_targets(summary: dict) -> dict:
    """Per kind: Ours(LP+GP) better than each baseline on IC and PE (lower mean, p < 0.05), and its PE gain over
    the best baseline, 1 - PE(ours) / min PE(baselines)."""
    out = {}
    for kind in summary["kinds"]:
        groups, tests = summary["groups"][kind], summary["tests"][kind]
        ours = groups.get("kiterunner")
        base = [m for m in BASELINES if m in groups]
        if ours is None or not base:
            continue
        entry = {}
        for m in base:
            t = tests.get(m) or {}
            entry[m] = {metric: bool(t.get(metric) and t[metric]["p_value"] < TARGETS["p"]
                                     and groups[m][f"{metric}_mean"] > ours[f"{metric}_mean"])
                        for metric in ("ic", "pe")}
        best = min(groups[m]["pe_mean"] for m in base)
        gain = 1.0 - ours["pe_mean"] / best
        entry["pe_gain_over_best_baseline"] = round(gain, 4)
        entry["pe_gain_met"] = gain >= TARGETS[f"pe_gain_{kind}"]
        out[kind] = entry
    return out


def training_budgets() -> dict:
    """Steps and batch size of the shipped Local Planner's and baselines' weights, and whether they are the same."""
    from kiterunner.outputs import shipped_weights

    out = {}
    for part in ("local_planner", *BASELINES):
        info = json.loads((shipped_weights(part) / "training.json").read_text())
        budget = info.get("budget", info)  # the baselines record theirs under "budget"
        out[part] = {"steps": budget["steps"], "batch_size": budget["batch_size"]}
    out["same_as_local_planner"] = all(out[m] == out["local_planner"] for m in BASELINES)
    return out


def names(text: str) -> tuple[str, ...]:
    return tuple(x.strip() for x in text.split(",") if x.strip())


def main(argv: list[str] | None = None) -> int:
    from kiterunner.evaluation.experiment import ExperimentConfig, run_experiment
    from kiterunner.evaluation.tables import PAPER_ROWS
    from kiterunner.evaluation.navigation import HarnessConfig

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kinds", default="structured,unstructured")
    ap.add_argument("--park-seed", type=int, default=1000)
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--tasks", type=int, default=4)
    ap.add_argument("--methods", default=",".join(PAPER_ROWS))
    ap.add_argument("--sampler", choices=("ddpm", "ddim"), default="ddpm")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--blind-agents", action="store_true", help="agents do not wait for the robot (older runs)")
    ap.add_argument("--out", default="runs/bench_experiment")
    args = ap.parse_args(argv)

    harness = HarnessConfig(park_seed=args.park_seed, methods=names(args.methods), trials=args.trials,
                            tasks=args.tasks, workers=args.workers, policy={"sampler": args.sampler},
                            agents_yield=not args.blind_agents)
    cfg = ExperimentConfig(kinds=names(args.kinds), harness=harness)
    t0 = time.time()
    summary = run_experiment(cfg, args.out)
    wall_h = (time.time() - t0) / 3600
    out = Path(args.out)
    for name in ("table1.md", "table2.md", "paper_comparison.md"):
        print(f"\n{name}\n{(out / name).read_text()}")
    print("where the time went (worker minutes, of which the policy planning):")
    for kind, by_method in summary["time"].items():
        for m, t in by_method.items():
            print(f"  {kind:12s} {m:22s} {t['worker_min']:7.1f} min  policy {t['policy_min']:6.1f} min")
    result = {"benchmark": "experiment", "park_seed": args.park_seed, "trials": args.trials, "sampler": args.sampler,
              "workers": args.workers, "targets": TARGETS, "wall_h_this_run": round(wall_h, 3),
              "wall_min_per_kind": summary["wall_min_this_run"], "checks": check_targets(summary),
              "training_budgets": training_budgets(),
              "table1": {k: {m: {s: g[s] for s in ("ic_mean", "pe_mean", "et_mean", "success_rate", "spl_mean")}
                             for m, g in summary["groups"][k].items()} for k in summary["kinds"]},
              "time": summary["time"]}
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
