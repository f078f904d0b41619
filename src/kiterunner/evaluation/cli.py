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
                         agents_yield=not args.blind_agents, policy=policy)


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
    p.add_argument("--blind-agents", action="store_true", help="pedestrians and vehicles do not wait for the robot "
                   "(the world of the runs before they yielded)")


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


def _cmd_gp_eval(args: argparse.Namespace) -> None:
    from kiterunner.evaluation.global_planner import run_eval
    from kiterunner.local_planner.cli import set_threads

    set_threads(args.threads)  # refuses a count below 1
    run_eval(kind=args.kind, seeds=args.seeds, map_kind=args.map, checkpoint=args.checkpoint,
             calibrate_seeds=args.calibrate_seeds, size_m=args.size, threads=args.threads)


def _cmd_lp_eval(args: argparse.Namespace) -> None:
    from kiterunner.evaluation.local_planner import EvalConfig, evaluate, format_table
    from kiterunner.local_planner.cli import set_threads
    from kiterunner.local_planner.model import LocalPlanner

    set_threads(args.threads)
    model = LocalPlanner.from_pretrained(args.checkpoint)
    cfg = EvalConfig(frame_stride=args.frame_stride, num_candidates=args.candidates, sampler=args.sampler,
                     steps=args.steps, include_manoeuvres=args.include_manoeuvres, node_every=args.node_every,
                     localise_stride=args.localise_stride, view_spacing_m=args.view_spacing, seed=args.seed,
                     max_trajectories=args.max_trajectories)
    result = evaluate(model, args.data, cfg, split=args.split, on_error=args.on_error)
    print(format_table(result))
    print(json.dumps(result, allow_nan=False))


def register_planner_evals(gp: argparse._SubParsersAction, lp: argparse._SubParsersAction) -> None:
    """Add `gp eval` and `lp eval` to the planners' subcommands: both score a planner against the simulator's
    ground truth, so they live with the evaluation and the planners' own modules never reach the world."""
    from kiterunner.local_planner import default_weights

    e = gp.add_parser("eval", help="IoU, F1 and AUROC against the simulator's ground truth on held-out parks")
    e.add_argument("--kind", choices=KINDS, required=True)
    e.add_argument("--seeds", required=True, help="park seeds, e.g. 1000-1005 (must be >= 1000: held out)")
    e.add_argument("--map", choices=("uav", "satellite"), default="uav")
    e.add_argument("--checkpoint", default=None)
    e.add_argument("--calibrate-seeds", default=None,
                   help="training-park seeds (< 1000) on which to choose the best threshold, e.g. 0-3")
    e.add_argument("--size", type=float, default=200.0, help="park side in metres")
    e.add_argument("--threads", type=int, default=2)
    e.set_defaults(func=_cmd_gp_eval)

    e = lp.add_parser("eval", help="min-over-N ADE/FDE, obstacle hits, diversity, localisation accuracy")
    e.add_argument("--data", required=True, nargs="+",
                   help="held-out visualnav dataset folder(s), e.g. one per park kind (parks never trained on)")
    e.add_argument("--checkpoint", default=str(default_weights()))
    e.add_argument("--split", choices=("train", "test", "all"), default="all",
                   help="which split of --data (default all: the folder holds only held-out parks)")
    e.add_argument("--frame-stride", type=int, default=10, help="plan at every n-th frame")
    e.add_argument("--candidates", type=int, default=8)
    e.add_argument("--sampler", choices=("ddpm", "ddim"), default="ddpm")
    e.add_argument("--steps", type=int, default=None, help="denoising steps (default: 50 for DDPM, 10 for DDIM)")
    e.add_argument("--include-manoeuvres", action="store_true",
                   help="also score planning calls whose future overlaps a deliberate bump (left out by default)")
    e.add_argument("--view-spacing", type=float, default=4.0,
                   help="metres between the separate exploration's route nodes rendered along each drive")
    e.add_argument("--node-every", type=int, default=4,
                   help="node spacing in frames for localisation against the drive's own frames")
    e.add_argument("--localise-stride", type=int, default=3, help="run the localiser at every n-th frame")
    e.add_argument("--max-trajectories", type=int, default=None)
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--threads", type=int, default=1)
    e.add_argument("--on-error", choices=("skip", "raise"), default="skip")
    e.set_defaults(func=_cmd_lp_eval)
