"""GNM-style baseline: a MobileNet-like encoder over stacked context and goal images."""

from kiterunner.baselines.gnm.config import GNMConfig
from kiterunner.baselines.gnm.model import GNMModel

__all__ = ["GNMConfig", "GNMModel"]
