"""What the visualnav-transformer training code (GNM / ViNT / NoMaD) assumes of a dataset, so that the datasets
kiterunner writes train those models correctly and the public datasets are read as that code reads them.

- Per-dataset settings (`metric_waypoint_spacing`, metres between consecutive frames) come only from the peer's own
  package file `train/vint_train/data/data_config.yaml`, never from the dataset folder; known values of the public
  datasets are in PEER_SPACING.
- `action_stats` in that file is one pair of bounds shared by every dataset: the per-axis min and max of the
  deltas between consecutive future waypoints, in the robot frame of the current frame and divided by the
  dataset's spacing; training maps them to [-1, 1] (x -> 2 (x - min) / (max - min) - 1). `peer_action_stats`
  computes them for a set of trajectories over the longest horizon the peer predicts (NoMaD's 8 waypoints).
- Every image is centre-cropped to 4:3 before it is resized to the model's input (`crop_to_aspect`); the peer's
  bag processing writes 160x120 frames.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
import yaml
from PIL import Image

from kiterunner.errors import ConfigError

# metric_waypoint_spacing of the public datasets in the peer's data_config.yaml (metres per frame).
PEER_SPACING = {"recon": 0.25, "scand": 0.38, "go_stanford": 0.12, "sacson": 0.255, "tartan_drive": 0.72}
# The peer's shipped action_stats, which a user widens (never narrows) to cover a new dataset.
PEER_ACTION_STATS = {"min": [-2.5, -4.0], "max": [5.0, 4.0]}
PEER_ASPECT = 4 / 3
PEER_IMAGE_SIZE = (160, 120)  # (width, height) of the frames the peer's bag processing writes
PEER_HORIZON = 8  # waypoints NoMaD predicts (ViNT and GNM: 5, a prefix of these)


def _normalised(name: str) -> str:
    return re.sub(r"[^a-z0-9]", "", name.lower())


_KNOWN = {_normalised(k): v for k, v in PEER_SPACING.items()} | {"gostanford2": PEER_SPACING["go_stanford"]}


def known_spacing(dataset_name: str | None) -> float | None:
    """The peer's metric_waypoint_spacing for a public dataset name (any case, with or without '_'), else None."""
    return _KNOWN.get(_normalised(dataset_name)) if dataset_name else None


def parse_image_size(text: str | int | Sequence[int]) -> tuple[int, int]:
    """'160x120' -> (160, 120); '96' or 96 -> (96, 96); each side 16..1024 px."""
    if isinstance(text, (tuple, list)):
        parts = list(text)
    else:
        parts = str(text).lower().split("x")
    try:
        if len(parts) not in (1, 2):
            raise ValueError
        w, h = (int(parts[0]), int(parts[-1]))
    except ValueError:
        raise ConfigError(f"bad image size {text!r}: expected WxH like 160x120, or one number for a square") from None
    if not (16 <= w <= 1024 and 16 <= h <= 1024):
        raise ConfigError(f"image size {w}x{h} is outside 16-1024 px a side")
    return w, h


def crop_to_aspect(image: np.ndarray, aspect: float = PEER_ASPECT) -> np.ndarray:
    """Centre crop of an HxWx3 image to width/height = aspect, sizes truncated as the peer's crop does."""
    h, w = image.shape[:2]
    if w / h > aspect:
        cw = int(h * aspect)
        x0 = (w - cw) // 2
        return image[:, x0:x0 + cw]
    ch = int(w / aspect)
    y0 = (h - ch) // 2
    return image[y0:y0 + ch]


def fit_frame(image: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """An HxWx3 uint8 frame cropped to the aspect of `size` (width, height) and resized to it, so nothing is
    stretched; frames already of that size are returned as they are."""
    w, h = size
    if image.shape[1] == w and image.shape[0] == h:
        return image
    cropped = crop_to_aspect(image, w / h)
    return np.asarray(Image.fromarray(np.ascontiguousarray(cropped)).resize((w, h), Image.BILINEAR))


def waypoint_deltas(positions: np.ndarray, yaws: np.ndarray, spacing: float, horizon: int = PEER_HORIZON
                    ) -> np.ndarray:
    """[N, horizon, 2]: for every frame t with `horizon` frames after it, the future waypoints in the robot frame
    at t divided by `spacing`, as deltas between consecutive waypoints (the first from the robot), which is what
    the peer normalises with action_stats."""
    positions, yaws = np.asarray(positions, float), np.asarray(yaws, float)
    n = len(positions) - horizon
    if n <= 0:
        return np.zeros((0, horizon, 2))
    # [n, horizon, 2]: the horizon frames after each start in its robot frame (geo.to_robot_frame's: x forward,
    # y left), for every start at once
    ahead = np.lib.stride_tricks.sliding_window_view(positions[1:], horizon, axis=0)[:n].transpose(0, 2, 1)
    d = ahead - positions[:n, None, :]
    c, s = np.cos(yaws[:n])[:, None], np.sin(yaws[:n])[:, None]
    rel = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1) / spacing
    return np.diff(rel, axis=1, prepend=np.zeros_like(rel[:, :1]))


def peer_action_stats(trajectories: Sequence[tuple[np.ndarray, np.ndarray]], spacing: float,
                      horizon: int = PEER_HORIZON) -> dict[str, list[float]]:
    """action_stats (per-axis min and max of `waypoint_deltas`) over (positions, yaws) pairs."""
    deltas = [waypoint_deltas(p, y, spacing, horizon).reshape(-1, 2) for p, y in trajectories]
    d = np.concatenate(deltas) if deltas else np.zeros((0, 2))
    if not len(d):
        raise ConfigError(f"no trajectory has more than {horizon} frames, so no action_stats can be computed")
    return {"min": [round(float(v), 4) for v in d.min(axis=0)], "max": [round(float(v), 4) for v in d.max(axis=0)]}


def normalise_deltas(deltas: np.ndarray, stats: dict) -> np.ndarray:
    """The peer's normalisation of waypoint deltas with action_stats: to [-1, 1] inside the bounds."""
    lo, hi = np.asarray(stats["min"], float), np.asarray(stats["max"], float)
    return (np.asarray(deltas, float) - lo) / (hi - lo) * 2.0 - 1.0


def peer_config_entry(dataset_name: str, spacing: float, action_stats: dict | None) -> str:
    """The text a user adds to the peer's train/vint_train/data/data_config.yaml for this dataset: its spacing, and
    the shared action_stats widened to cover it."""
    entry = yaml.safe_dump({dataset_name: {"metric_waypoint_spacing": round(float(spacing), 4)}}, sort_keys=False)
    intro = ("GNM/ViNT/NoMaD read metric_waypoint_spacing only from their own package's data_config.yaml "
             "(visualnav-transformer/train/vint_train/data/data_config.yaml), not from the dataset folder; add:\n")
    if action_stats is None:
        return intro + entry
    widened = {"min": [min(a, b) for a, b in zip(PEER_ACTION_STATS["min"], action_stats["min"])],
               "max": [max(a, b) for a, b in zip(PEER_ACTION_STATS["max"], action_stats["max"])]}
    stats = yaml.safe_dump({"action_stats": widened}, sort_keys=False, default_flow_style=None)
    return (f"{intro}{entry}and set its action_stats (shared by all datasets) to cover this one too "
            f"(this dataset alone: min {action_stats['min']}, max {action_stats['max']}):\n{stats}")
