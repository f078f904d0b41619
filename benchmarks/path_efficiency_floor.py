"""How low PE can be for a robot that goes nearer the landmarks than the ground truth has to: the harness's optimal
path only touches each landmark's reach disk (8 m), so a robot passing within r m of each pays at least
optimal(r) / optimal(8) in PE, however well it drives.

    python benchmarks/path_efficiency_floor.py [--seeds 1000-1003] [--kinds structured,unstructured]
                                               [--radii 6,4,3] [--tasks 3] [--runs OUT ...]

It makes its own held-out data: each park and its tasks are drawn exactly as `kiterunner eval` draws them (the
task lengths of the paper, 3-5 landmarks, reach 8 m), and the ground-truth planner of the harness then plans the
same task with the smaller reach. Prints the floor per kind and radius (median and range over the tasks) and a
final JSON line. KiteRunner passes landmarks from `FollowerConfig.landmark_place_m` (4.5 m) of where the views place
them, about 3-5 m from their centres. `--runs` reads navigation runs (folders `kiterunner eval` or
benchmarks/navigation.py wrote, e.g. runs/bench_navigation/structured) and prints how near each method's robots came
to the landmarks: per trial that reached them all, the closest point of the driven path to each landmark's centre.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1000-1003", help="held-out park seeds (>= 1000), e.g. 1000-1003")
    ap.add_argument("--kinds", default="structured,unstructured")
    ap.add_argument("--radii", default="6,4,3", help="pass distances (m) to compare with the harness's reach")
    ap.add_argument("--tasks", type=int, default=3)
    ap.add_argument("--runs", nargs="*", default=[], help="navigation run folders to read the closest approaches from")
    args = ap.parse_args(argv)

    from tqdm import tqdm

    from kiterunner.data.collect import parse_seed_range
    from kiterunner.errors import ConfigError
    from kiterunner.evaluation.navigation import HELD_OUT_MIN_SEED, HarnessConfig
    from kiterunner.evaluation.tasks import TaskConfig, make_tasks, optimal_route
    from kiterunner.world import ParkConfig, generate_park, traversability_map

    seeds = list(parse_seed_range(args.seeds))
    if min(seeds) < HELD_OUT_MIN_SEED:
        raise ConfigError(f"seeds below {HELD_OUT_MIN_SEED} are training parks; give held-out ones")
    radii = [float(r) for r in args.radii.split(",") if r.strip()]
    kinds = [k.strip() for k in args.kinds.split(",") if k.strip()]
    reach = HarnessConfig().reach_m
    result: dict = {"benchmark": "path_efficiency_floor", "seeds": args.seeds, "reach_m": reach, "kinds": {}}
    for kind in kinds:
        ratios: dict[float, list[float]] = {r: [] for r in radii}
        for seed in tqdm(seeds, desc=f"PE floor {kind}", unit="park"):
            park = generate_park(ParkConfig(kind=kind, seed=seed, size_m=HarnessConfig().size_m))
            tmap = traversability_map(park)
            for spec in make_tasks(park, tmap, TaskConfig(tasks=args.tasks, reach_m=reach), seed=seed):
                for r in radii:
                    near = optimal_route(tmap, spec.start[:2], spec.landmark_xy, r).length_m
                    ratios[r].append(near / spec.optimal.length_m)
        result["kinds"][kind] = {}
        for r in radii:
            v = np.array(ratios[r])
            result["kinds"][kind][f"{r:g}"] = {"median": round(float(np.median(v)), 4), "min": round(float(v.min()), 4),
                                               "max": round(float(v.max()), 4), "tasks": len(v)}
            print(f"{kind:12s} passing within {r:g} m of each landmark: PE >= {np.median(v):.3f} (median of {len(v)} "
                  f"tasks; {v.min():.3f}-{v.max():.3f})")
    for run in args.runs:
        result.setdefault("closest_approach_m", {})[run] = closest_approaches(run)
    print(json.dumps(result))
    return 0


def closest_approaches(run: str) -> dict:
    """Per method of a navigation run folder: the median (and quartiles) over its successful trials' landmarks of
    the closest the driven path came to the landmark's centre."""
    from pathlib import Path

    from kiterunner.evaluation.navigation import read_records
    from kiterunner.evaluation.tasks import task_from_json

    tasks = {}
    for f in Path(run).glob("parks/*/tasks.json"):  # as prepare_park wrote them
        saved = json.loads(f.read_text())
        tasks[(saved["park"]["kind"], saved["park"]["seed"])] = [task_from_json(t) for t in saved["tasks"]]
    near: dict[str, list[float]] = {}
    for r in read_records(Path(run)):
        spec = tasks.get((r["kind"], r["park_seed"]), [])
        if not r.get("success") or r["task"] >= len(spec) or not r.get("path"):
            continue
        path = np.asarray(r["path"], dtype=float)
        for xy in spec[r["task"]].landmark_xy:
            near.setdefault(r["method"], []).append(float(np.hypot(*(path - np.asarray(xy)).T).min()))
    out = {}
    for method, d in near.items():
        q1, med, q3 = np.percentile(d, [25, 50, 75])
        out[method] = {"median": round(float(med), 2), "q1": round(float(q1), 2), "q3": round(float(q3), 2),
                       "n": len(d)}
        print(f"{run}: {method:22s} closest approach to the landmarks {med:.1f} m (median of {len(d)}; "
              f"quartiles {q1:.1f}-{q3:.1f} m)")
    return out


if __name__ == "__main__":
    sys.exit(main())
