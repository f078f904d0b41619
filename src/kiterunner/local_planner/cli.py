"""`kiterunner lp ...`: train and visualise the diffusion Local Planner (`lp eval`, which needs the simulator, is registered by the evaluation)."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

from kiterunner.errors import ConfigError
from kiterunner.local_planner import default_weights



def set_threads(n: int) -> None:
    import torch

    if n < 1:
        raise ConfigError(f"--threads must be at least 1, got {n}")
    torch.set_num_threads(n)


def add_training_arguments(t: argparse.ArgumentParser, steps: int) -> None:
    """The arguments every planner's `train` command takes (the Local Planner's and the baselines')."""
    t.add_argument("--data", required=True, help="visualnav dataset folder")
    t.add_argument("--out", required=True, help="checkpoint folder (EMA model, resume state, loss curve)")
    t.add_argument("--steps", type=int, default=steps)
    t.add_argument("--batch-size", type=int, default=64)
    t.add_argument("--lr", type=float, default=3e-4)
    t.add_argument("--image-size", type=int, default=64, help="model resolution (frames are resized)")
    t.add_argument("--threads", type=int, default=1)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--on-error", choices=("skip", "raise"), default="skip",
                   help="a trajectory missing traj_data.pkl or frames: skip it with a warning, or fail")
    t.add_argument("--splits", default=None, metavar="DIR",
                   help="read the train split from DIR (as the peer's data_split.py writes it: DIR/<dataset>/train/"
                        "traj_names.txt, or one dataset's DIR/train/traj_names.txt) instead of DATA/data_splits")
    t.add_argument("--spacing", action="append", metavar="DATASET=METRES",
                   help="a dataset's metric_waypoint_spacing (repeatable); default: DATA/data_config.yaml, the "
                        "peer's values for RECON, SCAND, GoStanford, SACSoN and TartanDrive, else the mean step")
    t.add_argument("--export", default=None, help="also write the EMA weights as fp16 safetensors here, with "
                   "training.json and the loss curve")


def export_fp16(model_class, run: str | Path, export: str | Path) -> Path:
    """The EMA checkpoint of a training run as fp16 safetensors in `export`, with its loss curve."""
    import torch

    from kiterunner.local_planner.train import CURVE_FILE

    export = Path(export)
    model_class.from_pretrained(run).save_pretrained(export, dtype=torch.float16)
    if (Path(run) / CURVE_FILE).exists():
        shutil.copyfile(Path(run) / CURVE_FILE, export / CURVE_FILE)
    return export


def _cmd_train(args: argparse.Namespace) -> None:
    from kiterunner.local_planner.config import LocalPlannerConfig
    from kiterunner.local_planner.data import parse_spacing_overrides
    from kiterunner.local_planner.model import LocalPlanner
    from kiterunner.local_planner.train import TrainConfig, train

    set_threads(args.threads)
    model_cfg = LocalPlannerConfig(image_size=args.image_size)
    train_cfg = TrainConfig(steps=args.steps, batch_size=args.batch_size, learning_rate=args.lr, seed=args.seed,
                            time_budget_s=None if args.time_budget_min is None else args.time_budget_min * 60.0)
    summary = train(args.data, args.out, model_cfg, train_cfg, on_error=args.on_error, splits_dir=args.splits,
                    spacing=parse_spacing_overrides(args.spacing))
    for name, reason in summary["skipped"]:
        print(f"  skipped {name}: {reason}")
    print(f"trained {summary['steps']} steps on {summary['trajectories']} trajectories ({summary['samples']} samples) "
          f"in {summary['seconds'] / 60:.1f} min; EMA checkpoint in {Path(args.out).resolve()}")
    if args.export:
        export = export_fp16(LocalPlanner, args.out, args.export)
        info = {"command": "kiterunner " + " ".join(sys.argv[1:]),
                "data": str(Path(args.data).resolve()), "split": "train",
                "splits": None if args.splits is None else str(Path(args.splits).resolve()), "parks": summary["parks"],
                "trajectories": summary["trajectories"],
                "samples": summary["samples"], "frames": summary["frames"], "steps": summary["steps"],
                "batch_size": args.batch_size, "threads": args.threads, "minutes": round(summary["seconds"] / 60, 1),
                "final_losses": summary["losses"], "metric_waypoint_spacing": summary["metric_waypoint_spacing"],
                "weights_dtype": "float16 (EMA weights)"}
        (export / "training.json").write_text(json.dumps(info, indent=2))
        print(f"exported fp16 weights to {export.resolve()}")


def _cmd_viz(args: argparse.Namespace) -> None:
    from kiterunner.local_planner.model import LocalPlanner
    from kiterunner.local_planner.viz import visualise_sample

    set_threads(args.threads)
    model = LocalPlanner.from_pretrained(args.checkpoint)
    path = visualise_sample(model, args.data, args.trajectory, args.frame, args.goal_steps, args.out,
                            sampler=args.sampler, steps=args.steps, seed=args.seed, explore=args.explore)
    print(f"wrote {path}")


def register(sub: argparse._SubParsersAction) -> argparse._SubParsersAction:
    """Add `lp train` and `lp viz`; returns the `lp` subcommands, where the evaluation adds `lp eval`."""
    lp = sub.add_parser("lp", help="the diffusion Local Planner").add_subparsers(dest="lp_command", required=True)

    t = lp.add_parser("train", help="train on a visualnav dataset's train split (resumes from --out)")
    add_training_arguments(t, steps=20000)
    t.add_argument("--time-budget-min", type=float, default=None, help="stop and save after this many minutes")
    t.set_defaults(func=_cmd_train)


    v = lp.add_parser("viz", help="draw the candidates over the first-person image and top-down (PNG)")
    v.add_argument("--data", required=True)
    v.add_argument("--trajectory", required=True, help="trajectory folder name")
    v.add_argument("--frame", type=int, required=True)
    v.add_argument("--goal-steps", type=int, default=12, help="subgoal this many frames ahead")
    v.add_argument("--explore", action="store_true", help="mask the goal (exploration mode)")
    v.add_argument("--checkpoint", default=str(default_weights()))
    v.add_argument("--out", required=True, help="PNG path")
    v.add_argument("--sampler", choices=("ddpm", "ddim"), default="ddpm")
    v.add_argument("--steps", type=int, default=None)
    v.add_argument("--seed", type=int, default=0)
    v.add_argument("--threads", type=int, default=1)
    v.set_defaults(func=_cmd_viz)
    return lp
