"""Training data of the clearance model: camera frames and, for each, which arcs ahead are blocked, read off the
Global Planner's probability map of the trajectory's orthophoto at the frame's recorded pose, and by the pedestrians
and vehicles the side file records near the robot at that frame (a tracker's report; kiterunner.data.moving), which
no map shows.

The map is good where the pose is good (recorded poses: odometry or the simulator's; at the true pose it tells
blocked arcs from free ones almost perfectly, ROC AUC 0.99 in benchmarks/clearance.py) and poor where it is not (at
a consumer GPS fix, 2 m off: 0.71); the robot has only the GPS fix when it drives, so the camera learns what the
map says at the recorded pose. Nothing here reads the simulator: a real robot's log with its orthophoto works alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kiterunner.clearance.config import ClearanceConfig
from kiterunner.data.moving import moving_obstacles
from kiterunner.data.visualnav import TrajectoryRecord
from kiterunner.errors import DatasetError
from kiterunner.geo import path_check_points, to_world_frame
from kiterunner.local_planner.model import prepare_images


@dataclass
class ClearanceData:
    frames: np.ndarray  # uint8 [M, S, S, 3]
    blocked: np.ndarray  # uint8 [M, A]
    map_index: np.ndarray  # int [M]: which of `maps` each frame was driven on
    maps: list[str]
    by_moving: np.ndarray  # bool [M, A]: arcs a recorded pedestrian or vehicle blocks (all False without records)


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


def blocked_by_moving(arcs: np.ndarray, pose: tuple[float, float, float], obstacles: np.ndarray,
                      margin_m: float) -> np.ndarray:
    """bool [A]: which robot-frame arcs [A, N, 2] (their waypoints and the midpoints between them, from the robot
    on) pass within `margin_m` of an obstacle [K, 5] (x, y, heading, half width, half length; a disc when the half
    length is 0, else a box), all in the frame of `pose` (x, y, yaw)."""
    if not len(obstacles):
        return np.zeros(len(arcs), dtype=bool)
    world = to_world_frame(path_check_points(arcs), np.array(pose[:2]), pose[2])
    wx, wy = world[..., 0], world[..., 1]
    hit = np.zeros(len(arcs), dtype=bool)
    for ox, oy, heading, half_width, half_length in obstacles:
        dx, dy = wx - ox, wy - oy
        if half_length > 0:  # a vehicle: distance to its box
            ch, sh = math.cos(heading), math.sin(heading)
            qx = np.maximum(np.abs(ch * dx + sh * dy) - half_length, 0.0)
            qy = np.maximum(np.abs(ch * dy - sh * dx) - half_width, 0.0)
            dist = np.hypot(qx, qy)
        else:
            dist = np.hypot(dx, dy) - half_width
        hit |= (dist < margin_m).any(axis=1)
    return hit


def frame_labels(gmap, record: TrajectoryRecord, config: ClearanceConfig, frame_every: int
                 ) -> tuple[list[int], np.ndarray, np.ndarray]:
    """(frame indices, blocked [F, A], of those the arcs that moving obstacles block [F, A]) of every
    `frame_every`-th frame that can be placed on the map `gmap`."""
    from kiterunner.global_planner.labels import utm_positions

    e, n, ok = utm_positions(record, gmap.crs)
    heading = map_headings(record)
    moving = moving_obstacles(record)
    arcs = config.arcs()
    idx, rows, moved = [], [], []
    for t in range(0, record.num_frames, frame_every):
        pose = (float(e[t]), float(n[t]), float(heading[t]))
        if not ok[t] or not np.isfinite(pose).all() or not gmap.covers(np.array([pose[:2]]))[0]:
            continue
        idx.append(t)
        by_moving = np.zeros(len(arcs), dtype=bool)
        if moving is not None:  # recorded in the trajectory's own frame, as its positions and yaws are
            local = (float(record.positions[t, 0]), float(record.positions[t, 1]), float(record.yaws[t]))
            by_moving = blocked_by_moving(arcs, local, moving[t], config.moving_margin_m)
        rows.append((gmap.min_probability(arcs, pose) < config.blocked_below) | by_moving)
        moved.append(by_moving)
    return (idx, np.asarray(rows, dtype=np.uint8).reshape(-1, len(arcs)),
            np.asarray(moved, dtype=bool).reshape(-1, len(arcs)))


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
    frames, blocked, where, moved = [], [], [], []
    for i, rel in enumerate(tqdm(maps, desc="label frames", unit="map", disable=not progress)):
        path = data_dir / rel
        if not path.is_file():
            raise DatasetError(f"{data_dir}: trajectories name the orthophoto {rel}, which does not exist")
        gmap = GlobalMap(model, stats, path)
        for rec in by_map[rel]:
            idx, lab, by_moving = frame_labels(gmap, rec, config, frame_every)
            if not idx:
                continue
            images = prepare_images(rec.load_images(idx), config.image_size)
            frames.append((images * 255.0).round().byte().permute(0, 2, 3, 1).numpy())
            blocked.append(lab)
            moved.append(by_moving)
            where.append(np.full(len(idx), i))
    if not frames:
        raise DatasetError(f"{data_dir}: no frame could be placed on its orthophoto")
    return ClearanceData(np.concatenate(frames), np.concatenate(blocked), np.concatenate(where), maps,
                         np.concatenate(moved))
