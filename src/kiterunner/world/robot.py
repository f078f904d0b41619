"""A small outdoor wheeled robot: its limits, its state and unicycle kinematics.

Frames: the park-local frame (x east, y north); yaw is counter-clockwise from east, in radians, wrapped to (-pi, pi].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from kiterunner.errors import ConfigError

TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    return math.pi - ((math.pi - a) % TWO_PI)


@dataclass(frozen=True)
class RobotConfig:
    """Limits of the robot; speeds in m/s, turn rates in rad/s, accelerations per second."""

    radius_m: float = 0.3
    max_speed: float = 1.2
    max_reverse_speed: float = 0.4
    max_turn_rate: float = 1.5
    max_accel: float = 1.0
    max_decel: float = 2.0
    max_turn_accel: float = 4.0
    camera_height_m: float = 0.55
    camera_fovy_deg: float = 70.0
    camera_pitch_deg: float = -6.0
    dt: float = 0.1  # control period, seconds

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ConfigError(f"robot {f.name} must be a finite number, got {v!r}")
        if not 0.05 <= self.radius_m <= 2.0:
            raise ConfigError(f"robot radius must be within 0.05-2 m, got {self.radius_m}")
        if not 0.0 < self.max_speed <= 10.0:
            raise ConfigError(f"robot max_speed must be within (0, 10] m/s, got {self.max_speed}")
        if not 0.0 <= self.max_reverse_speed <= self.max_speed:
            raise ConfigError(f"robot max_reverse_speed must be within [0, max_speed], got {self.max_reverse_speed}")
        if not 0.0 < self.max_turn_rate <= 10.0:
            raise ConfigError(f"robot max_turn_rate must be within (0, 10] rad/s, got {self.max_turn_rate}")
        for name in ("max_accel", "max_decel", "max_turn_accel"):
            if not 0.0 < getattr(self, name) <= 100.0:
                raise ConfigError(f"robot {name} must be within (0, 100], got {getattr(self, name)}")
        if not 0.05 <= self.camera_height_m <= 3.0:
            raise ConfigError(f"camera height must be within 0.05-3 m, got {self.camera_height_m}")
        if not 10.0 <= self.camera_fovy_deg <= 150.0:
            raise ConfigError(f"camera fovy must be within 10-150 degrees, got {self.camera_fovy_deg}")
        if not -60.0 <= self.camera_pitch_deg <= 60.0:
            raise ConfigError(f"camera pitch must be within -60..60 degrees, got {self.camera_pitch_deg}")
        if not 0.001 <= self.dt <= 1.0:
            raise ConfigError(f"control period dt must be within 0.001-1 s, got {self.dt}")


@dataclass
class RobotState:
    x: float
    y: float
    yaw: float
    v: float = 0.0  # forward speed, m/s
    w: float = 0.0  # turn rate, rad/s


def _approach(cur: float, target: float, step: float) -> float:
    if target > cur:
        return min(target, cur + step)
    return max(target, cur - step)


def _rate_limit_speed(v: float, v_cmd: float, accel: float, decel: float, dt: float) -> float:
    """Move v towards v_cmd: speeding up (|v| grows) at most `accel`, slowing down at most `decel`.
    Through zero, the robot first brakes to a stop, then accelerates with the time left."""
    if v * v_cmd >= 0.0:  # same direction, or one of them is zero
        return _approach(v, v_cmd, (accel if abs(v_cmd) >= abs(v) else decel) * dt)
    # Reversing direction: brake to zero, then speed up the other way.
    t_stop = abs(v) / decel
    if t_stop >= dt:
        return _approach(v, 0.0, decel * dt)
    return _approach(0.0, v_cmd, accel * (dt - t_stop))


def step_unicycle(state: RobotState, v_cmd: float, w_cmd: float, config: RobotConfig,
                  dt: float | None = None) -> RobotState:
    """One control period: clamp the command to the limits, rate-limit v and w by the accelerations, then
    integrate exactly along the arc of constant (v, w) over dt. Returns a new state; `state` is unchanged."""
    dt = config.dt if dt is None else float(dt)
    v_cmd = float(v_cmd)
    w_cmd = float(w_cmd)
    if not (math.isfinite(v_cmd) and math.isfinite(w_cmd)):
        v_cmd, w_cmd = 0.0, 0.0
    v_cmd = min(max(v_cmd, -config.max_reverse_speed), config.max_speed)
    w_cmd = min(max(w_cmd, -config.max_turn_rate), config.max_turn_rate)
    v = _rate_limit_speed(state.v, v_cmd, config.max_accel, config.max_decel, dt)
    w = _approach(state.w, w_cmd, config.max_turn_accel * dt)
    yaw0 = state.yaw
    dth = w * dt
    if abs(dth) < 1e-9:
        # Straight line (second-order term keeps it smooth as w -> 0).
        mid = yaw0 + 0.5 * dth
        x = state.x + v * dt * math.cos(mid)
        y = state.y + v * dt * math.sin(mid)
    else:
        rad = v / w
        yaw1 = yaw0 + dth
        x = state.x + rad * (math.sin(yaw1) - math.sin(yaw0))
        y = state.y - rad * (math.cos(yaw1) - math.cos(yaw0))
    return RobotState(x, y, wrap_angle(yaw0 + dth), v, w)
