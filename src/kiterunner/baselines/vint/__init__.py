"""ViNT-style baseline: EfficientNet-like tokens of each frame and of observation+goal, a transformer."""

from kiterunner.baselines.vint.config import ViNTConfig
from kiterunner.baselines.vint.model import ViNTModel

__all__ = ["ViNTConfig", "ViNTModel"]
