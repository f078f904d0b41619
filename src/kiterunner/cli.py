"""The `kiterunner` command line: a thin layer over the package."""

from __future__ import annotations

import argparse
import sys
import warnings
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
    from kiterunner.data.peer import parse_image_size, peer_config_entry

    from kiterunner.data.expert import ExpertConfig
    from kiterunner.errors import parse_overrides

    cfg = CollectConfig(kind=args.kind, seeds=parse_seed_range(args.seeds), per_park=args.per_park,
                        image_size=parse_image_size(args.image_size), size_m=args.size, workers=args.workers,
                        expert=parse_overrides(args.expert, ExpertConfig, "--expert"))
    ds = collect(cfg, args.out)
    print(f"dataset {cfg.dataset_name} in {args.out}: {len(ds)} training trajectories")
    entry = ds.data_config[cfg.dataset_name]
    print(peer_config_entry(cfg.dataset_name, entry["metric_waypoint_spacing"], entry.get("dataset_action_stats")),
          end="")
    print("The collection keeps the deliberate bumps and their reversing recoveries; for trainers that learn from "
          f"every frame, export it: kiterunner data export --for visualnav {args.out} --out DIR")


def _cmd_data_add_moving(args: argparse.Namespace) -> None:
    from kiterunner.data.moving import add_moving_obstacles

    updated, had = add_moving_obstacles(args.dir)
    print(f"{args.dir}: moving obstacles written for {updated} trajectories ({had} had them already)")


def _print_written(what: str, out: str, dataset_name: str, files) -> None:
    print(f"{what} {dataset_name} in {out}: {len(files.train)} train and {len(files.test)} test trajectories")
    print(files.peer_entry(dataset_name), end="")


def _cmd_data_export(args: argparse.Namespace) -> None:
    from kiterunner.data.export import ExportConfig, export_visualnav
    from kiterunner.data.peer import parse_image_size

    cfg = ExportConfig(image_size=parse_image_size(args.image_size), min_frames=args.min_frames,
                       dataset_name=args.dataset_name)
    _print_written("export", args.out, cfg.dataset_name, export_visualnav(args.src, args.out, cfg))


def _cmd_data_import_bag(args: argparse.Namespace) -> None:
    from kiterunner.data.peer import parse_image_size
    from kiterunner.data.rosbag_import import BagImportConfig, import_bags

    cfg = BagImportConfig(image_topic=args.image_topic, odom_topic=args.odom_topic, gps_topic=args.gps_topic,
                          rate_hz=args.rate, image_size=parse_image_size(args.image_size),
                          min_speed_m_s=args.min_speed, min_frames=args.min_frames, dataset_name=args.dataset_name)
    _print_written("import", args.out, cfg.dataset_name, import_bags(args.bags, args.out, cfg))


def _cmd_data_info(args: argparse.Namespace) -> None:
    import numpy as np

    from kiterunner.data.export import manoeuvre_share
    from kiterunner.data.peer import PEER_HORIZON
    from kiterunner.data.visualnav import VisualNavDataset

    ds = VisualNavDataset(args.dir, on_error="skip")
    frames = sum(r.num_frames for r in ds)
    length = sum(float(np.linalg.norm(np.diff(r.positions, axis=0), axis=1).sum()) for r in ds)
    events = sum(len((r.extras or {}).get("events", [])) for r in ds)
    print(f"{args.dir}: {len(ds)} trajectories, {frames} frames, {length / 1000:.2f} km, {events} bump events")
    in_frames, in_samples = manoeuvre_share(ds)
    if in_frames:
        print(f"  {100 * in_frames:.0f} % of frames lie in bump manoeuvres and {100 * in_samples:.0f} % of samples' "
              f"{PEER_HORIZON}-waypoint horizons overlap one (data export --for visualnav leaves them out)")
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
    c.add_argument("--image-size", default="96", metavar="WxH",
                   help="frame size, WxH (e.g. 160x120, the peer's 4:3) or one side for square frames (default 96)")
    c.add_argument("--size", type=float, default=200.0)
    c.add_argument("--expert", action="append", metavar="KEY=VALUE",
                   help="change a field of the scripted expert's ExpertConfig (JSON value; repeatable), e.g. "
                        "close_passes_per_drive=0 bumps_per_drive=0 for drives that keep their clearance")
    c.set_defaults(func=_cmd_data_collect)
    m = data.add_parser("add-moving-obstacles", help="record the pedestrians and vehicles near the robot at each frame "
                                                     "in a collection made before drives recorded them")
    m.add_argument("dir", help="kiterunner collection folder")
    m.set_defaults(func=_cmd_data_add_moving)
    i = data.add_parser("info", help="summarise a visualnav dataset folder")
    i.add_argument("dir")
    i.set_defaults(func=_cmd_data_info)
    x = data.add_parser("export", help="copy a collection for GNM/ViNT/NoMaD: drives cut at bumps and recoveries, "
                                       "4:3 frames (resumable)")
    x.add_argument("--for", dest="target", choices=("visualnav",), required=True, help="the trainer to export for")
    x.add_argument("src", help="kiterunner collection folder")
    x.add_argument("--out", required=True)
    x.add_argument("--image-size", default="160x120", metavar="WxH",
                   help="frame size (default 160x120; frames are centre-cropped to its aspect, never stretched)")
    x.add_argument("--min-frames", type=int, default=12, help="shortest clean stretch kept (default 12)")
    x.add_argument("--dataset-name", default="kiterunner", help="name of the dataset in splits and data_config")
    x.set_defaults(func=_cmd_data_export)
    b = data.add_parser("import-bag", help="ROS 1 / ROS 2 (sqlite3, MCAP) bags to a visualnav dataset (resumable)")
    b.add_argument("bags", nargs="+", metavar="BAG", help="a .bag file, or a ROS 2 bag folder or .db3/.mcap file")
    b.add_argument("--image-topic", required=True, help="sensor_msgs Image or CompressedImage topic")
    b.add_argument("--odom-topic", required=True, help="nav_msgs Odometry (or geometry_msgs PoseStamped) topic")
    b.add_argument("--gps-topic", default=None, help="sensor_msgs NavSatFix topic (optional)")
    b.add_argument("--rate", type=float, default=4.0, help="frames per second sampled (default 4, as the peer)")
    b.add_argument("--out", required=True)
    b.add_argument("--image-size", default="160x120", metavar="WxH", help="frame size (default 160x120)")
    b.add_argument("--min-speed", type=float, default=0.05,
                   help="m/s below which the robot counts as standing still (default 0.05)")
    b.add_argument("--min-frames", type=int, default=12, help="shortest stretch kept (default 12)")
    b.add_argument("--dataset-name", default="rosbags", help="name of the dataset in splits and data_config")
    b.set_defaults(func=_cmd_data_import_bag)

    # Each part of the policy registers its own subcommands (gp, lp, landmarks, graph, route, ...).
    from kiterunner.baselines.cli import register as register_baseline
    from kiterunner.clearance.cli import register as register_clearance
    from kiterunner.evaluation.cli import register as register_eval
    from kiterunner.global_planner.cli import register as register_gp
    from kiterunner.graph.cli import register as register_graph
    from kiterunner.language.cli import register as register_language
    from kiterunner.local_planner.cli import register as register_lp

    from kiterunner.evaluation.cli import register_planner_evals

    gp_commands, lp_commands = register_gp(sub), register_lp(sub)
    for register in (register_language, register_graph, register_eval, register_baseline, register_clearance):
        register(sub)
    register_planner_evals(gp_commands, lp_commands)
    return p


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"kiterunner: warning: {message}\n"


def main(argv: list[str] | None = None) -> int:
    # Warnings for people at a terminal: one line each, without the Python source line they came from.
    warnings.formatwarning = _one_line_warning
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
