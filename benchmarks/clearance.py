"""Which arcs ahead are blocked: the camera clearance model against the Global Planner's map, on held-out parks.

    python benchmarks/clearance.py [--seeds 1000-1001] [--per-park 4] [--every 8] [--workers 1] [--checkpoint DIR]

Collects its own held-out expert drives (`--per-park` in each park of `--seeds`, >= 1000, never trained on, both
kinds; the collection of benchmarks/local_planner.py, cached under runs/benchmarks/ and resumed), then at every
`--every`-th frame rates the 13 arcs of the clearance lattice (the next ~2.7 m) three ways against the ground
truth (an arc is blocked where the park's ground-truth traversability raster, objects inflated by the robot's
radius, is not free anywhere along it at the frame's true pose, or where it passes within the robot's radius of a
pedestrian or vehicle there at that time, as the drive recorded them):
- camera: the shipped `ClearanceNet` on the frame (what the robot sees);
- map at GPS: the shipped Global Planner's map of the drive's orthophoto at the frame's GPS fix and compass heading
  (what the robot knows while it drives);
- map at the true pose (what the map could tell a perfectly localised robot).
Prints the mean per-arc ROC AUC of each, and recall / precision of 'blocked' at the policy's gates (camera p > 0.5,
map P_m < 0.3), the recall of the arcs that only a pedestrian or vehicle blocks, then a JSON line; `--png`
(default runs/benchmarks/clearance_examples.png) shows frames with some
blocked arcs beside the arcs as the camera rates them (colour) and as they are (solid: blocked in truth).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from kiterunner.classification import auroc
from kiterunner.errors import KiterunnerError

RUNS = Path(__file__).resolve().parent.parent / "runs" / "benchmarks"


def dense_arcs(arcs: np.ndarray, step_m: float = 0.05) -> np.ndarray:
    """[A, P, 2] points every ~step_m along each arc, from the robot on."""
    pts = np.concatenate([np.zeros((len(arcs), 1, 2)), arcs], axis=1)
    k = max(1, int(np.ceil(np.linalg.norm(arcs[0, 0]) / step_m)))
    t = np.arange(k) / k
    seg = pts[:, :-1, None] + t[None, None, :, None] * (pts[:, 1:, None] - pts[:, :-1, None])
    return np.concatenate([seg.reshape(len(arcs), -1, 2), pts[:, -1:]], axis=1)


def rate_folder(folder: Path, every: int, net, gp) -> dict[str, np.ndarray]:
    """truth, camera, map_gps, map_true [F, A] over the folder's drives."""
    from pyproj import Transformer

    from kiterunner.clearance.labels import blocked_by_moving
    from kiterunner.data.moving import moving_obstacles
    from kiterunner.data.visualnav import VisualNavDataset
    from kiterunner.geo import GeoFrame, to_world_frame
    from kiterunner.global_planner.runtime import GlobalMap
    from kiterunner.world import ParkConfig, generate_park, traversability_map
    from kiterunner.world.robot import RobotConfig

    arcs = net.arcs
    dense = dense_arcs(arcs)
    out = {k: [] for k in ("truth", "moving", "camera", "map_gps", "map_true")}
    radius = RobotConfig().radius_m
    images = []
    maps, parks = {}, {}
    for rec in VisualNavDataset(folder, on_error="raise"):
        ex = rec.extras
        park_key = (ex["park"]["kind"], int(ex["park"]["seed"]))
        if park_key not in parks:
            parks[park_key] = traversability_map(generate_park(ParkConfig(kind=park_key[0], seed=park_key[1])))
        tmap = parks[park_key]
        if ex["map"] not in maps:
            maps[ex["map"]] = GlobalMap(*gp, folder / ex["map"])
        gmap = maps[ex["map"]]
        frame = GeoFrame.from_dict(ex["geo_frame"])
        to_map = Transformer.from_crs("EPSG:4326", gmap.crs.to_wkt(), always_xy=True)
        idx = [t for t in range(0, rec.num_frames, every) if ex["gps"][t][2]]
        moving = moving_obstacles(rec) or [np.zeros((0, 5))] * rec.num_frames  # (a collection older than them)
        for t, image in zip(idx, rec.load_images(idx)):
            x, y = rec.positions[t]
            yaw = float(rec.yaws[t])
            world = to_world_frame(dense, np.array([x, y]), yaw)
            static = ~tmap.is_free(world[..., 0], world[..., 1]).all(axis=1)
            agents = blocked_by_moving(arcs, (float(x), float(y), yaw), moving[t], radius)
            out["truth"].append(static | agents)
            out["moving"].append(agents & ~static)
            out["camera"].append(net.blocked_probability([image])[0])
            images.append(image)
            e, n = frame.local_to_utm(np.array([x]), np.array([y]))
            out["map_true"].append(gmap.min_probability(arcs, (float(e[0]), float(n[0]), yaw)))
            lat, lon = ex["gps"][t][:2]
            ge, gn = to_map.transform(lon, lat)
            out["map_gps"].append(gmap.min_probability(arcs, (ge, gn, float(ex["heading"][t]))))
    rated = {k: np.asarray(v, dtype=np.float64) for k, v in out.items()}
    rated["images"] = np.asarray(images)
    return rated


def examples_png(path: Path, images: np.ndarray, truth: np.ndarray, camera: np.ndarray, arcs: np.ndarray,
                 count: int = 8) -> Path:
    """A grid of frames with some arcs blocked in truth (evenly spread over them), each beside its arcs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    some = np.flatnonzero(truth.any(axis=1) & ~truth.all(axis=1))
    pick = some[np.linspace(0, len(some) - 1, min(count, len(some))).astype(int)] if len(some) else []
    ncols = max(len(pick), 1)
    fig, axes = plt.subplots(2, ncols, figsize=(2.2 * ncols, 4.6), squeeze=False)
    cmap = plt.get_cmap("RdYlGn_r")
    for col, i in enumerate(pick):
        axes[0, col].imshow(images[i])
        axes[0, col].set_axis_off()
        ax = axes[1, col]
        for a in range(len(arcs)):
            xy = np.vstack([[0.0, 0.0], arcs[a]])
            ax.plot(-xy[:, 1], xy[:, 0], color=cmap(camera[i, a]), lw=2.2, ls="-" if truth[i, a] else ":")
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    axes[0, 0].set_title("camera frame", fontsize=8, loc="left")
    axes[1, 0].set_title("arcs: colour = camera's p(blocked)\nsolid = blocked in truth", fontsize=7, loc="left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main() -> None:
    from local_planner import held_out_collection, held_out_seeds

    from kiterunner.clearance import load_clearance
    from kiterunner.global_planner import load_planner

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="1000-1001", help="held-out park seeds of each kind")
    p.add_argument("--per-park", type=int, default=4)
    p.add_argument("--every", type=int, default=8, help="rate every n-th frame")
    p.add_argument("--workers", type=int, default=1, help="collection worker processes")
    p.add_argument("--data-dir", default=None, help="cache folder of the collection (default runs/benchmarks/"
                   "local_planner_heldout_<seeds>_x<per-park>, shared with benchmarks/local_planner.py)")
    p.add_argument("--png", default=str(RUNS / "clearance_examples.png"), help="the examples picture")
    p.add_argument("--checkpoint", default=None, help="clearance checkpoint folder (default: the shipped one)")
    args = p.parse_args()
    torch.set_num_threads(1)
    try:
        seeds = held_out_seeds(args.seeds)
        out = Path(args.data_dir or RUNS / f"local_planner_heldout_{args.seeds}_x{args.per_park}")
        t0 = time.perf_counter()
        folders = held_out_collection(out, seeds, args.per_park, args.workers)
        collect_min = (time.perf_counter() - t0) / 60
        net, gp = load_clearance(args.checkpoint), load_planner()
        t0 = time.perf_counter()
        rated = [rate_folder(f, args.every, net, gp) for f in folders]
    except KiterunnerError as exc:
        p.error(str(exc))
    r = {k: np.concatenate([x[k] for x in rated]) for k in rated[0]}
    truth, moving = r["truth"].astype(bool), r["moving"].astype(bool)
    result = {"checkpoint": args.checkpoint or "shipped", "seeds": list(seeds), "per_park": args.per_park,
              "every": args.every, "frames": int(len(truth)),
              "blocked_rate": round(float(truth.mean()), 4), "blocked_by_moving_rate": round(float(moving.mean()), 5),
              "collect_minutes": round(collect_min, 1),
              "rate_minutes": round((time.perf_counter() - t0) / 60, 1)}
    rows = []
    for name, score, blocked in (("camera (ClearanceNet)", r["camera"], r["camera"] > 0.5),
                                 ("map at the GPS fix", -r["map_gps"], r["map_gps"] < 0.3),
                                 ("map at the true pose", -r["map_true"], r["map_true"] < 0.3)):
        auc = float(np.nanmean([auroc(score[:, a], truth[:, a]) for a in range(truth.shape[1])]))
        tp = int((blocked & truth).sum())
        recall, precision = tp / max(int(truth.sum()), 1), tp / max(int(blocked.sum()), 1)
        key = name.split(" (")[0].replace(" ", "_")
        moving_recall = int((blocked & moving).sum()) / max(int(moving.sum()), 1)
        result[key] = {"mean_arc_auc": round(auc, 4), "recall": round(recall, 4), "precision": round(precision, 4),
                       "recall_moving_only": round(moving_recall, 4)}
        rows.append((name, auc, recall, precision, moving_recall))
    print(f"{result['frames']} frames of held-out parks {args.seeds} (both kinds), {100 * truth.mean():.1f} % of "
          f"arcs blocked in truth, {100 * moving.mean():.2f} % by a pedestrian or vehicle alone")
    print(f"{'predictor':<24} {'mean arc AUC':>12} {'recall':>8} {'precision':>10} {'recall, agents only':>20}")
    for name, auc, recall, precision, moving_recall in rows:
        print(f"{name:<24} {auc:>12.3f} {recall:>8.3f} {precision:>10.3f} {moving_recall:>20.3f}")
    result["png"] = str(examples_png(Path(args.png), r["images"], truth, r["camera"], net.arcs))
    print(json.dumps(result, allow_nan=False))


if __name__ == "__main__":
    main()
