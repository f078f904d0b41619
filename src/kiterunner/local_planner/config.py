"""Configuration of the Local Planner model (validated; stored as config.json beside the weights)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from kiterunner.errors import ConfigError, checked_config_dict

BETA_SCHEDULES = ("squaredcos_cap_v2", "linear", "scaled_linear")


def _check_positive_int(name: str, value: object) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ConfigError(f"LocalPlannerConfig.{name} must be a positive integer, got {value!r}")


@dataclass(frozen=True)
class LocalPlannerConfig:
    """Sizes and sampling settings of the diffusion Local Planner.

    Time is counted in dataset frames, recorded at `frame_rate_hz` (5 Hz in kiterunner's sim data): a policy must
    feed the planner frames at that rate whatever its control rate, so it is part of the checkpoint. The context is `context_size` past frames
    spaced `context_stride` frames apart plus the current one; the prediction is `horizon` waypoints spaced
    `waypoint_stride` frames apart; subgoals lie `min_goal_steps`..`max_goal_steps` frames ahead (NoMaD's 1..20).
    """

    image_size: int = 64
    context_size: int = 3
    context_stride: int = 2
    horizon: int = 8
    waypoint_stride: int = 2
    min_goal_steps: int = 1
    max_goal_steps: int = 20
    # Temporal-distance classes 0..max_distance frames (goals further away fall in the last class).
    max_distance: int = 20
    cnn_channels: tuple[int, ...] = (16, 32, 64, 128)
    encoding_dim: int = 128
    fusion_layers: int = 2
    fusion_heads: int = 4
    unet_dims: tuple[int, ...] = (32, 64, 128)
    unet_kernel_size: int = 5
    unet_groups: int = 8
    timestep_embedding_dim: int = 64
    diffusion_train_steps: int = 50
    beta_schedule: str = "squaredcos_cap_v2"
    goal_mask_prob: float = 0.5
    # Localisation features are divided by this many metres so that typical subgoal offsets are about 1.
    localisation_scale_m: float = 5.0
    # Rate of the training frames (the dataset's recording rate); context and waypoint strides count these frames.
    frame_rate_hz: float = 5.0

    def __post_init__(self) -> None:
        for name in ("context_size", "context_stride", "horizon", "waypoint_stride", "min_goal_steps",
                     "max_goal_steps", "max_distance", "encoding_dim", "fusion_layers", "fusion_heads",
                     "unet_kernel_size", "unet_groups", "timestep_embedding_dim", "diffusion_train_steps"):
            _check_positive_int(name, getattr(self, name))
        if not isinstance(self.image_size, int) or not 16 <= self.image_size <= 256:
            raise ConfigError(f"LocalPlannerConfig.image_size must be an integer within 16-256, got {self.image_size!r}")
        object.__setattr__(self, "cnn_channels", tuple(self.cnn_channels))
        object.__setattr__(self, "unet_dims", tuple(self.unet_dims))
        if not self.cnn_channels or any(not isinstance(c, int) or c < 1 for c in self.cnn_channels):
            raise ConfigError(f"LocalPlannerConfig.cnn_channels must be positive integers, got {self.cnn_channels}")
        if self.image_size // 2 ** len(self.cnn_channels) < 1:
            raise ConfigError(f"image_size {self.image_size} is too small for {len(self.cnn_channels)} stride-2 convolutions")
        if not self.unet_dims or any(not isinstance(c, int) or c < 1 for c in self.unet_dims):
            raise ConfigError(f"LocalPlannerConfig.unet_dims must be positive integers, got {self.unet_dims}")
        if any(c % self.unet_groups for c in self.unet_dims):
            raise ConfigError(f"every U-Net width {self.unet_dims} must be divisible by unet_groups={self.unet_groups}")
        if self.horizon % 2 ** (len(self.unet_dims) - 1):
            raise ConfigError(f"horizon {self.horizon} must be divisible by 2^{len(self.unet_dims) - 1} "
                              f"(the U-Net halves it {len(self.unet_dims) - 1} times)")
        if self.unet_kernel_size % 2 == 0:
            raise ConfigError(f"unet_kernel_size must be odd, got {self.unet_kernel_size}")
        if self.encoding_dim % self.fusion_heads:
            raise ConfigError(f"encoding_dim {self.encoding_dim} must be divisible by fusion_heads {self.fusion_heads}")
        if self.timestep_embedding_dim % 2:
            raise ConfigError("timestep_embedding_dim must be even")
        if self.min_goal_steps > self.max_goal_steps:
            raise ConfigError(f"min_goal_steps {self.min_goal_steps} exceeds max_goal_steps {self.max_goal_steps}")
        if self.beta_schedule not in BETA_SCHEDULES:
            raise ConfigError(f"beta_schedule must be one of {BETA_SCHEDULES}, got {self.beta_schedule!r}")
        if not 0.0 <= float(self.goal_mask_prob) <= 1.0:
            raise ConfigError(f"goal_mask_prob must be within [0, 1], got {self.goal_mask_prob}")
        if not (math.isfinite(self.localisation_scale_m) and self.localisation_scale_m > 0):
            raise ConfigError(f"localisation_scale_m must be positive, got {self.localisation_scale_m}")
        if not (isinstance(self.frame_rate_hz, (int, float)) and math.isfinite(self.frame_rate_hz)
                and 0.1 <= self.frame_rate_hz <= 100.0):
            raise ConfigError(f"LocalPlannerConfig.frame_rate_hz must be within 0.1-100 Hz, got {self.frame_rate_hz!r}")

    @property
    def frame_period_s(self) -> float:
        """Seconds between two of the planner's frames."""
        return 1.0 / self.frame_rate_hz

    @property
    def context_frames(self) -> int:
        """Frames the encoder sees: the past ones and the current one."""
        return self.context_size + 1

    def to_dict(self) -> dict:
        d = asdict(self)
        d["cnn_channels"] = list(self.cnn_channels)
        d["unet_dims"] = list(self.unet_dims)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "LocalPlannerConfig":
        checked_config_dict(cls, d, "a local planner config (from a checkpoint of another configuration?)")
        try:
            return cls(**d)
        except TypeError as exc:
            raise ConfigError(f"bad local planner config: {exc}") from None
