"""Scoring the Local Planner's candidate trajectories on a traversability probability map (pure numpy)."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from affine import Affine

from kiterunner.errors import ConfigError
from kiterunner.geo import GeoFrame
from kiterunner.global_planner.config import ScoreConfig


@dataclass
class ProbabilityMap:
    """Traversability probabilities [rows, cols] and the affine map from world metres (x east, y north) to their
    pixel grid's (col, row) (pixel centres at +0.5). From a GeoTIFF the world frame is the raster's CRS;
    `in_local_frame` re-expresses it in a park's local metres."""

    probs: np.ndarray
    transform: Affine

    def __post_init__(self) -> None:
        self.probs = np.ascontiguousarray(np.asarray(self.probs, dtype=np.float32))
        if self.probs.ndim != 2 or 0 in self.probs.shape:
            raise ConfigError(f"a probability map must be a non-empty 2-D array, got shape {self.probs.shape}")
        self._inv = ~self.transform

    def in_local_frame(self, frame: GeoFrame) -> ProbabilityMap:
        """The same map addressed in `frame`'s local metres (its CRS must be the raster's)."""
        e0, n0 = frame.origin_utm
        return ProbabilityMap(self.probs, _shifted(self.transform, e0, n0))

    def world_to_pixel(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = self._inv
        return i.a * x + i.b * y + i.c, i.d * x + i.e * y + i.f


def _shifted(transform: Affine, e0: float, n0: float) -> Affine:
    """The transform of the same raster in coordinates shifted by (-e0, -n0)."""
    t = transform
    return Affine(t.a, t.b, t.c - e0, t.d, t.e, t.f - n0)


def sample_bilinear(probs: np.ndarray, col: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(values, inside) of probs at continuous (col, row), pixel centres at +0.5; outside points give 0."""
    h, w = probs.shape
    x = col - 0.5
    y = row - 0.5
    inside = (col >= 0) & (col <= w) & (row >= 0) & (row <= h) & np.isfinite(col) & np.isfinite(row)
    x = np.clip(np.where(inside, x, 0.0), 0.0, w - 1.0)
    y = np.clip(np.where(inside, y, 0.0), 0.0, h - 1.0)
    x0 = np.minimum(x.astype(np.intp), max(w - 2, 0))
    y0 = np.minimum(y.astype(np.intp), max(h - 2, 0))
    x1 = np.minimum(x0 + 1, w - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    ax, ay = x - x0, y - y0
    top = probs[y0, x0] * (1 - ax) + probs[y0, x1] * ax
    bottom = probs[y1, x0] * (1 - ax) + probs[y1, x1] * ax
    return np.where(inside, top * (1 - ay) + bottom * ay, 0.0), inside


def waypoint_weights(waypoints: np.ndarray, position: np.ndarray, goal: np.ndarray,
                     config: ScoreConfig) -> np.ndarray:
    """P_w [K,N] of world-frame waypoints [K,N,2] for a robot at `position` heading to `goal` (see score_candidates)."""
    d0 = float(np.hypot(*(goal - position)))
    step_from = np.concatenate([np.broadcast_to(position, waypoints[:, :1].shape), waypoints[:, :-1]], axis=1)
    travelled = np.linalg.norm(waypoints - position, axis=-1)
    remaining = np.linalg.norm(goal - waypoints, axis=-1)
    detour = np.maximum(travelled + remaining - d0, 0.0)  # >= 0 by the triangle inequality
    p_dist = np.exp(-detour / config.detour_scale_m)
    move = waypoints - step_from
    to_goal = goal - step_from
    norm = np.linalg.norm(move, axis=-1) * np.linalg.norm(to_goal, axis=-1)
    cos = np.where(norm > 1e-9, (move * to_goal).sum(-1) / np.maximum(norm, 1e-12), 1.0)
    p_head = np.maximum(((1.0 + cos) / 2.0) ** config.heading_power, config.heading_floor)
    return p_dist * p_head


def score_candidates(prob_map: ProbabilityMap, candidates: np.ndarray, pose, goal,
                     config: ScoreConfig | None = None) -> np.ndarray:
    """The paper's Score(a_k) = sum_i P_m(x_i, y_i) P_w(x_i, y_i) for K candidates of N waypoints.

    candidates: [K,N,2] robot-frame waypoints (x forward, y left, metres); pose: (x, y, yaw) of the robot in the
    map's world frame (yaw counter-clockwise from east); goal: (x, y) in the same frame. Each waypoint is moved by
    the pose into the world, then into map pixels, and P_m is sampled bilinearly. With w_i the world waypoint,
    w_0 the robot's position, g the goal, and d(.,.) Euclidean distance:

        P_w(w_i) = exp(-(d(w_0, w_i) + d(w_i, g) - d(w_0, g)) / sigma_d) * max(((1 + cos theta_i) / 2)^kappa, floor)

    The first factor is the detour that passing through w_i adds to the straight route (1 on the line to the
    goal); theta_i is the angle between the step w_{i-1} -> w_i and the bearing from w_{i-1} to g (heading
    agreement). sigma_d = config.detour_scale_m, kappa = config.heading_power, floor = config.heading_floor.
    Waypoints off the map count as untraversable (P_m = 0) and raise a warning; returns float64 [K]."""
    config = config or ScoreConfig()
    cand = np.asarray(candidates, dtype=np.float64)
    if cand.ndim == 2 and cand.shape[-1] == 2:
        cand = cand[None]
    if cand.ndim != 3 or cand.shape[-1] != 2:
        raise ConfigError(f"candidates must have shape [K,N,2], got {np.shape(candidates)}")
    x, y, yaw = (float(v) for v in pose)
    g = np.asarray(goal, dtype=np.float64).reshape(2)
    c, s = math.cos(yaw), math.sin(yaw)
    wx = x + c * cand[..., 0] - s * cand[..., 1]
    wy = y + s * cand[..., 0] + c * cand[..., 1]
    col, row = prob_map.world_to_pixel(wx, wy)
    p_m, inside = sample_bilinear(prob_map.probs, col, row)
    if not inside.all():
        warnings.warn(f"{int((~inside).sum())} of {inside.size} candidate waypoints lie off the probability map; "
                      "they count as untraversable", stacklevel=2)
    p_w = waypoint_weights(np.stack([wx, wy], axis=-1), np.array([x, y]), g, config)
    return (p_m * p_w).sum(axis=1)
