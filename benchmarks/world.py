"""World benchmarks: first-person FPS, orthophoto time, simulation steps/s, data collection frames/s.

Floors (issue 2, on 2 CPU cores): FPV 96x96 >= 100 fps structured and >= 50 unstructured; a 2000x2000 orthophoto
<= 1 s; >= 2000 simulation steps/s without rendering. Medians over repeats (the machines are shared).
Prints a table and a final JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from kiterunner.world import ParkConfig, ParkRenderer, generate_park, traversability_map  # noqa: E402
from kiterunner.world.sim import ParkSim  # noqa: E402


def fpv_fps(park, tmap, frames: int, repeats: int) -> float:
    """Frames per second of 96x96 views along a drive-like sequence of free poses, agents moving."""
    rng = np.random.default_rng(0)
    poses = []
    while len(poses) < frames:
        x, y = rng.uniform(5, park.size_m - 5, 2)
        if tmap.is_free(x, y):
            poses.append((x, y, rng.uniform(-np.pi, np.pi)))
    rates = []
    with ParkRenderer(park, 96, 96) as r:
        r.fpv(*poses[0])  # context creation is not part of the rate
        for _ in range(repeats):
            t0 = time.perf_counter()
            for k, p in enumerate(poses):
                r.fpv(*p, t=0.1 * k)
            rates.append(frames / (time.perf_counter() - t0))
    return statistics.median(rates)


def ortho_seconds(park, repeats: int) -> float:
    times = []
    with ParkRenderer(park, 96, 96) as r:
        r.orthophoto(0.1)  # first call builds the 2048 context
        for _ in range(repeats):
            t0 = time.perf_counter()
            img = r.orthophoto(0.1)
            times.append(time.perf_counter() - t0)
    assert img.shape == (2000, 2000, 3)
    return statistics.median(times)


def sim_steps_per_s(park, steps: int, repeats: int) -> float:
    sim = ParkSim(park, seed=0)
    tmap = traversability_map(park)
    rng = np.random.default_rng(1)
    while True:
        x, y = rng.uniform(5, park.size_m - 5, 2)
        if tmap.is_free(x, y):
            break
    cmds = np.stack([rng.uniform(0, 1.2, steps), rng.uniform(-1, 1, steps)], axis=1)
    rates = []
    for _ in range(repeats):
        sim.reset(x, y, 0.0)
        t0 = time.perf_counter()
        for v, w in cmds:
            sim.step(v, w)
        rates.append(steps / (time.perf_counter() - t0))
    return statistics.median(rates)


def collection_fps(kind: str) -> float:
    from kiterunner.data.collect import CollectConfig, collect
    from kiterunner.data.visualnav import VisualNavDataset

    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        collect(CollectConfig(kind=kind, seeds=(1000,), per_park=3), d, progress=False)
        dt = time.perf_counter() - t0
        frames = sum(r.num_frames for r in VisualNavDataset(d))
    return frames / dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--frames", type=int, default=300)
    args = ap.parse_args()
    results: dict[str, float] = {}
    for kind in ("structured", "unstructured"):
        # Seeds >= 1000: parks never used for training.
        park = generate_park(ParkConfig(kind=kind, seed=1000))
        tmap = traversability_map(park)
        results[f"fpv_fps_{kind}"] = fpv_fps(park, tmap, args.frames, args.repeats)
        results[f"ortho_2000px_s_{kind}"] = ortho_seconds(park, max(3, args.repeats // 2))
        results[f"sim_steps_per_s_{kind}"] = sim_steps_per_s(park, 5000, args.repeats)
        results[f"collect_frames_per_s_{kind}"] = collection_fps(kind)
    floors = {"fpv_fps_structured": (">=", 100), "fpv_fps_unstructured": (">=", 50),
              "ortho_2000px_s_structured": ("<=", 1.0), "ortho_2000px_s_unstructured": ("<=", 1.0),
              "sim_steps_per_s_structured": (">=", 2000), "sim_steps_per_s_unstructured": (">=", 2000)}
    print(f"{'metric':34s} {'value':>12s}  floor")
    for k, v in results.items():
        op, floor = floors.get(k, ("", None))
        ok = "" if floor is None else ("ok" if (v >= floor if op == ">=" else v <= floor) else "BELOW FLOOR")
        print(f"{k:34s} {v:12.2f}  {op} {floor if floor is not None else '-'} {ok}")
    print(json.dumps({"benchmark": "world", **{k: round(v, 4) for k, v in results.items()}}))
    sys.stdout.flush()


if __name__ == "__main__":
    main()
