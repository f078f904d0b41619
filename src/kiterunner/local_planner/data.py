"""Training samples for the Local Planner from any visualnav-layout dataset.

A sample at frame t of a trajectory holds: the context (frames t - c*context_stride, c = context_size..0, clamped at
the first frame), a subgoal frame t + k (k uniform in min_goal_steps..max_goal_steps), the expert's next `horizon`
waypoints (t + i*waypoint_stride) in the robot frame at t, and the subgoal's localisation features.

Localisation features in training come from the recorded positions plus noise that matches the error of the
difference of two consumer GPS fixes and two compass readings (kiterunner.world.sensors defaults: 0.8 m white noise
and 1.5 m slowly wandering bias per fix and axis; compass 3 deg noise, 2 deg bias). For a subgoal recorded seconds
earlier in the same drive only the white noise remains (about 1.1 m per axis); for a graph node recorded on another
drive the biases add (about 2.4 m per axis). Each sample draws its noise level uniformly from 0 to that worst case,
and in a fraction of samples the fix is marked missing (GPS dropouts), so the model learns to weigh the features by
what the images show.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from PIL import Image
from tqdm import tqdm

from kiterunner.data.peer import crop_to_aspect, known_spacing
from kiterunner.data.visualnav import SPLITS_DIRNAME, TrajectoryRecord, VisualNavDataset, in_manoeuvre, \
    read_data_config, split_datasets
from kiterunner.errors import ConfigError, DatasetError
from kiterunner.geo import GeoFrame, to_robot_frame
from kiterunner.local_planner.config import LocalPlannerConfig
from kiterunner.local_planner.model import LOCALISATION_DIM, localisation_row

# Worst-case relative GPS error per axis (m) and relative compass error (rad), see the module docstring.
GPS_RELATIVE_STD_MAX_M = math.sqrt(2 * 0.8**2 + 2 * 1.5**2)
COMPASS_RELATIVE_STD_MAX_RAD = math.radians(math.sqrt(2 * 3.0**2 + 2 * 2.0**2))


def wrap(angle: np.ndarray | float) -> np.ndarray | float:
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def load_dataset(root: str | Path, split: str | None = "train", on_error: str = "skip",
                 splits_dir: str | Path | None = None) -> tuple[list[TrajectoryRecord], list[tuple[str, str]]]:
    """Trajectories of every dataset in ROOT's splits (e.g. both park kinds), or all folders when split is None
    or the root has no splits. `splits_dir` reads the splits from elsewhere, as the peer's data_split.py writes
    them: a folder holding `<dataset>/{train,test}/traj_names.txt`, or one dataset's folder holding
    `{train,test}/traj_names.txt` (named by that folder). Bad trajectories are skipped with a warning naming them
    (and returned with the reason), or raise DatasetError naming them (on_error="raise")."""
    root = Path(root)
    if splits_dir is not None and split:
        datasets = [VisualNavDataset(root, dataset_name=name, split=split, splits_dir=parent, on_error=on_error)
                    for parent, name in split_datasets(splits_dir)]
    else:
        splits = root / SPLITS_DIRNAME
        names = sorted(p.name for p in splits.iterdir() if p.is_dir()) if split and splits.is_dir() else []
        if split and not names:
            warnings.warn(f"{root} has no {SPLITS_DIRNAME}: using every trajectory folder", stacklevel=2)
        datasets = ([VisualNavDataset(root, dataset_name=n, split=split, on_error=on_error) for n in names] if names
                    else [VisualNavDataset(root, on_error=on_error)])
    records = [r for ds in datasets for r in ds]
    if not records:
        raise DatasetError(f"no usable trajectories in {root} (split {split!r})")
    return records, [s for ds in datasets for s in ds.skipped]


def parse_spacing_overrides(items: Sequence[str] | None) -> dict[str, float]:
    """['recon=0.25', ...] (the --spacing options) -> {dataset: metres}."""
    out = {}
    for item in items or []:
        name, _, value = item.partition("=")
        try:
            metres = float(value)
        except ValueError:
            metres = math.nan
        if not name or not math.isfinite(metres) or metres <= 0:
            raise ConfigError(f"--spacing needs DATASET=METRES with a positive number, got {item!r}")
        out[name] = metres
    return out


def trajectory_spacings(root: str | Path, records: Sequence[TrajectoryRecord],
                        overrides: dict[str, float] | None = None) -> np.ndarray:
    """metric_waypoint_spacing of each trajectory's dataset [len(records)]: an override (by dataset name), else the
    dataset's entry in ROOT/data_config.yaml, else the peer's value for a public dataset of that name (RECON,
    SCAND, GoStanford, SACSoN, TartanDrive), else the mean moving step of that dataset's trajectories. Trajectories
    read without splits belong to one dataset named by data_config.yaml when it lists only one, else by ROOT."""
    root = Path(root)
    overrides = overrides or {}
    path = root / "data_config.yaml"
    config = read_data_config(path) if path.is_file() else {}
    listed = [k for k, v in config.items() if k != "action_stats" and isinstance(v, dict)]
    by_dataset: dict[str, list[int]] = {}
    for i, r in enumerate(records):
        name = r.dataset or (listed[0] if len(listed) == 1 else root.resolve().name)
        by_dataset.setdefault(name, []).append(i)
    unknown = sorted(set(overrides) - set(by_dataset))
    if unknown:
        raise ConfigError(f"--spacing names datasets {unknown} that are not in the data; its datasets: "
                          f"{sorted(by_dataset)}")
    out = np.zeros(len(records))
    for name, members in by_dataset.items():
        entry = config.get(name)
        value = overrides.get(name)
        if value is None and isinstance(entry, dict) and entry.get("metric_waypoint_spacing"):
            value = float(entry["metric_waypoint_spacing"])
        if value is None:
            value = known_spacing(name)
        if value is None:
            value = _mean_step([records[i] for i in members], f"{root} dataset {name!r}")
        out[members] = value
    return out


def _mean_step(records: Sequence[TrajectoryRecord], what: str) -> float:
    steps = np.concatenate([np.linalg.norm(np.diff(r.positions, axis=0), axis=1) for r in records])
    steps = steps[steps > 1e-3]
    if not len(steps):
        raise DatasetError(f"{what}: cannot infer metric_waypoint_spacing (no data_config.yaml entry and no motion); "
                           "give it with --spacing NAME=METRES")
    return float(steps.mean())


# kiterunner's simulated drives (side files naming their park) are all one robot at one rate: its datasets (one per
# park kind) differ in mean step only by how the expert drove, so they share one spacing instead of being scaled
# apart.
_SIMULATOR_ROBOT = "kiterunner simulator"


def spacing_scales(root: str | Path, records: Sequence[TrajectoryRecord],
                   overrides: dict[str, float] | None = None) -> tuple[float, np.ndarray]:
    """(the model's spacing, per-trajectory factor that brings each dataset's metres to it), as GNM/NoMaD divide each
    dataset's waypoints by its own spacing. The model's spacing is the mean over robots of their spacing (the mean
    of their datasets'); every dataset of the simulator is one robot, every other dataset its own."""
    spacings = trajectory_spacings(root, records, overrides)
    robots = [_SIMULATOR_ROBOT if (r.extras or {}).get("park") else f"dataset {r.dataset}" for r in records]
    robot_spacing = {robot: float(np.mean(np.unique(spacings[[i for i, b in enumerate(robots) if b == robot]])))
                     for robot in dict.fromkeys(robots)}
    reference = float(np.mean(list(robot_spacing.values())))
    return reference, np.array([reference / robot_spacing[robot] for robot in robots])


@dataclass
class FrameStore:
    """Every frame of a set of trajectories, resized to the model resolution and kept in memory as uint8.

    Frames that are not square are first centre-cropped to 4:3, as the peer crops every frame, so a 16:9 camera
    gives the same view a 4:3 one does; the 4:3 view is then resized to the square model input, as NoMaD resizes
    it to its 96x96 input (`prepare_images` crops a robot's frames the same way at run time).
    Square frames (kiterunner's collections, on which the shipped planner was trained) are only resized."""

    frames: torch.Tensor  # [N, 3, S, S] uint8
    offsets: np.ndarray  # first frame index of each trajectory
    records: list[TrajectoryRecord]

    @classmethod
    def load(cls, records: Sequence[TrajectoryRecord], size: int, progress: bool = True) -> "FrameStore":
        total = sum(r.num_frames for r in records)
        frames = torch.empty((total, 3, size, size), dtype=torch.uint8)
        offsets = np.zeros(len(records), dtype=np.int64)
        i = 0
        for j, r in enumerate(tqdm(records, desc="load frames", unit="traj", disable=not progress)):
            offsets[j] = i
            for t in range(r.num_frames):
                img = r.load_image(t)
                if img.shape[0] != img.shape[1]:
                    img = crop_to_aspect(img)  # as the peer does: any other aspect to 4:3 (see the docstring)
                if img.shape[0] != size or img.shape[1] != size:
                    img = np.asarray(Image.fromarray(np.ascontiguousarray(img)).resize((size, size), Image.BILINEAR))
                frames[i] = torch.from_numpy(np.array(img, copy=True)).permute(2, 0, 1)
                i += 1
        return cls(frames, offsets, list(records))

    def get(self, traj: np.ndarray, t: np.ndarray) -> torch.Tensor:
        """Frames of (trajectory index, frame index) pairs as floats in [0, 1]."""
        return self.frames[torch.from_numpy(self.offsets[traj] + t)].float().div_(255.0)


class SampleBuilder:
    """Draws training batches (with augmentation) from a FrameStore."""

    def __init__(self, store: FrameStore, cfg: LocalPlannerConfig, spacing_scale: Sequence[float] | None = None,
                 localisation_dropout: float = 0.1, flip_prob: float = 0.5) -> None:
        self.store = store
        self.cfg = cfg
        self.localisation_dropout = localisation_dropout
        self.flip_prob = flip_prob
        reach = cfg.horizon * cfg.waypoint_stride
        # Samples whose future runs through a deliberate bump or its recovery are left out: the planner should not
        # imitate driving into things (the Global Planner learns from those instead).
        rows = []
        for j, r in enumerate(store.records):
            clean = ~in_manoeuvre(r)
            ok = np.array([clean[t:t + reach + 1].all() for t in range(max(r.num_frames - reach, 0))], dtype=bool)
            rows.extend((j, t) for t in np.flatnonzero(ok))
        self.index = np.array(rows, dtype=np.int64).reshape(-1, 2)
        if not len(self.index):
            raise DatasetError(f"no trajectory has {reach} frames (the prediction reach) outside bump manoeuvres")
        # Per-trajectory factor that brings every dataset's metres to the checkpoint's waypoint spacing.
        self.spacing_scale = np.ones(len(store.records)) if spacing_scale is None else np.asarray(spacing_scale)

    def __len__(self) -> int:
        return len(self.index)

    def future_waypoints(self, j: int, t: int) -> np.ndarray:
        r = self.store.records[j]
        steps = t + self.cfg.waypoint_stride * np.arange(1, self.cfg.horizon + 1)
        return to_robot_frame(r.positions[steps], r.positions[t], float(r.yaws[t])) * self.spacing_scale[j]

    def all_waypoints(self) -> np.ndarray:
        """Expert waypoints of every sample [N, H, 2] (metres; for the normaliser statistics)."""
        return np.stack([self.future_waypoints(j, t) for j, t in self.index])

    def batch(self, size: int, rng: np.random.Generator) -> dict[str, torch.Tensor]:
        cfg = self.cfg
        picks = self.index[rng.integers(0, len(self.index), size)]
        traj, t = picks[:, 0], picks[:, 1]
        lengths = np.array([self.store.records[j].num_frames for j in traj])
        offsets = cfg.context_stride * np.arange(-cfg.context_size, 1)
        ctx_t = np.clip(t[:, None] + offsets[None], 0, None)
        context = self.store.get(np.repeat(traj, len(offsets)), ctx_t.ravel()).view(size, len(offsets), 3,
                                                                                   cfg.image_size, cfg.image_size)
        k = rng.integers(cfg.min_goal_steps, cfg.max_goal_steps + 1, size)
        goal_t = np.minimum(t + k, lengths - 1)
        # Distance goals: behind or ahead (localisation compares the view with nodes on both sides), some far away.
        far = rng.random(size) < 0.2
        span = np.where(far, 2 * cfg.max_distance, cfg.max_distance)
        dist_t = np.clip(t + rng.integers(-span, span + 1), 0, lengths - 1)
        waypoints = np.stack([self.future_waypoints(j, tt) for j, tt in zip(traj, t)])
        loc = self._localisation(traj, t, goal_t, rng)
        dist_loc = self._localisation(traj, t, dist_t, rng)
        goal = self.store.get(traj, goal_t)
        dist_goal = self.store.get(traj, dist_t)

        flip = rng.random(size) < self.flip_prob
        if flip.any():
            f = torch.from_numpy(flip)
            context[f] = context[f].flip(-1)
            goal[f] = goal[f].flip(-1)
            dist_goal[f] = dist_goal[f].flip(-1)
            waypoints[flip, :, 1] *= -1
            for arr in (loc, dist_loc):
                arr[flip, 1] *= -1  # dy
                arr[flip, 3] *= -1  # sin(heading)
        gain = torch.from_numpy(rng.uniform(0.85, 1.15, (size, 1, 1, 1, 1)).astype(np.float32))
        context = (context * gain).clamp_(0, 1)
        goal = (goal * gain[:, 0]).clamp_(0, 1)
        dist_goal = (dist_goal * gain[:, 0]).clamp_(0, 1)
        return {
            "context": context, "goal": goal, "localisation": torch.from_numpy(loc),
            "goal_mask": torch.from_numpy(rng.random(size) < cfg.goal_mask_prob),
            "waypoints": torch.from_numpy(waypoints.astype(np.float32)),
            "distance_goal": dist_goal, "distance_localisation": torch.from_numpy(dist_loc),
            "distance": torch.from_numpy(np.abs(dist_t - t)),
        }

    def _localisation(self, traj: np.ndarray, t: np.ndarray, goal_t: np.ndarray, rng: np.random.Generator
                      ) -> np.ndarray:
        out = np.zeros((len(t), LOCALISATION_DIM), dtype=np.float32)
        pos_std = rng.uniform(0, GPS_RELATIVE_STD_MAX_M, len(t))
        yaw_std = rng.uniform(0, COMPASS_RELATIVE_STD_MAX_RAD, len(t))
        valid = rng.random(len(t)) >= self.localisation_dropout
        for i, (j, a, b) in enumerate(zip(traj, t, goal_t)):
            if not valid[i]:
                continue
            r = self.store.records[j]
            noisy_goal = r.positions[b] + rng.normal(0, pos_std[i], 2)
            rel = to_robot_frame(noisy_goal, r.positions[a], float(r.yaws[a])) * self.spacing_scale[j]
            heading = float(r.yaws[b] - r.yaws[a]) + rng.normal(0, yaw_std[i])
            out[i] = localisation_row(rel[0], rel[1], heading, self.cfg)
        return out


def gps_track(extras: dict, n: int, positions: np.ndarray, yaws: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local positions from the recorded GPS fixes (last fix held through dropouts), compass headings, validity."""
    gps = extras.get("gps")
    frame = extras.get("geo_frame")
    if gps is None or frame is None:
        return positions.copy(), yaws.copy(), np.ones(n, bool)
    try:
        arr = np.asarray([[np.nan if v is None else v for v in row] for row in gps], dtype=float)
    except (TypeError, ValueError):
        raise DatasetError("the side file's GPS fixes must be rows of [lat, lon, valid] numbers") from None
    if arr.ndim != 2 or arr.shape != (n, 3):
        raise DatasetError(f"the side file's GPS fixes must be {n} rows of [lat, lon, valid], got shape {list(arr.shape)}")
    valid = (arr[:, 2] > 0.5) & np.isfinite(arr[:, :2]).all(axis=1)
    x, y = GeoFrame.from_dict(frame).wgs84_to_local(np.where(valid, arr[:, 0], 0.0), np.where(valid, arr[:, 1], 0.0))
    xy = np.stack([x, y], axis=1)
    last = None
    for i in range(n):  # hold the last fix through dropouts; before the first fix, use the first one
        if valid[i]:
            last = xy[i].copy()
        elif last is not None:
            xy[i] = last
    if valid.any():
        xy[: int(np.argmax(valid))] = xy[int(np.argmax(valid))]
    heading = np.asarray(extras.get("heading", yaws), float)
    return xy, heading, valid
