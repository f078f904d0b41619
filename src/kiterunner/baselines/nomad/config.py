"""NoMaD-style baseline configuration (stored as config.json beside the weights)."""

from __future__ import annotations

from dataclasses import dataclass

from kiterunner.baselines.common import TokenConfig, check_positive_ints, check_widths
from kiterunner.errors import ConfigError
from kiterunner.local_planner.config import BETA_SCHEDULES, LocalPlannerConfig


@dataclass(frozen=True)
class NoMaDConfig(TokenConfig):
    """NoMaD (Sridhar et al. 2024): ViNT-style tokens of the context frames and of current||goal, a transformer
    whose goal token is masked out (attention mask) with probability `goal_mask_prob` in training, so one model
    explores or goes to a goal; a FiLM-conditioned 1-D conv U-Net predicts the noise of the waypoint sequence
    (DDPM, `diffusion_train_steps` steps, squaredcos_cap_v2), a dense head the temporal distance. Images only: no
    localisation coordinates. Published: context 3, 8 waypoints, 96x96 images, EfficientNet-B0, tokens of 256,
    4 layers x 4 heads, U-Net 64/128/256, 10 diffusion steps (about 19 M parameters); here context 3 frames 2
    apart (the Local Planner's), 8 waypoints, 64x64 images, a 4-stage MBConv tokeniser, U-Net `unet_dims`."""

    context_size: int = 3
    context_stride: int = 2
    hidden_dim: int = 128
    goal_mask_prob: float = 0.5
    unet_dims: tuple[int, ...] = (32, 64, 128)
    unet_kernel_size: int = 5
    unet_groups: int = 8
    timestep_embedding_dim: int = 64
    diffusion_train_steps: int = 10
    beta_schedule: str = "squaredcos_cap_v2"
    distance_loss_weight: float = 0.1

    def __post_init__(self) -> None:
        super().__post_init__()
        check_widths(self, "unet_dims")
        check_positive_ints(self, ("diffusion_train_steps",))
        if not (isinstance(self.goal_mask_prob, (int, float)) and 0.0 <= self.goal_mask_prob <= 1.0):
            raise ConfigError(f"NoMaDConfig.goal_mask_prob must be within [0, 1], got {self.goal_mask_prob!r}")
        if self.beta_schedule not in BETA_SCHEDULES:
            raise ConfigError(f"NoMaDConfig.beta_schedule must be one of {BETA_SCHEDULES}, got {self.beta_schedule!r}")
        self.unet_config()  # the U-Net's own checks (widths by groups, horizon by its halvings, odd kernel)

    def unet_config(self) -> LocalPlannerConfig:
        """The noise predictor and its schedule are the Local Planner's kind (a conditional 1-D U-Net over the
        waypoint sequence, diffusers' DDPM): this config in the fields they read."""
        return LocalPlannerConfig(
            horizon=self.horizon, encoding_dim=self.encoding_dim, unet_dims=self.unet_dims,
            unet_kernel_size=self.unet_kernel_size, unet_groups=self.unet_groups,
            timestep_embedding_dim=self.timestep_embedding_dim, diffusion_train_steps=self.diffusion_train_steps,
            beta_schedule=self.beta_schedule, fusion_heads=self.transformer_heads)
