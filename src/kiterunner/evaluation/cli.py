"""`kiterunner eval` (closed-loop trials of some methods in one held-out park) and `kiterunner experiment` (the
paper's Table I and II: every method in a held-out park of each kind). The harness lives with the evaluation, which
is the only part of the command line besides data collection that touches the simulator."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from kiterunner.catalogue import KINDS


def _names(text: str) -> tuple[str, ...]:
    return tuple(m.strip() for m in text.split(",") if m.strip())


def _harness(args: argparse.Namespace, kind: str):
    from kiterunner.evaluation.navigation import HarnessConfig

    policy = {}
    if args.sampler:
        policy["sampler"] = args.sampler
    if args.plan_period is not None:
        policy["plan_period_s"] = args.plan_period
    return HarnessConfig(kind=kind, park_seed=args.park_seed, size_m=args.size, methods=_names(args.methods),
                         trials=args.trials, tasks=args.tasks, task_length_m=args.task_length, workers=args.workers,
                         policy=policy)


def _cmd_eval(args: argparse.Namespace) -> None:
    from kiterunner.evaluation.navigation import run_evaluation, summary_line

    cfg = _harness(args, args.kind)
    records = run_evaluation(cfg, args.out, ray_address=args.ray_address)
    table = Path(args.out) / "table1.md"
    print(f"{table}:")
    print(table.read_text())
    print(json.dumps({"eval": cfg.park_name, "methods": summary_line(records)}))


def _cmd_experiment(args: argparse.Namespace) -> None:
    from kiterunner.evaluation.experiment import ExperimentConfig, run_experiment
    from kiterunner.evaluation.tables import json_safe

    kinds = _names(args.kinds)
    cfg = ExperimentConfig(kinds=kinds, harness=_harness(args, kinds[0] if kinds else KINDS[0]))
    summary = run_experiment(cfg, args.out, ray_address=args.ray_address)
    out = Path(args.out)
    for name in ("table1.md", "table2.md"):
        print(f"{out / name}:\n{(out / name).read_text()}")
    print(f"report: {out / 'report.html'}")
    lines = {k: {m: {"trials": g["trials"], "ic": g["ic_mean"], "pe": g["pe_mean"], "et_s": g["et_mean"],
                     "success": g["success_rate"], "crashed": g["crashed"]} for m, g in summary["groups"][k].items()}
             for k in summary["kinds"]}
    print(json.dumps(json_safe({"experiment": str(out), "park_seed": cfg.harness.park_seed, "kinds": lines,
                                "wall_min_this_run": summary["wall_min_this_run"]})))


def _add_harness_arguments(p: argparse.ArgumentParser, methods: str) -> None:
    p.add_argument("--park-seed", type=int, default=1000, help="held-out park seed (>= 1000; default 1000)")
    p.add_argument("--methods", default=methods, help=f"comma-separated registered methods (default {methods})")
    p.add_argument("--trials", type=int, default=20, help="paired trials per method (and park kind)")
    p.add_argument("--tasks", type=int, default=4, help="distinct tasks the trials cycle through")
    p.add_argument("--size", type=float, default=200.0, help="park side in metres")
    p.add_argument("--task-length", type=float, help="optimal path of a task in metres (default: the paper's 405 m "
                   "structured / 430 m unstructured)")
    p.add_argument("--out", required=True, help="output folder (a re-run resumes it)")
    p.add_argument("--workers", type=int, default=1, help="processes (or Ray tasks) splitting each method's trials")
    p.add_argument("--ray-address", help="run the trials on Ray: 'local' starts one here, 'auto' joins the running "
                   "cluster, else the cluster's address (needs pip install 'kiterunner[ray]')")
    p.add_argument("--sampler", choices=("ddpm", "ddim"), help="diffusion sampler (default DDPM 50 steps)")
    p.add_argument("--plan-period", type=float, help="seconds between planning cycles (default 0.4)")


def register(sub: argparse._SubParsersAction) -> None:
    from kiterunner.evaluation.tables import PAPER_ROWS
    from kiterunner.navigation.registry import POLICIES

    methods_help = "Methods: " + "; ".join(f"{k}: {v[1]}" for k, v in POLICIES.items())
    e = sub.add_parser("eval", help="closed-loop navigation trials on a held-out park: IC, PE, ET, success, SPL",
                       description=methods_help)
    e.add_argument("--kind", choices=KINDS, required=True)
    _add_harness_arguments(e, "kiterunner,lp-only,gp-only")
    e.set_defaults(func=_cmd_eval)
    x = sub.add_parser("experiment", help="the paper's Table I and II: every method in a held-out park of each kind",
                       description="Runs the paired trials of every method in a held-out park of each kind and "
                       "writes table1/table2 (.md, .csv), the paper's tables beside ours, figures, summary.json and "
                       "report.html. " + methods_help)
    x.add_argument("--kinds", default=",".join(KINDS), help=f"comma-separated park kinds (default {','.join(KINDS)})")
    _add_harness_arguments(x, ",".join(PAPER_ROWS))
    x.set_defaults(func=_cmd_experiment)
