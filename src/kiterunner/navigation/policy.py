"""The one interface every navigation method implements, so that the evaluation harness (and a robot's driver
loop) treats KiteRunner, its ablations and the baselines alike.

A policy is told a `NavigationTask` (the instruction, the topological graph of an earlier exploration drive, the
UAV orthophoto GeoTIFF) at `reset`, then is asked for an `Action` on every control step from an `Observation`:
what the robot's own sensors give (camera frame, GPS fix, compass heading, time), never the simulator's ground
truth. The action is a waypoint in the robot frame (x forward, y left, metres) for the low-level controller to
pursue, optionally the short trajectory it came from, and `done` once the policy believes it has arrived.

`act_batch` lets the harness step many trials of one method in lockstep: a method whose planner is a network
overrides it to run one forward pass for all of them; the default asks each policy in turn.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from kiterunner.errors import ConfigError


@dataclass(frozen=True)
class NavigationTask:
    """What the robot is told before it starts: the instruction, the graph folder of an exploration of the area
    (node images + GPS) and the UAV orthophoto GeoTIFF of the area."""

    instruction: str
    graph_dir: Path
    orthophoto: Path

    def __post_init__(self) -> None:
        if not isinstance(self.instruction, str) or not self.instruction.strip():
            raise ConfigError("a navigation task needs a non-empty instruction")
        object.__setattr__(self, "graph_dir", Path(self.graph_dir))
        object.__setattr__(self, "orthophoto", Path(self.orthophoto))


@dataclass(frozen=True)
class Observation:
    """One reading of the robot's sensors. gps: [lat, lon, valid] (valid 0 during a dropout, lat/lon then
    meaningless); heading: compass yaw in radians, counter-clockwise from east on the map grid; time: seconds."""

    rgb: np.ndarray
    gps: np.ndarray
    heading: float
    time: float

    @classmethod
    def from_env(cls, obs: dict) -> "Observation":
        """From a `kiterunner/Park-v0` observation dict (its sensor readings only)."""
        return cls(rgb=np.asarray(obs["rgb"]), gps=np.asarray(obs["gps"], dtype=np.float64).reshape(3),
                   heading=float(np.asarray(obs["heading"]).reshape(-1)[0]),
                   time=float(np.asarray(obs["time"]).reshape(-1)[0]))

    @property
    def has_fix(self) -> bool:
        lat, lon, valid = (float(v) for v in self.gps)
        return valid > 0.5 and math.isfinite(lat) and math.isfinite(lon)


@dataclass
class Action:
    """A waypoint to pursue in the robot frame (x forward, y left, metres); `trajectory` [N, 2] is the plan it came
    from (robot frame at planning time) when there is one; `done` says the policy believes it has arrived.
    `info` carries diagnostics for pictures and logs (subgoal, candidates, scores, status messages)."""

    waypoint: tuple[float, float]
    done: bool = False
    trajectory: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def stop(cls, done: bool = False, **info: Any) -> "Action":
        return cls((0.0, 0.0), done=done, info=dict(info))


class NavigationPolicy(ABC):
    """Base class of every navigation method. Subclasses set `name` and implement reset/act."""

    name: str = "policy"

    @abstractmethod
    def reset(self, task: NavigationTask) -> None:
        """Start a new task (plans what can be planned before the first observation)."""

    @abstractmethod
    def act(self, observation: Observation) -> Action:
        """The action for this control step."""

    @classmethod
    def act_batch(cls, policies: Sequence["NavigationPolicy"], observations: Sequence[Observation]) -> list[Action]:
        """Actions of many policies of this class (trials in lockstep); override to batch their network calls."""
        if len(policies) != len(observations):
            raise ConfigError(f"{len(policies)} policies but {len(observations)} observations")
        return [p.act(o) for p, o in zip(policies, observations)]

    def status(self) -> list[str]:
        """Messages about what went wrong and how the policy coped (GPS lost, camera blind, replanned, ...)."""
        return []
