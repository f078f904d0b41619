"""Validated configurations of the Global Planner: the network and its labels/training, and candidate scoring."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from kiterunner.errors import ConfigError, checked_config_dict


def _positive(name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ConfigError(f"{name} must be a positive number, got {value!r}")


def _in_range(name: str, value: float, lo: float, hi: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
        raise ConfigError(f"{name} must be within {lo}-{hi}, got {value!r}")


@dataclass(frozen=True)
class GlobalPlannerConfig:
    """Everything that defines a Global Planner checkpoint: network shape, model resolution, labels and training."""

    # network
    resolution_m: float = 0.2  # ground size of a model pixel; inputs at another GSD are resampled to it
    in_channels: int = 4  # RGB + valid-data mask
    base_channels: int = 16
    levels: int = 4  # encoder stages; the input is downsampled 2**(levels-1) times
    num_waypoints: int = 8  # waypoints per candidate of the path head
    path_hidden: int = 64
    coord_scale_m: float = 4.0  # robot-frame waypoint coordinates are divided by this before the path head
    # labels from trajectory data (see the package docstring)
    positive_radius_m: float = 0.3  # disc under the robot footprint around every (densified) position
    negative_radius_m: float = 0.3  # disc around a bump's contact point: where the robot centre cannot be
    class_prior: float = 0.95  # pi: assumed traversable share of a map, for the non-negative PU risk of the map
    unlabelled_weight: float = 0.1  # path head: unlabelled candidates count as weak negatives
    waypoint_stride: int = 2  # frames between the path head's waypoints
    # focal loss, L = -lambda (1-p)^gamma log p (positives), -lambda p^gamma log(1-p) (negatives)
    focal_lambda: float = 3.0
    focal_gamma: float = 2.0
    path_loss_weight: float = 0.5
    # training
    crop_px: int = 128
    batch_size: int = 8
    learning_rate: float = 2e-3
    weight_decay: float = 1e-4
    steps: int = 1500
    on_path_crop_fraction: float = 0.6  # crops centred on a driven position
    on_contact_crop_fraction: float = 0.15  # crops centred on a bump contact (negatives are rare); the rest anywhere
    edge_margin_px: int = 64  # the other crops may reach this far past the map edge, so no-data borders are seen
    segments_per_crop: int = 8
    seed: int = 0
    # inference
    tile_px: int = 1024  # model pixels per tile
    tile_overlap_px: int = 64
    block_px: int = 4096  # input pixels per written block (bounds memory on huge GeoTIFFs)

    def __post_init__(self) -> None:
        for name in ("resolution_m", "coord_scale_m", "positive_radius_m", "negative_radius_m", "focal_lambda",
                     "learning_rate"):
            _positive(name, getattr(self, name))
        _in_range("focal_gamma", self.focal_gamma, 0.0, 10.0)
        _in_range("unlabelled_weight", self.unlabelled_weight, 0.0, 1.0)
        _in_range("class_prior", self.class_prior, 0.0, 0.999)
        _in_range("path_loss_weight", self.path_loss_weight, 0.0, 10.0)
        _in_range("weight_decay", self.weight_decay, 0.0, 1.0)
        _in_range("on_path_crop_fraction", self.on_path_crop_fraction, 0.0, 1.0)
        _in_range("on_contact_crop_fraction", self.on_contact_crop_fraction, 0.0, 1.0)
        if self.on_path_crop_fraction + self.on_contact_crop_fraction > 1.0:
            raise ConfigError("on_path_crop_fraction + on_contact_crop_fraction must not exceed 1")
        for name, lo, hi in (("in_channels", 4, 4), ("base_channels", 4, 128), ("levels", 2, 6),
                             ("num_waypoints", 1, 64), ("path_hidden", 4, 1024), ("waypoint_stride", 1, 50),
                             ("crop_px", 32, 2048), ("batch_size", 1, 256), ("steps", 1, 10_000_000),
                             ("segments_per_crop", 1, 256), ("edge_margin_px", 0, 4096), ("seed", 0, 2**31 - 1),
                             ("tile_px", 32, 4096),
                             ("tile_overlap_px", 0, 1024), ("block_px", 64, 65536)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
                raise ConfigError(f"{name} must be an integer within {lo}-{hi}, got {value!r}")
        mult = 2 ** (self.levels - 1)
        if self.crop_px % mult or self.tile_px % mult:
            raise ConfigError(f"crop_px and tile_px must be multiples of {mult} (2**(levels-1))")
        if 2 * self.tile_overlap_px >= self.tile_px:
            raise ConfigError(
                f"tile_overlap_px ({self.tile_overlap_px}) must be under half of tile_px ({self.tile_px})")

    # Fields that change the network's weights or their meaning; the rest may differ between runs of one checkpoint.
    ARCHITECTURE = ("resolution_m", "in_channels", "base_channels", "levels", "num_waypoints", "path_hidden",
                    "coord_scale_m")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GlobalPlannerConfig:
        return cls(**checked_config_dict(cls, d, "a Global Planner config"))


@dataclass(frozen=True)
class ScoreConfig:
    """Parameters of the waypoint weight P_w of `score_candidates` (its docstring gives the formula)."""

    detour_scale_m: float = 10.0  # sigma_d: the extra route length (via the waypoint) that costs a factor e
    heading_power: float = 1.0  # kappa: exponent of the heading agreement ((1 + cos theta) / 2)
    heading_floor: float = 0.05  # lower bound of the heading factor, so a sharp turn never zeroes a waypoint

    def __post_init__(self) -> None:
        _positive("detour_scale_m", self.detour_scale_m)
        _in_range("heading_power", self.heading_power, 0.0, 20.0)
        _in_range("heading_floor", self.heading_floor, 0.0, 1.0)
