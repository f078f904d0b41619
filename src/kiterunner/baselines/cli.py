"""`kiterunner baseline train`: train a baseline (GNM, ViNT or NoMaD) on a visualnav dataset and export it."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from kiterunner.baselines import METHODS, PUBLISHED


def collection_commands(data_dir: Path, parks: dict[str, list[int]]) -> list[str]:
    """The `data collect` commands that made the dataset: its park seeds per kind and its collection.json."""
    try:
        settings = json.loads((data_dir / "collection.json").read_text())
    except (OSError, ValueError):
        settings = {}
    out = []
    for kind, seeds in parks.items():
        s = settings.get(kind, {}) if isinstance(settings, dict) else {}
        span = f"{seeds[0]}-{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1)) else ",".join(map(str, seeds))
        extra = "".join(f" --{flag} {s[key]}" for key, flag in (("per_park", "per-park"), ("image_size", "image-size"),
                                                                  ("size_m", "size")) if key in s)
        out.append(f"kiterunner data collect --kind {kind} --seeds {span}{extra} --out DATA")
    return out


def _cmd_train(args: argparse.Namespace) -> None:
    from kiterunner.baselines import model_class
    from kiterunner.baselines.train import train_baseline
    from kiterunner.local_planner.cli import export_fp16, set_threads
    from kiterunner.local_planner.data import parse_spacing_overrides
    from kiterunner.local_planner.train import TrainConfig

    set_threads(args.threads)
    cls = model_class(args.method)
    train_cfg = TrainConfig(steps=args.steps, batch_size=args.batch_size, learning_rate=args.lr, seed=args.seed,
                            checkpoint_every=250)
    summary = train_baseline(args.method, args.data, args.out, cls.config_class(image_size=args.image_size),
                             train_cfg, on_error=args.on_error, splits_dir=args.splits,
                             spacing=parse_spacing_overrides(args.spacing))
    for name, reason in summary["skipped"]:
        print(f"  skipped {name}: {reason}")
    print(f"trained {args.method} {summary['steps']} steps on {summary['trajectories']} trajectories "
          f"({summary['samples']} samples) in {summary['seconds'] / 60:.1f} min; EMA checkpoint in "
          f"{Path(args.out).resolve()}")
    if not args.export:
        return
    export = export_fp16(cls, args.out, args.export)
    published = PUBLISHED[args.method]
    info = {
        "method": args.method,
        "command": "kiterunner " + " ".join(sys.argv[1:]),
        "data": str(Path(args.data).resolve()), "split": "train", "parks": summary["parks"],
        "collection_commands": collection_commands(Path(args.data), summary["parks"]),
        "reproduce_command": f"kiterunner baseline train --method {args.method} --data DATA --out RUN "
                             f"--steps {summary['steps']} --batch-size {args.batch_size} --threads {args.threads} "
                             f"--seed {args.seed} --export DIR",
        "trajectories": summary["trajectories"], "samples": summary["samples"], "frames": summary["frames"],
        "budget": {"steps": summary["steps"], "batch_size": args.batch_size, "threads": args.threads,
                   "minutes": round(summary["seconds"] / 60, 1),
                   "note": "the same steps and batch size for all three baselines; the shipped Local Planner "
                           "trained 9,497 steps at batch 64 (50 minutes on one thread)"},
        "final_losses": summary["losses"], "metric_waypoint_spacing": summary["metric_waypoint_spacing"],
        "parameters": summary["parameters"],
        "published": published,
        "scale": f"{summary['parameters'] / 1e6:.2f} M parameters against about {published['parameters'] / 1e6:.0f} M "
                 f"published ({published['parameters'] / summary['parameters']:.0f}x smaller)",
        "weights_dtype": "float16 (EMA weights)",
    }
    (export / "training.json").write_text(json.dumps(info, indent=2))
    print(f"exported fp16 weights to {export.resolve()}")


def register(sub: argparse._SubParsersAction) -> None:
    """Add `baseline ...` to the top-level parser."""
    from kiterunner.local_planner.cli import add_training_arguments

    b = sub.add_parser("baseline", help="the paper's baselines GNM, ViNT and NoMaD").add_subparsers(
        dest="baseline_command", required=True)
    t = b.add_parser("train", help="train a baseline on a visualnav dataset's train split (resumes from --out)")
    t.add_argument("--method", choices=METHODS, required=True)
    add_training_arguments(t, steps=3000)
    t.set_defaults(func=_cmd_train)
