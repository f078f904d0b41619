"""The `kiterunner` command line: a thin layer over the package."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from kiterunner.catalogue import KINDS
from kiterunner.errors import KiterunnerError


def _cmd_demo(args: argparse.Namespace) -> None:
    from kiterunner.demo import run_demo

    written = run_demo(args.out, seed=args.seed, sampler=args.sampler)
    print(f"demo outputs in {Path(args.out).resolve()}:")
    for what, path in written.items():
        print(f"  {what:26s} {path}")


def _cmd_world_render(args: argparse.Namespace) -> None:
    from kiterunner.outputs import prepare_output_dir
    from kiterunner.world import ParkConfig, generate_park
    from kiterunner.world.export import check_export_options, export_world

    config = ParkConfig(kind=args.kind, seed=args.seed, size_m=args.size)
    check_export_options(config.size_m, args.resolution, args.satellite_resolution, (args.fpv_size, args.fpv_size))
    out = prepare_output_dir(args.out, "world render")
    park = generate_park(config)
    written = export_world(park, out, ortho_resolution_m=args.resolution, satellite_resolution_m=args.satellite_resolution,
                           fpv_size=(args.fpv_size, args.fpv_size))
    print(f"{args.kind} park {args.seed} ({args.size:.0f} m, {len(park.landmarks)} landmarks) written to {out}:")
    for name in written:
        print(f"  {name}")


def _cmd_data_collect(args: argparse.Namespace) -> None:
    from kiterunner.data.collect import CollectConfig, collect, parse_seed_range

    cfg = CollectConfig(kind=args.kind, seeds=parse_seed_range(args.seeds), per_park=args.per_park,
                        image_size=args.image_size, size_m=args.size, workers=args.workers)
    ds = collect(cfg, args.out)
    print(f"dataset {cfg.dataset_name} in {args.out}: {len(ds)} training trajectories")


def _cmd_data_info(args: argparse.Namespace) -> None:
    import numpy as np

    from kiterunner.data.visualnav import VisualNavDataset

    ds = VisualNavDataset(args.dir, on_error="skip")
    frames = sum(r.num_frames for r in ds)
    length = sum(float(np.linalg.norm(np.diff(r.positions, axis=0), axis=1).sum()) for r in ds)
    events = sum(len((r.extras or {}).get("events", [])) for r in ds)
    print(f"{args.dir}: {len(ds)} trajectories, {frames} frames, {length / 1000:.2f} km, {events} bump events")
    for name, value in ds.data_config.items():
        print(f"  {name}: {value}")
    for name, reason in ds.skipped:
        print(f"  skipped {name}: {reason}")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="kiterunner", description="KiteRunner language-driven outdoor navigation")
    p.add_argument("--debug", action="store_true", help="show the full traceback of an unexpected error")
    sub = p.add_subparsers(dest="command", required=True)

    d = sub.add_parser("demo", help="KiteRunner drives itself through a park: the route, the drive, report.html")
    d.add_argument("--out", default="runs/demo")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--sampler", choices=("ddim", "ddpm"), default="ddim",
                   help="Local Planner sampler (default DDIM-10, to keep the demo short; the paper's is DDPM-50)")
    d.set_defaults(func=_cmd_demo)

    world = sub.add_parser("world", help="simulated parks").add_subparsers(dest="world_command", required=True)
    r = world.add_parser("render", help="write a park's orthophoto, satellite map, ground truth and views")
    r.add_argument("--kind", choices=KINDS, required=True)
    r.add_argument("--seed", type=int, required=True)
    r.add_argument("--out", required=True)
    r.add_argument("--size", type=float, default=200.0, help="park side in metres (default 200)")
    r.add_argument("--resolution", type=float, default=0.1, help="orthophoto metres per pixel (default 0.1)")
    r.add_argument("--satellite-resolution", type=float, default=0.5)
    r.add_argument("--fpv-size", type=int, default=96)
    r.set_defaults(func=_cmd_world_render)

    data = sub.add_parser("data", help="trajectory datasets").add_subparsers(dest="data_command", required=True)
    c = data.add_parser("collect", help="record expert drives as a visualnav dataset (resumable)")
    c.add_argument("--kind", choices=KINDS, required=True)
    c.add_argument("--seeds", required=True, help="park seeds, e.g. 0-19 or 1,4,9-11")
    c.add_argument("--out", required=True)
    c.add_argument("--workers", type=int, default=1)
    c.add_argument("--per-park", type=int, default=8, help="trajectories per park (default 8)")
    c.add_argument("--image-size", type=int, default=96)
    c.add_argument("--size", type=float, default=200.0)
    c.set_defaults(func=_cmd_data_collect)
    i = data.add_parser("info", help="summarise a visualnav dataset folder")
    i.add_argument("dir")
    i.set_defaults(func=_cmd_data_info)

    # Each part of the policy registers its own subcommands (gp, lp, landmarks, graph, route, ...).
    from kiterunner.baselines.cli import register as register_baseline
    from kiterunner.evaluation.cli import register as register_eval
    from kiterunner.global_planner.cli import register as register_gp
    from kiterunner.graph.cli import register as register_graph
    from kiterunner.language.cli import register as register_language
    from kiterunner.local_planner.cli import register as register_lp

    for register in (register_gp, register_lp, register_language, register_graph, register_eval,
                     register_baseline):
        register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except KiterunnerError as exc:
        print(f"kiterunner: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("kiterunner: interrupted; finished work is kept and a re-run resumes", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the last resort: one line, the traceback only when asked
        if args.debug:
            raise
        command = " ".join(a for a in (args.command, *(getattr(args, k, None) for k in vars(args)
                                                       if k.endswith("_command"))) if a)
        print(f"kiterunner {command}: unexpected error {type(exc).__name__}: {exc} (this is a bug: please report "
              f"it on the project's issue tracker with the command; --debug shows the traceback)", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
