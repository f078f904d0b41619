"""Navigation metrics of the paper's field trials, on plain arrays: path length, path efficiency (PE), SPL, progress
along a reference route, and the rules that count interventions (IC).

The paper counts an intervention when "the robot deviated from the planned path" or could not recover without
manual assistance. In simulation the safety operator is replaced by `InterventionMonitor`, fed the ground-truth
pose once per control step against the task's ground-truth optimal route; a rule fires, in this order, when
- collision: the robot touched an obstacle during the step (each collision is one intervention, if enabled);
- off_route: the robot deviated from the way to the goal by more than `corridor_m`. With a `cost_to_go`
  (the ground-truth length of the shortest path that still visits the remaining landmarks in order, from the
  robot), deviation is how much the cost-to-go has grown above the least it has been: any sensible route, a graph's
  lanes as much as the any-angle optimum, keeps it low, while heading the wrong way or to the wrong landmark
  raises it. Without one, it is the distance to the reference route (the part near its progress, see
  `RouteProgress.update`);
- no_progress: progress (the reference length minus the least cost-to-go, or the progress along the reference
  route) has not grown by `progress_m` within `no_progress_s` seconds, i.e. it is stuck, circling or lost and would
  need to be carried on.
The operator then puts the robot back on the route `reset_ahead_m` past its progress, facing along the route (a
little further where that spot is occupied or leaves less than `reset_clearance_m` of free ground around the
robot), and no rule fires for `grace_s` seconds. After `max_interventions`
the trial counts as failed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from kiterunner.errors import ConfigError


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not math.isfinite(value):
        raise ConfigError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _points(name: str, points) -> np.ndarray:
    pts = np.asarray(points, dtype=float)
    if pts.size == 0:
        return pts.reshape(0, 2)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ConfigError(f"{name} must be an [N, 2] array of (x, y) points, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        raise ConfigError(f"{name} holds non-finite coordinates")
    return pts


def path_length(points) -> float:
    """Length in metres of the polyline through `points` ([N, 2]); 0 for fewer than two points."""
    pts = _points("points", points)
    if len(pts) < 2:
        return 0.0
    return float(np.hypot(*np.diff(pts, axis=0).T).sum())


def path_efficiency(driven_m: float, optimal_m: float) -> float:
    """PE = driven length / optimal length (1 is a perfect run; larger is a longer detour)."""
    driven, optimal = _finite("driven_m", driven_m), _finite("optimal_m", optimal_m)
    if optimal <= 0:
        raise ConfigError(f"optimal_m must be positive, got {optimal_m!r}")
    if driven < 0:
        raise ConfigError(f"driven_m must not be negative, got {driven_m!r}")
    return driven / optimal


def spl(success: bool, optimal_m: float, driven_m: float) -> float:
    """Success weighted by path length: success * optimal / max(driven, optimal)."""
    optimal, driven = _finite("optimal_m", optimal_m), _finite("driven_m", driven_m)
    if optimal <= 0:
        raise ConfigError(f"optimal_m must be positive, got {optimal_m!r}")
    return float(bool(success)) * optimal / max(driven, optimal)


class RouteProgress:
    """Arc-length progress of a robot along a reference polyline.

    `project` finds the closest point on the whole route; `update` searches only the stretch from `back_m` behind
    to `ahead_m` ahead of the progress so far, so a route that passes near itself (a loop, a U-turn) cannot make
    the progress jump to its later part, nor back to its earlier one."""

    def __init__(self, polyline, back_m: float = 10.0, ahead_m: float = 25.0) -> None:
        pts = _points("reference polyline", polyline)
        if len(pts) >= 2:  # repeated points make zero-length segments without a heading
            keep = np.r_[True, np.hypot(*np.diff(pts, axis=0).T) > 1e-9]
            pts = pts[keep]
        if len(pts) < 2:
            raise ConfigError("the reference polyline needs at least two distinct points")
        if _finite("back_m", back_m) < 0 or _finite("ahead_m", ahead_m) <= 0:
            raise ConfigError(f"back_m must be >= 0 and ahead_m > 0, got {back_m!r}, {ahead_m!r}")
        self.points = pts
        self._start = pts[:-1]
        self._vec = np.diff(pts, axis=0)
        self._seg_len = np.hypot(*self._vec.T)
        self._seg_s = np.r_[0.0, np.cumsum(self._seg_len)[:-1]]  # arc length at each segment's start
        self.length = float(self._seg_s[-1] + self._seg_len[-1])
        self.back_m, self.ahead_m = float(back_m), float(ahead_m)
        self._progress = 0.0

    def _closest(self, x: float, y: float, lo: float, hi: float) -> tuple[float, float]:
        """(s, d) of the closest route point with arc length in [lo, hi]."""
        t_lo = np.clip((lo - self._seg_s) / self._seg_len, 0.0, 1.0)
        t_hi = np.clip((hi - self._seg_s) / self._seg_len, 0.0, 1.0)
        rel = np.array([x, y]) - self._start
        t = np.clip((rel * self._vec).sum(axis=1) / self._seg_len ** 2, t_lo, t_hi)
        d = np.hypot(*(rel - t[:, None] * self._vec).T)
        d[(self._seg_s > hi) | (self._seg_s + self._seg_len < lo)] = np.inf  # segments wholly outside the window
        i = int(np.argmin(d))
        return float(self._seg_s[i] + t[i] * self._seg_len[i]), float(d[i])

    def project(self, x: float, y: float) -> tuple[float, float]:
        """(arc length s, distance d) of the point of the whole route closest to (x, y); no state changes."""
        return self._closest(x, y, 0.0, self.length)

    def update(self, x: float, y: float) -> tuple[float, float]:
        """(s, d) of the closest route point within the window around the progress so far; the progress becomes
        max(progress, s)."""
        s, d = self._closest(x, y, self._progress - self.back_m, self._progress + self.ahead_m)
        self._progress = max(self._progress, s)
        return s, d

    @property
    def progress(self) -> float:
        """The largest arc length reached so far (metres)."""
        return self._progress

    def reset(self, s: float) -> None:
        """Set the progress to arc length s (clipped to the route), e.g. where the robot was put back."""
        self._progress = float(np.clip(_finite("s", s), 0.0, self.length))

    def point_at(self, s: float) -> tuple[float, float, float]:
        """(x, y, heading) of the route at arc length s (clipped to the route); heading of the segment there,
        radians counter-clockwise from east."""
        s = float(np.clip(_finite("s", s), 0.0, self.length))
        i = int(np.clip(np.searchsorted(self._seg_s, s, side="right") - 1, 0, len(self._seg_s) - 1))
        t = (s - self._seg_s[i]) / self._seg_len[i]
        x, y = self._start[i] + t * self._vec[i]
        return float(x), float(y), float(math.atan2(self._vec[i, 1], self._vec[i, 0]))


def _check_number(name: str, value, lo: float, hi: float, *, low_open: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not (lo < value if low_open else lo <= value) or value > hi:
        bound = f"{'(' if low_open else '['}{lo}, {hi}]"
        raise ConfigError(f"{name} must be a number in {bound}, got {value!r}")


@dataclass(frozen=True)
class InterventionConfig:
    """When the simulated operator intervenes, and where it puts the robot back (see the module docstring)."""

    corridor_m: float = 10.0  # a deviation beyond this (added cost-to-go, or distance from the route) is off_route
    no_progress_s: float = 30.0  # no progress of progress_m along the route within this long is no_progress
    progress_m: float = 1.0
    collision: bool = True  # each collision is an intervention
    max_interventions: int = 25  # the trial is failed after this many
    reset_ahead_m: float = 2.0  # the robot is put back this far along the route past its progress
    grace_s: float = 3.0  # after an intervention no rule fires for this long
    # The operator sets the robot down with this much free ground around it (beyond the footprint the
    # traversability test already allows for), not touching the bush the optimal route grazes; a route point
    # without it is skipped like an occupied one (the nearest free point is taken when no point has it).
    reset_clearance_m: float = 0.5

    def __post_init__(self) -> None:
        _check_number("corridor_m", self.corridor_m, 0.0, 1000.0, low_open=True)
        _check_number("no_progress_s", self.no_progress_s, 0.0, 3600.0, low_open=True)
        _check_number("progress_m", self.progress_m, 0.0, 1000.0, low_open=True)
        _check_number("reset_ahead_m", self.reset_ahead_m, 0.0, 1000.0)
        _check_number("grace_s", self.grace_s, 0.0, 3600.0)
        _check_number("reset_clearance_m", self.reset_clearance_m, 0.0, 10.0)
        if not isinstance(self.collision, bool):
            raise ConfigError(f"collision must be true or false, got {self.collision!r}")
        if isinstance(self.max_interventions, bool) or not isinstance(self.max_interventions, int) \
                or not 1 <= self.max_interventions <= 100_000:
            raise ConfigError(f"max_interventions must be an integer within 1-100000, got {self.max_interventions!r}")


@dataclass(frozen=True)
class Intervention:
    """One intervention: when and where it fired, why, and the pose (x, y, yaw) the robot is to be put back at."""

    t: float
    kind: str  # "collision" | "off_route" | "no_progress"
    x: float
    y: float
    reset_pose: tuple[float, float, float]
    reset_s: float  # arc length of the reset pose along the route
    reset_free: bool  # False when no free spot was found within 20 m (the pose is then the first one tried)

    def event(self) -> dict:
        """The trial record's form: {"t", "kind", "x", "y"}."""
        return {"t": self.t, "kind": self.kind, "x": self.x, "y": self.y}


RESET_STEP_M = 0.5
RESET_SEARCH_M = 20.0


class InterventionMonitor:
    """Counts interventions of one trial; `step` is fed the ground-truth pose once per control step.

    `is_free(x, y)` says whether the robot may be placed at (x, y) (the runner's traversability test). When `step`
    returns an Intervention the runner must teleport the robot to its `reset_pose`; the monitor already assumes it
    (its progress is moved to the reset point and its no-progress timer restarts)."""

    def __init__(self, reference_polyline, config: InterventionConfig | None = None,
                 is_free: Callable[[float, float], bool] = lambda x, y: True,
                 cost_to_go: Callable[[float, float], float] | None = None) -> None:
        self.config = config or InterventionConfig()
        self.route = RouteProgress(reference_polyline)
        self._is_free = is_free
        self._cost_to_go = cost_to_go
        self._best_cost = math.inf
        self.interventions: list[Intervention] = []
        self._last_t: float | None = None
        self._anchor_t = 0.0  # when progress last grew by progress_m (or the timer restarted)
        self._anchor_s = 0.0
        self._grace_until = -math.inf

    def restart_deviation(self) -> None:
        """Measure deviation afresh from the next step (the task moved on to its next landmark, whose cost-to-go
        is not comparable with the last one's)."""
        self._best_cost = math.inf

    @property
    def count(self) -> int:
        return len(self.interventions)

    @property
    def exhausted(self) -> bool:
        """Whether the cap is reached: the trial is to be ended as failed."""
        return self.count >= self.config.max_interventions

    def step(self, t: float, x: float, y: float, collided: bool) -> Intervention | None:
        """Advance to time t (seconds, non-decreasing) at ground-truth position (x, y); `collided` is whether the
        robot touched an obstacle during this step. Returns the intervention that fires, if one does."""
        t, x, y = _finite("t", t), _finite("x", x), _finite("y", y)
        if self._last_t is None:
            self._anchor_t = t
        elif t < self._last_t:
            raise ConfigError(f"t must not decrease: {t} after {self._last_t}")
        self._last_t = t
        if self._cost_to_go is None:
            _, d = self.route.update(x, y)
        else:
            cost = float(self._cost_to_go(x, y))
            self._best_cost = min(self._best_cost, cost)
            d = cost - self._best_cost
            self.route.reset(max(self.route.progress, self.route.length - self._best_cost))
        if self.route.progress - self._anchor_s >= self.config.progress_m:
            self._anchor_t, self._anchor_s = t, self.route.progress
        if t < self._grace_until:
            return None
        cfg = self.config
        if cfg.collision and collided:
            kind = "collision"
        elif d > cfg.corridor_m:
            kind = "off_route"
        elif t - self._anchor_t >= cfg.no_progress_s:
            kind = "no_progress"
        else:
            return None
        (rx, ry, ryaw), rs, free = self._reset_point()
        event = Intervention(t=t, kind=kind, x=x, y=y, reset_pose=(rx, ry, ryaw), reset_s=rs, reset_free=free)
        self.interventions.append(event)
        self.route.reset(rs)
        if self._cost_to_go is not None:
            self._best_cost = min(self._best_cost, float(self._cost_to_go(rx, ry)))
        self._anchor_t, self._anchor_s = t, self.route.progress
        self._grace_until = t + cfg.grace_s
        return event

    def _reset_point(self) -> tuple[tuple[float, float, float], float, bool]:
        """The first clear route point (free, with `reset_clearance_m` of free ground around it) from progress +
        reset_ahead_m on, in 0.5 m steps up to 20 m further (never past the route's end); else, as near the route's
        end a pedestrian may stand on every point left, the nearest clear one behind it, up to 20 m back; failing
        those, the same search for a point that is merely free; the first candidate (not free) when there is none."""
        s0 = min(self.route.progress + self.config.reset_ahead_m, self.route.length)
        steps = range(1, int(RESET_SEARCH_M / RESET_STEP_M) + 1)
        ahead = [s0 + k * RESET_STEP_M for k in (0, *steps) if s0 + k * RESET_STEP_M <= self.route.length]
        behind = [s0 - k * RESET_STEP_M for k in steps if s0 - k * RESET_STEP_M >= 0.0]
        c = self.config.reset_clearance_m
        ring = [(c * math.cos(a), c * math.sin(a)) for a in np.linspace(0.0, 2 * math.pi, 8, endpoint=False)]
        for around in ([ring, []] if c > 0 else [[]]):
            for s in ahead + behind:
                pose = self.route.point_at(s)
                if self._is_free(pose[0], pose[1]) and all(self._is_free(pose[0] + dx, pose[1] + dy)
                                                           for dx, dy in around):
                    return pose, s, True
        return self.route.point_at(s0), s0, False
