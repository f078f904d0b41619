"""Subcommands `kiterunner gp train | predict | eval`."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from kiterunner.errors import ConfigError


def _threads(args: argparse.Namespace) -> int:
    if args.threads < 1:
        raise ConfigError(f"--threads must be at least 1, got {args.threads}")
    return args.threads


def _cmd_train(args: argparse.Namespace) -> None:
    from kiterunner.global_planner.config import GlobalPlannerConfig
    from kiterunner.global_planner.train import train

    overrides = {}
    for item in args.set or []:
        key, _, value = item.partition("=")
        if not _:
            raise ConfigError(f"--set needs KEY=VALUE, got {item!r}")
        try:
            overrides[key] = json.loads(value)
        except ValueError:
            overrides[key] = value
    base = GlobalPlannerConfig()
    known = {f.name for f in dataclasses.fields(base)}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ConfigError(f"unknown config keys {unknown}; known: {sorted(known)}")
    if args.steps is not None:
        overrides["steps"] = args.steps
    config = dataclasses.replace(base, **overrides)
    out = train(args.data, args.out, config, threads=_threads(args), command="kiterunner " + " ".join(sys.argv[1:]),
                max_minutes=args.max_minutes, splits_dir=args.splits)
    print(f"checkpoint in {out} (loss curve {out / 'loss_curve.png'})")


def _cmd_predict(args: argparse.Namespace) -> None:
    import torch

    from kiterunner.global_planner import load_planner
    from kiterunner.global_planner.inference import overlay_png, predict_geotiff
    from kiterunner.outputs import check_output_file

    threads = _threads(args)
    out = check_output_file(args.out, overwrite=args.overwrite, inputs=(args.ortho,))
    if args.png:
        check_output_file(args.png, overwrite=args.overwrite, inputs=(args.ortho, args.out), option="--png")
    torch.set_num_threads(threads)
    model, stats = load_planner(args.checkpoint)
    out = predict_geotiff(model, stats, args.ortho, out)
    print(f"probability map {out}")
    if args.png:
        print(f"overlay {overlay_png(args.ortho, out, args.png)}")


def _cmd_eval(args: argparse.Namespace) -> None:
    from kiterunner.evaluation.global_planner import run_eval

    run_eval(kind=args.kind, seeds=args.seeds, map_kind=args.map, checkpoint=args.checkpoint,
             calibrate_seeds=args.calibrate_seeds, size_m=args.size, threads=_threads(args))


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gp train`, `gp predict` and `gp eval`."""
    gp = sub.add_parser("gp", help="Global Planner: traversability maps from orthophotos").add_subparsers(
        dest="gp_command", required=True)

    t = gp.add_parser("train", help="train the traversability U-Net on a visualnav dataset with maps (resumable)")
    t.add_argument("--data", required=True, help="dataset folder whose trajectories name their orthophoto")
    t.add_argument("--out", required=True, help="checkpoint folder (a re-run resumes it)")
    t.add_argument("--steps", type=int, default=None)
    t.add_argument("--threads", type=int, default=1)
    t.add_argument("--max-minutes", type=float, default=None, help="stop (and save) after this wall time")
    t.add_argument("--splits", default=None, metavar="DIR",
                   help="label the maps only with the train split in DIR (DIR/<dataset>/train/traj_names.txt or "
                        "DIR/train/traj_names.txt); default: every trajectory")
    t.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a config field (JSON value)")
    t.set_defaults(func=_cmd_train)

    p = gp.add_parser("predict", help="write a traversability probability GeoTIFF of an orthophoto")
    p.add_argument("ortho", help="orthophoto GeoTIFF (RGB or RGBA, projected CRS)")
    p.add_argument("--out", required=True)
    p.add_argument("--png", default=None, help="also write an overlay PNG")
    p.add_argument("--overwrite", action="store_true", help="replace --out (and --png) if they exist")
    p.add_argument("--checkpoint", default=None, help="checkpoint folder (default: the shipped one)")
    p.add_argument("--threads", type=int, default=2)
    p.set_defaults(func=_cmd_predict)

    e = gp.add_parser("eval", help="IoU, F1 and AUROC against the simulator's ground truth on held-out parks")
    e.add_argument("--kind", choices=("structured", "unstructured"), required=True)
    e.add_argument("--seeds", required=True, help="park seeds, e.g. 1000-1005 (must be >= 1000: held out)")
    e.add_argument("--map", choices=("uav", "satellite"), default="uav")
    e.add_argument("--checkpoint", default=None)
    e.add_argument("--calibrate-seeds", default=None,
                   help="training-park seeds (< 1000) on which to choose the best threshold, e.g. 0-3")
    e.add_argument("--size", type=float, default=200.0, help="park side in metres")
    e.add_argument("--threads", type=int, default=2)
    e.set_defaults(func=_cmd_eval)
