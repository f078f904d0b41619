"""NoMaD-style baseline: a goal-masked diffusion policy on images only, with a temporal-distance head."""

from kiterunner.baselines.nomad.config import NoMaDConfig
from kiterunner.baselines.nomad.model import NoMaDModel

__all__ = ["NoMaDConfig", "NoMaDModel"]
