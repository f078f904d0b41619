"""The simulated world: procedurally generated parks, MuJoCo rendering, the robot, sensors, moving agents,
ground truth, and the Gymnasium environment `kiterunner/Park-v0`.

Only data collection and the evaluation harness import this package; policies act on observations and dataset
files alone.
"""

import kiterunner.world.gl  # noqa: F401  (selects the GL backend before mujoco is imported)
from kiterunner.world.env import ENV_ID, ParkEnv
from kiterunner.world.generate import generate_park
from kiterunner.world.park import Park, ParkConfig, ParkObject, Surface
from kiterunner.world.render import ParkRenderer, render_orthophoto, render_satellite
from kiterunner.world.traversability import TraversabilityMap, optimal_path, optimal_path_length, traversability_map

__all__ = [
    "ENV_ID", "ParkEnv", "generate_park", "Park", "ParkConfig", "ParkObject", "Surface", "ParkRenderer",
    "render_orthophoto", "render_satellite", "TraversabilityMap", "traversability_map", "optimal_path",
    "optimal_path_length",
]
