"""Training data of the clearance model: camera frames and, for each, which arcs ahead are blocked, read off the
Global Planner's probability map of the trajectory's orthophoto at the frame's recorded pose.

The map is good where the pose is good (recorded poses: odometry or the simulator's; at the true pose it tells
blocked arcs from free ones almost perfectly, ROC AUC 0.99 in benchmarks/clearance.py) and poor where it is not (at
a consumer GPS fix, 2 m off: 0.71); the robot has only the GPS fix when it drives, so the camera learns what the
map says at the recorded pose. Nothing here reads the simulator: a real robot's log with its orthophoto works alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kiterunner.clearance.config import ClearanceConfig
from kiterunner.data.visualnav import TrajectoryRecord
from kiterunner.errors import DatasetError
from kiterunner.local_planner.model import prepare_images


@dataclass
class ClearanceData:
    frames: np.ndarray  # uint8 [M, S, S, 3]
    blocked: np.ndarray  # uint8 [M, A]
    map_index: np.ndarray  # int [M]: which of `maps` each frame was driven on
    maps: list[str]


def map_headings(record: TrajectoryRecord) -> np.ndarray:
    """Heading of each frame on the map grid (radians, counter-clockwise from east): the trajectory's own yaws where
    its side file places it by geo_frame (simulated drives: the local frame is the map grid), else its compass
    headings (a real robot, placed by GPS, whose odometry yaw starts anywhere)."""
    extras = record.extras or {}
    if extras.get("geo_frame"):
        return np.asarray(record.yaws, dtype=np.float64)
    heading = extras.get("heading")
    if not heading:
        raise DatasetError(f"trajectory {record.name!r} is placed on the map by GPS but its side file has no "
                           "compass 'heading', so the arcs cannot be turned onto the map")
    return np.array([np.nan if h is None else h for h in heading], dtype=np.float64)


def frame_labels(gmap, record: TrajectoryRecord, config: ClearanceConfig, frame_every: int
                 ) -> tuple[list[int], np.ndarray]:
    """(frame indices, blocked [F, A]) of every `frame_every`-th frame that can be placed on the map `gmap`."""
    from kiterunner.global_planner.labels import utm_positions

    e, n, ok = utm_positions(record, gmap.crs)
    heading = map_headings(record)
    arcs = config.arcs()
    idx, rows = [], []
    for t in range(0, record.num_frames, frame_every):
        pose = (float(e[t]), float(n[t]), float(heading[t]))
        if not ok[t] or not np.isfinite(pose).all() or not gmap.covers(np.array([pose[:2]]))[0]:
            continue
        idx.append(t)
        rows.append(gmap.min_probability(arcs, pose) < config.blocked_below)
    return idx, np.asarray(rows, dtype=np.uint8).reshape(-1, len(arcs))


def load_clearance_data(data_dir: str | Path, config: ClearanceConfig, frame_every: int, *,
                        global_planner: str | None = None, progress: bool = True) -> ClearanceData:
    """Frames and labels of a dataset's trajectories driven on orthophotos (those naming one in their side file's
    'map'); held-out parks are refused (`map_trajectories`)."""
    from tqdm import tqdm

    from kiterunner.global_planner import load_planner
    from kiterunner.global_planner.labels import map_trajectories
    from kiterunner.global_planner.runtime import GlobalMap

    data_dir = Path(data_dir)
    by_map = map_trajectories(data_dir)
    model, stats = load_planner(global_planner)
    maps = sorted(by_map)
    frames, blocked, where = [], [], []
    for i, rel in enumerate(tqdm(maps, desc="label frames", unit="map", disable=not progress)):
        path = data_dir / rel
        if not path.is_file():
            raise DatasetError(f"{data_dir}: trajectories name the orthophoto {rel}, which does not exist")
        gmap = GlobalMap(model, stats, path)
        for rec in by_map[rel]:
            idx, lab = frame_labels(gmap, rec, config, frame_every)
            if not idx:
                continue
            images = prepare_images(rec.load_images(idx), config.image_size)
            frames.append((images * 255.0).round().byte().permute(0, 2, 3, 1).numpy())
            blocked.append(lab)
            where.append(np.full(len(idx), i))
    if not frames:
        raise DatasetError(f"{data_dir}: no frame could be placed on its orthophoto")
    return ClearanceData(np.concatenate(frames), np.concatenate(blocked), np.concatenate(where), maps)
