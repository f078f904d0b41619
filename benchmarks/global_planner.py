"""Global Planner benchmark: map quality on held-out parks, mapping speed, memory on a huge GeoTIFF, scoring speed.

    python benchmarks/global_planner.py [--seeds 1000-1005] [--calibrate-seeds 0-2] [--checkpoint DIR]

Targets (issue #3, 2 threads): IoU(traversable) >= 0.85 structured, >= 0.70 unstructured; AUROC >= 0.95 both;
2000x2000 orthophoto <= 5 s; 10000x10000 GeoTIFF with peak RSS < 2 GiB; 8 candidates x 8 waypoints <= 1 ms.
Prints a table and a final JSON line."""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

TARGETS = {"iou_structured": 0.85, "iou_unstructured": 0.70, "auroc": 0.95, "map_2000_s": 5.0,
           "peak_rss_10000_gib": 2.0, "score_8x8_ms": 1.0}


def make_big_geotiff(path: Path, side: int) -> None:
    """A side x side orthophoto GeoTIFF tiled from a held-out park's orthophoto, written window by window."""
    import rasterio
    from rasterio.windows import Window

    from kiterunner.world import ParkConfig, generate_park, render_orthophoto

    park = generate_park(ParkConfig(kind="structured", seed=1000))
    tile = render_orthophoto(park, 0.1).transpose(2, 0, 1)  # 3 x 2000 x 2000
    frame = park.frame
    profile = {"driver": "GTiff", "height": side, "width": side, "count": 3, "dtype": "uint8", "crs": frame.crs,
               "transform": frame.transform(0.1), "tiled": True, "blockxsize": 256, "blockysize": 256,
               "compress": "deflate", "BIGTIFF": "IF_SAFER", "photometric": "RGB"}
    th, tw = tile.shape[1:]
    with rasterio.open(path, "w", **profile) as dst:
        for r in range(0, side, th):
            for c in range(0, side, tw):
                h, w = min(th, side - r), min(tw, side - c)
                dst.write(tile[:, :h, :w], window=Window(c, r, w, h))


def big_map_part(checkpoint: str | None, src: Path) -> dict:
    """Map a big GeoTIFF and report the peak RSS; runs in a fresh process so that the RSS is the mapping's alone."""
    import rasterio
    import torch

    from kiterunner.global_planner import load_planner
    from kiterunner.global_planner.inference import predict_geotiff

    torch.set_num_threads(2)
    model, stats = load_planner(checkpoint)
    rss_loaded = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    t0 = time.perf_counter()
    out = predict_geotiff(model, stats, src, src.with_name("big_prob.tif"), progress=False)
    seconds = time.perf_counter() - t0
    with rasterio.open(src) as a, rasterio.open(out) as b:
        ok = (a.width, a.height, a.transform, a.crs) == (b.width, b.height, b.transform, b.crs)
        side = a.width
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # ru_maxrss is in KiB on Linux
    return {"side": side, "seconds": seconds, "peak_rss_gib": peak, "rss_after_loading_gib": rss_loaded,
            "georeference_ok": bool(ok)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="1000-1005", help="held-out park seeds")
    ap.add_argument("--calibrate-seeds", default="0-2", help="training park seeds for the threshold calibration")
    ap.add_argument("--checkpoint", default=None)
    ap.add_argument("--big-side", type=int, default=10000)
    ap.add_argument("--test-data", default="/work/data/sim_test",
                    help="held-out drives (park seeds >= 1000) for the path head; skipped if absent")
    ap.add_argument("--big-map-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--big-tif", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.big_map_only:
        print(json.dumps(big_map_part(args.checkpoint, Path(args.big_tif))))
        return

    import torch

    from kiterunner.evaluation.global_planner import evaluate, parse_seeds
    from kiterunner.global_planner import ProbabilityMap, load_planner, predict_array, score_candidates
    from kiterunner.world import ParkConfig, generate_park, render_orthophoto

    torch.set_num_threads(2)
    seeds, cal = parse_seeds(args.seeds), parse_seeds(args.calibrate_seeds)
    res: dict = {"held_out_seeds": seeds, "calibration_seeds": cal, "threads": 2}
    for kind in ("structured", "unstructured"):
        for map_kind in ("uav", "satellite"):
            s = evaluate(kind, seeds, map_kind, args.checkpoint, cal if map_kind == "uav" else None)
            cal_text = (f"  IoU@{s['calibrated_threshold']:.2f} {s['iou_calibrated']:.3f}"
                        if "iou_calibrated" in s else "")
            print(f"{kind:12s} {map_kind:9s} IoU {s['iou']:.3f}  F1 {s['f1']:.3f}  AUROC {s['auroc']:.3f}  "
                  f"(all-traversable IoU {s['all_traversable_iou']:.3f}){cal_text}", flush=True)
            res[f"{kind}_{map_kind}"] = {k: v for k, v in s.items() if k not in ("per_park", "seeds", "kind", "map")}

    if Path(args.test_data).is_dir():
        from kiterunner.evaluation.global_planner import path_head_eval

        res["path_head"] = path_head_eval(args.test_data, args.checkpoint)
        print("path head", json.dumps(res["path_head"]), flush=True)

    # speed: a 2000 x 2000 orthophoto (0.1 m) with 2 threads
    model, stats = load_planner(args.checkpoint)
    ortho = render_orthophoto(generate_park(ParkConfig(kind="unstructured", seed=1001)), 0.1).transpose(2, 0, 1).copy()
    valid = np.ones(ortho.shape[1:], bool)
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        predict_array(model, stats, ortho, valid, 0.1)
        times.append(time.perf_counter() - t0)
    res["map_2000_s"] = float(np.median(times))

    # scoring 8 candidates of 8 waypoints
    probs = np.random.default_rng(0).random((2000, 2000)).astype(np.float32)
    from affine import Affine

    pmap = ProbabilityMap(probs, Affine(0.1, 0, 0, 0, -0.1, 200.0))
    cands = np.cumsum(np.random.default_rng(1).normal(0.4, 0.1, (8, 8, 2)), axis=1)
    for _ in range(50):
        score_candidates(pmap, cands, (100.0, 100.0, 0.3), (150.0, 120.0))
    ts = []
    for _ in range(2000):
        t0 = time.perf_counter()
        score_candidates(pmap, cands, (100.0, 100.0, 0.3), (150.0, 120.0))
        ts.append(time.perf_counter() - t0)
    res["score_8x8_ms"] = float(np.median(ts) * 1e3)

    # memory: a 10000 x 10000 GeoTIFF, in a fresh process
    with tempfile.TemporaryDirectory() as tmp:
        big_tif = Path(tmp) / "big_ortho.tif"
        make_big_geotiff(big_tif, args.big_side)
        cmd = [sys.executable, __file__, "--big-map-only", "--big-tif", str(big_tif)]
        if args.checkpoint:
            cmd += ["--checkpoint", args.checkpoint]
        proc = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "OMP_NUM_THREADS": "2"})
        if proc.returncode != 0:
            raise SystemExit(f"big-map part failed:\n{proc.stderr[-2000:]}")
        big = json.loads(proc.stdout.strip().splitlines()[-1])
    res["big_map"] = big

    rows = [
        ("IoU structured (uav, t=0.5)", res["structured_uav"]["iou"], ">=", TARGETS["iou_structured"]),
        ("IoU unstructured (uav, t=0.5)", res["unstructured_uav"]["iou"], ">=", TARGETS["iou_unstructured"]),
        ("IoU untraversable structured (uav)", res["structured_uav"]["iou_blocked"], "", None),
        ("IoU untraversable unstructured (uav)", res["unstructured_uav"]["iou_blocked"], "", None),
        ("AUROC structured (uav)", res["structured_uav"]["auroc"], ">=", TARGETS["auroc"]),
        ("AUROC unstructured (uav)", res["unstructured_uav"]["auroc"], ">=", TARGETS["auroc"]),
        ("IoU structured (satellite)", res["structured_satellite"]["iou"], "", None),
        ("IoU unstructured (satellite)", res["unstructured_satellite"]["iou"], "", None),
        ("AUROC structured (satellite)", res["structured_satellite"]["auroc"], "", None),
        ("AUROC unstructured (satellite)", res["unstructured_satellite"]["auroc"], "", None),
        ("2000x2000 map, s (2 threads)", res["map_2000_s"], "<=", TARGETS["map_2000_s"]),
        (f"{big['side']}^2 map peak RSS, GiB", big["peak_rss_gib"], "<", TARGETS["peak_rss_10000_gib"]),
        (f"{big['side']}^2 map time, s", big["seconds"], "", None),
        ("score 8x8, ms", res["score_8x8_ms"], "<=", TARGETS["score_8x8_ms"]),
    ]
    if "path_head" in res:
        ph = res["path_head"]
        rows += [("path head AUROC, free vs blocked", ph["head_auroc_synthetic_free_vs_blocked"], "", None),
                 ("mean P_m AUROC, free vs blocked", ph["map_auroc_synthetic_free_vs_blocked"], "", None)]
    print(f"\n{'metric':38s} {'value':>9s}  target")
    passed = {}
    for name, value, op, target in rows:
        checks = {">=": lambda v, t: v >= t, "<=": lambda v, t: v <= t, "<": lambda v, t: v < t}
        ok = None if target is None else checks[op](value, target)
        if ok is not None:
            passed[name] = bool(ok)
        print(f"{name:38s} {value:9.3f}  {op} {'' if target is None else target}"
              f"{'' if ok is None else ('  ok' if ok else '  MISSED')}")
    res["targets_met"] = passed
    print(json.dumps(res))


if __name__ == "__main__":
    main()
