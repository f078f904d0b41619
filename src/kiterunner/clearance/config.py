"""Configuration of the camera clearance model and of its training (validated; config.json beside the weights)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from kiterunner.errors import ConfigError, checked_config_dict
from kiterunner.geo import arc_lattice


def _positive_int(owner: str, name: str, value: object) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ConfigError(f"{owner}.{name} must be a positive integer, got {value!r}")


def _positive(owner: str, name: str, value: object) -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0):
        raise ConfigError(f"{owner}.{name} must be a positive number, got {value!r}")


@dataclass(frozen=True)
class ClearanceConfig:
    """The model: one camera frame (`image_size` px a side) -> for each arc of a fixed lattice (`arc_curvatures`
    curvatures in [-max, max], `arc_waypoints` waypoints `arc_step_m` apart, i.e. the next ~2.7 m) the probability
    that driving it runs into something. An arc is labelled blocked where the Global Planner's map, at the frame's
    recorded pose, falls below `blocked_below` anywhere along it, or where it passes within `moving_margin_m` of a
    pedestrian or vehicle that the drive's side file records at that frame (kiterunner.data.moving)."""

    image_size: int = 64
    arc_curvatures: int = 13
    arc_max_curvature: float = 1.5  # 1/m
    arc_step_m: float = 0.34
    arc_waypoints: int = 8
    blocked_below: float = 0.3
    moving_margin_m: float = 0.3  # the robot's radius: an arc point nearer than this to an agent's footprint hits it
    channels: tuple[int, ...] = (16, 32, 64, 128)

    def __post_init__(self) -> None:
        owner = "ClearanceConfig"
        for name in ("arc_curvatures", "arc_waypoints"):
            _positive_int(owner, name, getattr(self, name))
        for name in ("arc_max_curvature", "arc_step_m", "moving_margin_m"):
            _positive(owner, name, getattr(self, name))
        if not isinstance(self.image_size, int) or not 16 <= self.image_size <= 256:
            raise ConfigError(f"{owner}.image_size must be an integer within 16-256, got {self.image_size!r}")
        if not (isinstance(self.blocked_below, (int, float)) and 0.0 < self.blocked_below < 1.0):
            raise ConfigError(f"{owner}.blocked_below must be within (0, 1), got {self.blocked_below!r}")
        object.__setattr__(self, "channels", tuple(self.channels))
        if not self.channels or any(not isinstance(c, int) or c < 8 or c % 8 for c in self.channels):
            raise ConfigError(f"{owner}.channels must be multiples of 8 (group norm), got {self.channels}")
        if self.image_size // 2 ** len(self.channels) < 1:
            raise ConfigError(f"image_size {self.image_size} is too small for {len(self.channels)} stride-2 stages")

    def arcs(self) -> np.ndarray:
        """[A, N, 2] the robot-frame arcs the model rates, right-most (most negative curvature) first."""
        return arc_lattice(self.arc_curvatures, self.arc_max_curvature, self.arc_step_m, self.arc_waypoints)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ClearanceConfig":
        checked_config_dict(cls, d, "a clearance config (from a checkpoint of another configuration?)")
        try:
            return cls(**d)
        except TypeError as exc:
            raise ConfigError(f"bad clearance config: {exc}") from None


@dataclass(frozen=True)
class ClearanceTrainConfig:
    """Training: every `frame_every`-th frame of each trajectory, `val_fraction` of the orthophotos (whole parks)
    held out for the reported figures, AdamW with a one-cycle schedule; mirrored frames (with the arcs' order
    reversed: the lattice is symmetric) as augmentation."""

    frame_every: int = 8
    epochs: int = 4
    batch_size: int = 128
    lr: float = 2e-3
    weight_decay: float = 1e-4
    val_fraction: float = 0.2
    seed: int = 0

    def __post_init__(self) -> None:
        owner = "ClearanceTrainConfig"
        for name in ("frame_every", "epochs", "batch_size"):
            _positive_int(owner, name, getattr(self, name))
        _positive(owner, "lr", self.lr)
        if not (isinstance(self.weight_decay, (int, float)) and self.weight_decay >= 0):
            raise ConfigError(f"{owner}.weight_decay must be >= 0, got {self.weight_decay!r}")
        if not (isinstance(self.val_fraction, (int, float)) and 0.0 <= self.val_fraction < 1.0):
            raise ConfigError(f"{owner}.val_fraction must be within [0, 1), got {self.val_fraction!r}")
        if not isinstance(self.seed, int):
            raise ConfigError(f"{owner}.seed must be an integer, got {self.seed!r}")
