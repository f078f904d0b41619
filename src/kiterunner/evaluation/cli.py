"""`kiterunner eval`: closed-loop navigation trials on held-out parks (the harness lives with the evaluation, which
is the only part of the command line besides data collection that touches the simulator)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from kiterunner.catalogue import KINDS


def _methods(text: str) -> tuple[str, ...]:
    return tuple(m.strip() for m in text.split(",") if m.strip())


def _cmd_eval(args: argparse.Namespace) -> None:
    from kiterunner.evaluation.navigation import HarnessConfig, run_evaluation, summary_line

    policy = {}
    if args.sampler:
        policy["sampler"] = args.sampler
    if args.plan_period is not None:
        policy["plan_period_s"] = args.plan_period
    cfg = HarnessConfig(kind=args.kind, park_seed=args.park_seed, size_m=args.size, methods=_methods(args.methods),
                        trials=args.trials, tasks=args.tasks, workers=args.workers, policy=policy)
    records = run_evaluation(cfg, args.out, ray_address=args.ray_address)
    table = Path(args.out) / "table1.md"
    print(f"{table}:")
    print(table.read_text())
    print(json.dumps({"eval": cfg.park_name, "methods": summary_line(records)}))


def register(sub: argparse._SubParsersAction) -> None:
    from kiterunner.navigation.registry import POLICIES

    e = sub.add_parser("eval", help="closed-loop navigation trials on a held-out park: IC, PE, ET, success, SPL",
                       description="Methods: " + "; ".join(f"{k}: {v[1]}" for k, v in POLICIES.items()))
    e.add_argument("--kind", choices=KINDS, required=True)
    e.add_argument("--park-seed", type=int, default=1000, help="held-out park seed (>= 1000; default 1000)")
    e.add_argument("--methods", default="kiterunner,lp-only,gp-only", help="comma-separated registered methods")
    e.add_argument("--trials", type=int, default=20)
    e.add_argument("--tasks", type=int, default=4, help="distinct tasks the trials cycle through")
    e.add_argument("--size", type=float, default=200.0, help="park side in metres")
    e.add_argument("--out", required=True, help="output folder (a re-run resumes it)")
    e.add_argument("--workers", type=int, default=1, help="processes (or Ray tasks) splitting each method's trials")
    e.add_argument("--ray-address", help="run the trials on Ray: 'local' starts one here, 'auto' joins the running "
                   "cluster, else the cluster's address (needs pip install 'kiterunner[ray]')")
    e.add_argument("--sampler", choices=("ddpm", "ddim"), help="Local Planner sampler (default DDPM 50 steps)")
    e.add_argument("--plan-period", type=float, help="seconds between planning cycles (default 0.4)")
    e.set_defaults(func=_cmd_eval)
