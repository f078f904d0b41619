"""`ClearanceNet`: a small convolutional network rating the arcs ahead of the camera as blocked or free."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from torch import nn

from kiterunner.clearance.config import ClearanceConfig
from kiterunner.errors import CheckpointError
from kiterunner.local_planner.model import prepare_images

KIND = "kiterunner-clearance"


def _stage(c_in: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, 2, 1), nn.GroupNorm(8, c_out), nn.SiLU(),
                         nn.Conv2d(c_out, c_out, 3, 1, 1), nn.GroupNorm(8, c_out), nn.SiLU())


class ClearanceNet(nn.Module):
    """Frames [B, 3, S, S] in [0, 1] -> logits [B, A] that each arc of `config.arcs()` is blocked."""

    def __init__(self, config: ClearanceConfig | None = None) -> None:
        super().__init__()
        self.config = config or ClearanceConfig()
        chans = (3, *self.config.channels)
        self.encoder = nn.Sequential(*[_stage(a, b) for a, b in zip(chans[:-1], chans[1:])],
                                     nn.AdaptiveAvgPool2d(1), nn.Flatten())
        self.head = nn.Linear(chans[-1], self.config.arc_curvatures)
        self.arcs = self.config.arcs()

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(images))

    @torch.no_grad()
    def blocked_probability(self, frames: Sequence[np.ndarray]) -> np.ndarray:
        """[B, A] probability that each arc is blocked, for RGB uint8 camera frames (any size)."""
        x = prepare_images(frames, self.config.image_size)
        return torch.sigmoid(self(x)).numpy().astype(np.float64)

    def save_pretrained(self, directory: str | Path, dtype: torch.dtype = torch.float16) -> Path:
        """Write model.safetensors and config.json into `directory` (each atomically)."""
        from kiterunner.outputs import CONFIG_FILE, write_checkpoint

        tensors = {k: v.detach().to(dtype) for k, v in self.state_dict().items()}
        return write_checkpoint(directory, tensors, {"format": "pt", "kind": KIND},
                                {CONFIG_FILE: self.config.to_dict()})

    @classmethod
    def from_pretrained(cls, directory: str | Path) -> "ClearanceNet":
        """Load a checkpoint folder; refuse one with missing, corrupt or mismatched files."""
        from kiterunner.outputs import load_into, read_model_checkpoint

        what = "clearance checkpoint"
        config, _, tensors = read_model_checkpoint(directory, ClearanceConfig, (), KIND, what)
        return load_into(cls(config), tensors, f"{what} {directory}", CheckpointError)


def candidate_blocked(arc_probability: np.ndarray, arcs: np.ndarray, step_m: float, candidates: np.ndarray
                      ) -> np.ndarray:
    """[K] blocked probability of robot-frame candidates [K, N, 2]: that of the arc [A, M, 2] (waypoints `step_m`
    of arc length apart) nearest to each, by the mean distance of the candidate resampled at the same arc lengths."""
    cand = np.asarray(candidates, dtype=np.float64)
    pts = np.concatenate([np.zeros((len(cand), 1, 2)), cand], axis=1)
    seg = np.linalg.norm(np.diff(pts, axis=1), axis=-1)
    cum = np.concatenate([np.zeros((len(cand), 1)), np.cumsum(seg, axis=1)], axis=1)
    s = step_m * np.arange(1, arcs.shape[1] + 1)
    res = np.stack([np.stack([np.interp(s, cum[k], pts[k, :, d]) for d in range(2)], axis=-1)
                    for k in range(len(cand))])  # beyond its end a candidate stays at its last point
    dist = np.linalg.norm(res[:, None] - arcs[None], axis=-1).mean(axis=-1)  # [K, A]
    return np.asarray(arc_probability, dtype=np.float64)[np.argmin(dist, axis=1)]
