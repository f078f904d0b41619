"""GNM-style baseline configuration (stored as config.json beside the weights)."""

from __future__ import annotations

from dataclasses import dataclass

from kiterunner.baselines.common import BaselineConfig, check_positive_ints, check_widths


@dataclass(frozen=True)
class GNMConfig(BaselineConfig):
    """GNM (Shah et al. 2023): one MobileNetV2-style encoder over the context frames and the goal image stacked
    along the channels, MLPs regressing the waypoints and the temporal distance. Published: context 5, 5
    waypoints, 85x64 images, MobileNetV2 encoders (about 9 M parameters); here context 5 frames 1 apart, the
    Local Planner's 8 waypoints, 64x64 images and a narrower MobileNet (see `encoder_widths`)."""

    context_size: int = 5
    context_stride: int = 1
    encoder_widths: tuple[int, ...] = (16, 24, 32, 64, 96)
    expand: int = 4
    stem_stride: int = 2
    hidden_dim: int = 256

    def __post_init__(self) -> None:
        super().__post_init__()
        check_widths(self, "encoder_widths")
        check_positive_ints(self, ("expand", "stem_stride", "hidden_dim"))
