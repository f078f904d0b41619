"""Subcommand `kiterunner clearance train`."""

from __future__ import annotations

import argparse
import sys

from kiterunner.errors import ConfigError, parse_overrides


def _cmd_train(args: argparse.Namespace) -> None:
    import torch

    from kiterunner.clearance.config import ClearanceConfig, ClearanceTrainConfig
    from kiterunner.clearance.train import train_clearance

    if args.threads < 1:
        raise ConfigError(f"--threads must be at least 1, got {args.threads}")
    torch.set_num_threads(args.threads)
    config = ClearanceConfig(**parse_overrides(args.set, ClearanceConfig, "--set"))
    train_cfg = ClearanceTrainConfig(**parse_overrides(args.train_set, ClearanceTrainConfig, "--train-set"))
    report = train_clearance(args.data, args.out, config, train_cfg, global_planner=args.global_planner,
                             command="kiterunner " + " ".join(sys.argv[1:]))
    held = report["held_out"]
    print(f"checkpoint in {args.out}: {report['frames']} frames of {len(report['train_maps'])} + "
          f"{len(report['held_out_maps'])} maps, blocked {100 * report['blocked_rate']:.1f} % of arcs")
    if held:
        print(f"held-out maps: mean arc AUC {held['mean_arc_auc']:.3f}, blocked recall {held['recall']:.3f}, "
              f"precision {held['precision']:.3f} at p = 0.5")


def register(sub: argparse._SubParsersAction) -> None:
    c = sub.add_parser("clearance", help="camera clearance model: which arcs ahead run into something").add_subparsers(
        dest="clearance_command", required=True)
    t = c.add_parser("train", help="train it on a visualnav dataset driven on orthophotos (labels from the "
                                   "Global Planner's map at the recorded poses)")
    t.add_argument("--data", required=True, help="dataset folder whose trajectories name their orthophoto")
    t.add_argument("--out", required=True, help="checkpoint folder")
    t.add_argument("--global-planner", default=None, metavar="DIR",
                   help="Global Planner checkpoint that labels the frames (default: the shipped one)")
    t.add_argument("--threads", type=int, default=2)
    t.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a model config field (JSON value)")
    t.add_argument("--train-set", action="append", metavar="KEY=VALUE",
                   help="override a training config field (JSON value), e.g. epochs=4 or frame_every=8")
    t.set_defaults(func=_cmd_train)
