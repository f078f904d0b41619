"""The Global Planner on a robot: one orthophoto mapped once, then many candidate sets scored against it.

`GlobalMap` holds the traversability probability map of an orthophoto in the raster's CRS (so poses and goals
are given in that CRS, e.g. UTM from GPS) and scores candidates by the paper's Score = sum_i P_m P_w
(`score_candidates`). With `path_head=True` it also keeps the U-Net's decoder features on the model grid and
multiplies each candidate's map score by the trained path head's probability (the paper's "high-dimensional
features joined with trajectory coordinates through an MLP").
"""

from __future__ import annotations

import os
import warnings

import numpy as np
import torch
from affine import Affine

from kiterunner.errors import ConfigError, GeoTiffError
from kiterunner.geo import path_check_points, to_world_frame
from kiterunner.global_planner.config import ScoreConfig
from kiterunner.global_planner.inference import predict_array
from kiterunner.global_planner.model import TraversabilityUNet
from kiterunner.global_planner.raster import model_grid_shape, ortho_info, read_ortho, to_model_input
from kiterunner.global_planner.scoring import ProbabilityMap, sample_bilinear, score_candidates, waypoint_weights

# Features of the whole model grid are kept in memory for the path head: refuse maps that would not fit.
MAX_PATH_HEAD_PIXELS = 4096 * 4096


class GlobalMap:
    """The probability map of one orthophoto (and, optionally, the path head's features) for scoring."""

    def __init__(self, model: TraversabilityUNet, stats: dict, orthophoto: str | os.PathLike, *,
                 path_head: bool = False) -> None:
        info = ortho_info(orthophoto, model.config.resolution_m)
        rgb, valid, _ = read_ortho(orthophoto)
        if not valid.any():
            raise GeoTiffError(f"{orthophoto}: every pixel is no-data; there is nothing to plan on")
        self.crs = info.crs
        self.model = model
        probs = predict_array(model, stats, rgb, valid, info.resolution_m)
        self.probability_map = ProbabilityMap(probs, info.transform)
        self.bounds = _bounds(info.transform, info.rows, info.cols)
        self._features = None
        if path_head:
            shape = model_grid_shape(info.rows, info.cols, info.resolution_m, model.config.resolution_m)
            if shape[0] * shape[1] > MAX_PATH_HEAD_PIXELS:
                raise ConfigError(f"{orthophoto}: the path head keeps features of the whole map, and "
                                  f"{shape[1]}x{shape[0]} model pixels are too many; score with the map alone")
            x = to_model_input(rgb, valid, shape, stats["mean"], stats["std"])
            mult = 2 ** (model.config.levels - 1)
            pad = (0, (-shape[1]) % mult, 0, (-shape[0]) % mult)
            with torch.no_grad():
                logits, feats = model(torch.nn.functional.pad(x, pad))
            self._features, self._logits = feats, logits
            # Model pixels per raster pixel, to place waypoints on the model grid.
            self._model_scale = (shape[1] / info.cols, shape[0] / info.rows)

    @property
    def has_path_head(self) -> bool:
        return self._features is not None

    def covers(self, points: np.ndarray) -> np.ndarray:
        """bool [N]: which points (raster CRS) lie on the map."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        x0, y0, x1, y1 = self.bounds
        return (p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)

    def probability_at(self, points: np.ndarray) -> np.ndarray:
        """P_m at points [N,2] of the raster CRS (0 off the map)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        col, row = self.probability_map.world_to_pixel(p[:, 0], p[:, 1])
        return sample_bilinear(self.probability_map.probs, col, row)[0]

    def min_probability(self, candidates: np.ndarray, pose) -> np.ndarray:
        """[K] the lowest P_m along each robot-frame candidate [K,N,2] (its waypoints and the midpoints between them,
        from the robot on), for a robot at pose (x, y, yaw) in the raster CRS."""
        dense = path_check_points(candidates)
        world = _world(dense, pose)
        return self.probability_at(world.reshape(-1, 2)).reshape(dense.shape[:2]).min(axis=1)

    def score(self, candidates: np.ndarray, pose, goal, config: ScoreConfig | None = None, *,
              use_path_head: bool = False) -> np.ndarray:
        """Scores [K] of robot-frame candidates [K,N,2] for a robot at pose (x, y, yaw) going to goal (x, y), both in
        the raster CRS (goal_weight_scores scores without a map)."""
        cand = np.asarray(candidates, dtype=np.float64)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # waypoints off the map count as untraversable; the caller knows
            scores = score_candidates(self.probability_map, cand, pose, goal, config)
        if use_path_head:
            if not self.has_path_head:
                raise ConfigError("this map was made without the path head (GlobalMap(..., path_head=True))")
            scores = scores * self.path_probability(cand, pose)
        return scores

    @torch.no_grad()
    def path_probability(self, candidates: np.ndarray, pose) -> np.ndarray:
        """The path head's probability [K] that each robot-frame candidate [K,N,2] is drivable."""
        cand = np.asarray(candidates, dtype=np.float64)
        n = self.model.config.num_waypoints
        if cand.shape[1] != n:  # the head was trained on n waypoints: resample each candidate to n
            cand = _resample_waypoints(cand, n)
        world = _world(cand, pose)
        col, row = self.probability_map.world_to_pixel(world[..., 0], world[..., 1])
        px = np.stack([col * self._model_scale[0], row * self._model_scale[1]], axis=-1)
        logits = self.model.path_logits(self._features, self._logits, torch.from_numpy(px).float(),
                                        torch.from_numpy(cand).float(), torch.zeros(len(cand), dtype=torch.long))
        return torch.sigmoid(logits).numpy().astype(np.float64)


def _bounds(transform: Affine, rows: int, cols: int) -> tuple[float, float, float, float]:
    xs = [transform.c, transform.c + transform.a * cols]
    ys = [transform.f, transform.f + transform.e * rows]
    return min(xs), min(ys), max(xs), max(ys)


def goal_weight_scores(cand: np.ndarray, pose, goal, config: ScoreConfig) -> np.ndarray:
    """sum_i P_w of each robot-frame candidate [K,N,2]: the paper's score with P_m = 1, i.e. without a map (how the
    Local-Planner-only ablation chooses: the candidate that best heads for the goal)."""
    origin = np.array([float(pose[0]), float(pose[1])])
    return waypoint_weights(_world(cand, pose), origin, np.asarray(goal, float).reshape(2), config).sum(axis=1)


def _world(points: np.ndarray, pose) -> np.ndarray:
    """Robot-frame points [..., 2] of a robot at pose (x, y, yaw) in the world frame."""
    return to_world_frame(points, np.array([float(pose[0]), float(pose[1])]), float(pose[2]))


def _resample_waypoints(cand: np.ndarray, n: int) -> np.ndarray:
    k, m, _ = cand.shape
    src = np.linspace(0.0, 1.0, m)
    dst = np.linspace(0.0, 1.0, n)
    return np.stack([np.stack([np.interp(dst, src, cand[i, :, d]) for d in range(2)], axis=-1) for i in range(k)])
