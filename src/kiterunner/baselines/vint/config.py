"""ViNT-style baseline configuration (stored as config.json beside the weights)."""

from __future__ import annotations

from dataclasses import dataclass

from kiterunner.baselines.common import TokenConfig


@dataclass(frozen=True)
class ViNTConfig(TokenConfig):
    """ViNT (Shah et al. 2023): an EfficientNet tokeniser of each context frame and of the current frame stacked
    with the goal, a transformer over those tokens, MLPs for waypoints and temporal distance on its flattened
    output. Published: context 5, 5 waypoints, 85x64 images, EfficientNet-B0 tokens of 512, 4 layers x 4 heads
    (about 31 M parameters); here context 5 frames 1 apart, the Local Planner's 8 waypoints, 64x64 images, a
    4-stage MBConv tokeniser, tokens of `encoding_dim`, `transformer_layers` x `transformer_heads`."""

    context_size: int = 5
    context_stride: int = 1
