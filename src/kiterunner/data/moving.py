"""Moving obstacles near the robot at each recorded frame, as a range sensor's people-and-vehicle tracker would
report them: the side file's per-frame "moving_obstacles", each a list of [x, y, heading, half width, half length]
in the trajectory's own frame (a pedestrian is a disc of radius half width, half length 0; a vehicle a box).

The camera clearance model learns from them that a pedestrian or a car in front blocks the arcs through it, which
the Global Planner's map (static by nature) cannot say. Simulated drives record them as they are driven; a
collection made before they were recorded gets them back with `add_moving_obstacles`, exactly, because the
collection's agents never wait for the robot, so where they are is a function of the park and the time alone.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from kiterunner.data.visualnav import MOVING_OBSTACLES, SIDE_FILE, TrajectoryRecord, VisualNavDataset
from kiterunner.errors import DatasetError
from kiterunner.outputs import atomic_write_bytes

MOVING_RANGE_M = 12.0  # a tracker's reach; the clearance arcs look 2.7 m ahead


def nearby_moving_obstacles(sim, x: float, y: float, t: float, range_m: float = MOVING_RANGE_M) -> list[list[float]]:
    """[x, y, heading, half width, half length] of every agent of `sim` (a world.ParkSim) within `range_m` of (x, y)
    at time t."""
    poses, sizes = sim.agent_poses(t), sim.agent_footprints()
    near = np.hypot(poses[:, 0] - x, poses[:, 1] - y) <= range_m
    return [[round(float(v), 3) for v in (*p, *s)] for p, s in zip(poses[near], sizes[near])]


def moving_obstacles(record: TrajectoryRecord) -> list[np.ndarray] | None:
    """The side file's moving obstacles, one [K, 5] array a frame (None when it records none), checked: five finite
    numbers each, sizes not negative."""
    frames = (record.extras or {}).get(MOVING_OBSTACLES)
    if frames is None:
        return None
    out = []
    for t, frame in enumerate(frames):
        try:
            arr = np.asarray(frame, dtype=np.float64).reshape(-1, 5)
        except (TypeError, ValueError):
            raise DatasetError(f"trajectory {record.name!r}: {MOVING_OBSTACLES}[{t}] must be a list of [x, y, heading, "
                               "half width, half length]") from None
        if not np.isfinite(arr).all() or (arr[:, 3:] < 0).any():
            raise DatasetError(f"trajectory {record.name!r}: {MOVING_OBSTACLES}[{t}] has a value that is not finite "
                               "or a negative size")
        out.append(arr)
    return out


def add_moving_obstacles(data_dir: str | Path, *, progress: bool = True) -> tuple[int, int]:
    """Write the moving obstacles into the side file of every simulated trajectory of a kiterunner collection that
    lacks them (the park rebuilt from the side file's park kind and seed and the collection's park size; each
    frame's time from its start time and timestamps). Returns (trajectories updated, already had them)."""
    from tqdm import tqdm

    from kiterunner.world import ParkConfig, generate_park
    from kiterunner.world.sim import ParkSim

    data_dir = Path(data_dir)
    settings_path = data_dir / "collection.json"
    try:
        settings = json.loads(settings_path.read_text())
    except (OSError, ValueError) as exc:
        raise DatasetError(f"{settings_path} is missing or unreadable ({exc}): moving obstacles can only be added to "
                           "a kiterunner collection, whose settings give the park size") from None
    todo: dict[tuple[str, int], list[TrajectoryRecord]] = {}
    had = 0
    for rec in VisualNavDataset(data_dir, on_error="raise"):
        extras = rec.extras or {}
        if MOVING_OBSTACLES in extras:
            had += 1
            continue
        park = extras.get("park") or {}
        if not isinstance(park.get("kind"), str) or not isinstance(park.get("seed"), int) \
                or "start_time_s" not in extras or "timestamps" not in extras:
            raise DatasetError(f"trajectory {rec.name!r} is not a simulated drive (its side file lacks the park, "
                               "start_time_s or timestamps)")
        todo.setdefault((park["kind"], park["seed"]), []).append(rec)
    updated = 0
    for (kind, seed), records in tqdm(sorted(todo.items()), desc="moving obstacles", unit="park",
                                      disable=not progress):
        size = (settings.get(kind) or {}).get("size_m")
        if not isinstance(size, (int, float)) or not math.isfinite(size):
            raise DatasetError(f"{settings_path} gives no park size for {kind!r} parks")
        sim = ParkSim(generate_park(ParkConfig(kind=kind, seed=seed, size_m=float(size))))
        for rec in records:
            t0 = float(rec.extras["start_time_s"])
            rec.extras[MOVING_OBSTACLES] = [nearby_moving_obstacles(sim, float(x), float(y), t0 + float(t))
                                            for (x, y), t in zip(rec.positions, rec.extras["timestamps"])]
            atomic_write_bytes(rec.path / SIDE_FILE, json.dumps(rec.extras, allow_nan=False).encode("utf-8"))
            updated += 1
    return updated, had
