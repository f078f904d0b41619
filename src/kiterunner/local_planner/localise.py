"""Localisation along a route of image nodes with the temporal-distance head.

The robot's node is searched only within `window` nodes of the last one (as NoMaD does), and it moves with
hysteresis: a node replaces the current one only when its predicted distance is smaller by at least `margin`
frames, and only after that has held for `patience` consecutive calls (for the same node). A node whose
distance is close to the current one's therefore never flips the answer back and forth.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch

from kiterunner.errors import ConfigError
from kiterunner.local_planner.model import LocalPlanner, localisation_tensor, prepare_images


class Localiser:
    def __init__(self, model: LocalPlanner, node_images: Sequence[np.ndarray], *, window: int = 3,
                 margin: float = 1.0, patience: int = 1, start: int = 0) -> None:
        if len(node_images) == 0:
            raise ConfigError("a route needs at least one node image")
        if window < 1 or patience < 1 or margin < 0:
            raise ConfigError(f"window and patience must be >= 1 and margin >= 0, got {window}, {patience}, {margin}")
        if not 0 <= start < len(node_images):
            raise ConfigError(f"start node {start} is not on the route of {len(node_images)} nodes")
        self.model = model
        self.nodes = prepare_images(node_images, model.config.image_size)
        self.window, self.margin, self.patience = int(window), float(margin), int(patience)
        self.current = int(start)
        self._candidate: int | None = None
        self._count = 0
        self.last_distances: dict[int, float] = {}

    def update(self, context_images: Sequence[np.ndarray] | torch.Tensor,
               node_localisation: dict[int, Sequence[float] | None] | None = None) -> int:
        """Predict distances to the nodes around the current one from the latest context; return the node.

        context_images: the model's context frames (oldest first) as RGB arrays, or an already prepared tensor
        [C, 3, S, S]. node_localisation: optional (dx, dy, heading) of nodes relative to the robot (GPS/graph)."""
        cfg = self.model.config
        if isinstance(context_images, torch.Tensor):
            context = context_images
        else:
            if len(context_images) != cfg.context_frames:
                raise ConfigError(f"update needs {cfg.context_frames} context images, got {len(context_images)}")
            context = prepare_images(context_images, cfg.image_size)
        lo, hi = max(0, self.current - self.window), min(len(self.nodes), self.current + self.window + 1)
        ids = list(range(lo, hi))
        loc = localisation_tensor([(node_localisation or {}).get(i) for i in ids], cfg)
        dist = self.model.predict_distance(context[None], self.nodes[lo:hi], loc)
        self.last_distances = {i: float(d) for i, d in zip(ids, dist)}
        best = ids[int(torch.argmin(dist))]
        if best != self.current and self.last_distances[best] + self.margin <= self.last_distances[self.current]:
            self._count = self._count + 1 if best == self._candidate else 1
            self._candidate = best
            if self._count >= self.patience:
                self.current, self._candidate, self._count = best, None, 0
        else:
            self._candidate, self._count = None, 0
        return self.current
