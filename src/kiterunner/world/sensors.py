"""Noisy sensors of the simulated robot: a consumer-grade GPS receiver and a magnetic compass.

GPS error = slowly wandering bias (first-order Gauss-Markov process per axis, stationary std `bias_std_m`, time
constant `bias_tau_s`) + white noise (`noise_std_m`). Fixes drop out in bursts: a two-state continuous-time Markov
chain whose stationary dropout fraction is `dropout_rate` and whose mean burst length is `dropout_mean_s`.
Both processes are advanced exactly over the time elapsed since the previous read, so read rates do not matter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from kiterunner.errors import ConfigError
from kiterunner.geo import GeoFrame
from kiterunner.world.robot import wrap_angle


def _check_finite(cfg) -> None:
    for f in fields(cfg):
        v = getattr(cfg, f.name)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ConfigError(f"{type(cfg).__name__}.{f.name} must be a finite number, got {v!r}")


@dataclass(frozen=True)
class GpsConfig:
    noise_std_m: float = 0.8
    bias_std_m: float = 1.5
    bias_tau_s: float = 120.0
    dropout_rate: float = 0.05  # fraction of time without a fix
    dropout_mean_s: float = 2.0  # mean length of a dropout burst

    def __post_init__(self) -> None:
        _check_finite(self)
        if self.noise_std_m < 0 or self.bias_std_m < 0:
            raise ConfigError("GPS noise and bias std must be non-negative")
        if self.bias_tau_s <= 0:
            raise ConfigError(f"GPS bias time constant must be > 0, got {self.bias_tau_s}")
        if not 0.0 <= self.dropout_rate < 1.0:
            raise ConfigError(f"GPS dropout rate must be within [0, 1), got {self.dropout_rate}")
        if self.dropout_mean_s <= 0:
            raise ConfigError(f"GPS mean dropout length must be > 0, got {self.dropout_mean_s}")


@dataclass(frozen=True)
class GpsFix:
    lat: float
    lon: float
    valid: bool
    t: float


class GpsSensor:
    """GPS fixes (WGS84) of local positions in `frame`."""

    def __init__(self, frame: GeoFrame, config: GpsConfig, rng: np.random.Generator) -> None:
        self.frame = frame
        self.config = config
        self.rng = rng
        c = config
        self._mu = 1.0 / c.dropout_mean_s  # dropout -> valid rate
        self._lam = c.dropout_rate * self._mu / (1.0 - c.dropout_rate)  # valid -> dropout rate
        self.reset()

    def reset(self) -> None:
        """Start a new episode: a fresh bias and dropout state drawn from their stationary distributions."""
        c = self.config
        self.bias = self.rng.normal(0.0, c.bias_std_m, 2) if c.bias_std_m > 0 else np.zeros(2)
        self.in_dropout = bool(self.rng.random() < c.dropout_rate)
        self._last_t: float | None = None

    def _advance(self, dt: float) -> None:
        c = self.config
        if dt <= 0.0:
            return
        if c.bias_std_m > 0:
            a = math.exp(-dt / c.bias_tau_s)
            self.bias = a * self.bias + c.bias_std_m * math.sqrt(max(0.0, 1.0 - a * a)) * self.rng.normal(0.0, 1.0, 2)
        if c.dropout_rate > 0:
            p = c.dropout_rate
            decay = math.exp(-(self._lam + self._mu) * dt)
            p_drop = p + (1.0 - p) * decay if self.in_dropout else p * (1.0 - decay)
            self.in_dropout = bool(self.rng.random() < p_drop)

    def error(self) -> np.ndarray:
        """The current bias (metres, east/north), ground truth for diagnostics."""
        return self.bias.copy()

    def read(self, x: float, y: float, t: float) -> GpsFix:
        t = float(t)
        if self._last_t is not None:
            self._advance(t - self._last_t)
        self._last_t = t
        if self.in_dropout:
            return GpsFix(math.nan, math.nan, False, t)
        n = self.rng.normal(0.0, self.config.noise_std_m, 2) if self.config.noise_std_m > 0 else (0.0, 0.0)
        lat, lon = self.frame.local_to_wgs84(x + self.bias[0] + n[0], y + self.bias[1] + n[1])
        return GpsFix(float(lat), float(lon), True, t)


@dataclass(frozen=True)
class CompassConfig:
    noise_std_deg: float = 3.0
    bias_std_deg: float = 2.0

    def __post_init__(self) -> None:
        _check_finite(self)
        if self.noise_std_deg < 0 or self.bias_std_deg < 0:
            raise ConfigError("compass noise and bias std must be non-negative")


class Compass:
    """Heading (radians, same convention as the robot yaw) with a per-episode bias and white noise."""

    def __init__(self, config: CompassConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self.reset()

    def reset(self) -> None:
        b = self.config.bias_std_deg
        self.bias = math.radians(float(self.rng.normal(0.0, b))) if b > 0 else 0.0

    def read(self, yaw: float) -> float:
        s = self.config.noise_std_deg
        n = math.radians(float(self.rng.normal(0.0, s))) if s > 0 else 0.0
        return wrap_angle(float(yaw) + self.bias + n)
