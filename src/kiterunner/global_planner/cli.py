"""Subcommands `kiterunner gp train | predict` (`gp eval`, which needs the simulator, is registered by the evaluation)."""

from __future__ import annotations

import argparse
import sys

from kiterunner.errors import ConfigError, parse_overrides


def _threads(args: argparse.Namespace) -> int:
    if args.threads < 1:
        raise ConfigError(f"--threads must be at least 1, got {args.threads}")
    return args.threads


def _cmd_train(args: argparse.Namespace) -> None:
    from kiterunner.global_planner.config import GlobalPlannerConfig
    from kiterunner.global_planner.train import train

    overrides = parse_overrides(args.set, GlobalPlannerConfig, "--set")
    if args.steps is not None:
        overrides["steps"] = args.steps
    config = GlobalPlannerConfig(**overrides)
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


def register(sub: argparse._SubParsersAction) -> argparse._SubParsersAction:
    """Add `gp train` and `gp predict`; returns the `gp` subcommands, where the evaluation adds `gp eval`."""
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
    return gp
