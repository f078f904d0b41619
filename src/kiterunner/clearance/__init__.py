"""The camera clearance model: which of the arcs ahead of the robot run into something, from the camera frame.

The Global Planner's map rates candidates well only where the robot knows where it is: its probability map tells
blocked arcs from free ones almost perfectly at the true pose and poorly at a consumer GPS fix 2 m off, which is all
the robot has while driving (benchmarks/clearance.py). `ClearanceNet` learns from the camera what the map says
at the recorded pose (labels: `clearance.labels`), so a policy can check its candidates against what is in front
of it whatever its GPS error. It is trained by `kiterunner clearance train` on a dataset's trajectories driven on
orthophotos; a real robot's log with its orthophoto trains it the same way.
"""

from pathlib import Path

from kiterunner.clearance.config import ClearanceConfig, ClearanceTrainConfig
from kiterunner.clearance.model import ClearanceNet, candidate_blocked

__all__ = ["ClearanceConfig", "ClearanceTrainConfig", "ClearanceNet", "candidate_blocked", "default_weights",
           "load_clearance"]


def default_weights() -> Path:
    """Folder of the shipped checkpoint."""
    from kiterunner.outputs import shipped_weights

    return shipped_weights("clearance")


def load_clearance(checkpoint: str | None = None) -> ClearanceNet:
    """The model (eval mode) of a checkpoint folder; the shipped one by default."""
    return ClearanceNet.from_pretrained(checkpoint or default_weights())
