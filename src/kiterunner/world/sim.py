"""The park simulation without rendering: robot kinematics, collisions, moving agents and sensors.

Collisions are checked at the end of each control period (discrete time). At the robot's top speed a step moves
0.12 m, less than the robot's diameter plus the thinnest footprint, so nothing is tunnelled through.
The robot is a disc of `RobotConfig.radius_m`; it collides with
- static footprints (exact circle-circle and circle-oriented-box tests), found through a uniform hash grid;
- pedestrians (discs) and vehicles (oriented boxes: half width = radius, half length along the heading) at the
  new time;
- ground it cannot enter (`terrain_blocked`, tested under the robot centre);
- the edge of the park square (the disc must stay inside).
A colliding step leaves the robot where it was, stopped. An agent walking into a standing robot also counts.

Agents walk and drive their loops blind by default (what the training drives were recorded with). With
`agents_yield` they stop, as people and drivers in a park do, while the robot stands in their way: within
`YIELD_GAP_M` ahead of their front and across their width plus the robot's; they go on once it is clear (their loop
runs late by the time they waited). A robot driving into a waiting agent still collides.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from kiterunner.world.park import Park
from kiterunner.world.robot import RobotConfig, RobotState, step_unicycle
from kiterunner.world.sensors import Compass, CompassConfig, GpsConfig, GpsFix, GpsSensor
from kiterunner.world.traversability import terrain_blocked as terrain_map

CELL_M = 4.0  # hash-grid cell size
# How far ahead of its front an agent stops for the robot: a pedestrian a step, a vehicle its braking distance at
# the park's speeds.
YIELD_GAP_M = {"pedestrian": 1.0, "vehicle": 2.5}
YIELD_SIDE_M = 0.2  # the lateral margin beyond the agent's and the robot's half widths


@dataclass(frozen=True)
class StepResult:
    collision: bool
    collided_with: str | None  # "static" | "pedestrian" | "vehicle" | "terrain" | "boundary"


class _Agent:
    """A flattened AgentRoute for fast pose queries (same result as AgentRoute.pose_at)."""

    __slots__ = ("kind", "vehicle", "xs", "ys", "dxs", "dys", "heads", "cum", "seglen", "total", "speed",
                 "phase", "start_phase", "radius", "half_length", "bbox", "n_seg")

    def __init__(self, route, robot_r: float) -> None:
        closed = np.vstack([route.points, route.points[:1]]).astype(float)
        d = np.diff(closed, axis=0)
        seg = np.linalg.norm(d, axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        self.kind = route.kind
        self.vehicle = route.kind == "vehicle"
        self.xs = closed[:, 0].tolist()
        self.ys = closed[:, 1].tolist()
        self.dxs = d[:, 0].tolist()
        self.dys = d[:, 1].tolist()
        self.heads = [math.atan2(dy, dx) for dx, dy in zip(self.dxs, self.dys)]
        self.cum = cum.tolist()
        self.seglen = seg.tolist()
        self.total = float(cum[-1])
        self.n_seg = len(seg)
        self.speed = float(route.speed)
        self.phase = self.start_phase = float(route.phase_m)  # phase falls behind while the agent waits
        self.radius = float(route.radius)
        self.half_length = float(route.half_length) if self.vehicle else 0.0
        # Anything further than this from the route's bounding box cannot touch the robot.
        m = math.hypot(self.radius, self.half_length) + robot_r
        self.bbox = (float(closed[:, 0].min()) - m, float(closed[:, 1].min()) - m,
                     float(closed[:, 0].max()) + m, float(closed[:, 1].max()) + m)

    def pose(self, t: float) -> tuple[float, float, float]:
        if self.total <= 0.0:
            return self.xs[0], self.ys[0], self.heads[0] if self.heads else 0.0
        s = (self.phase + self.speed * t) % self.total
        i = min(bisect_right(self.cum, s) - 1, self.n_seg - 1)
        seg = self.seglen[i]
        f = (s - self.cum[i]) / seg if seg > 0 else 0.0
        return self.xs[i] + f * self.dxs[i], self.ys[i] + f * self.dys[i], self.heads[i]


class ParkSim:
    def __init__(self, park: Park, *, robot: RobotConfig = RobotConfig(), gps: GpsConfig = GpsConfig(),
                 compass: CompassConfig = CompassConfig(), seed: int = 0,
                 terrain_blocked: np.ndarray | None = None, agents_yield: bool = False) -> None:
        self.park = park
        self.agents_yield = bool(agents_yield)
        self.robot = robot
        self.gps_config = gps
        self.compass_config = compass
        self.size = float(park.size_m)
        self._r = float(robot.radius_m)

        # --- terrain raster ---
        if terrain_blocked is None:
            terrain_blocked = terrain_map(park)
        terrain_blocked = np.asarray(terrain_blocked, dtype=bool)
        if terrain_blocked.shape != park.surface.shape:
            raise ValueError(f"terrain_blocked has shape {terrain_blocked.shape}, the park surface {park.surface.shape}")
        self.terrain_blocked = terrain_blocked
        self._any_blocked = bool(terrain_blocked.any())
        self._res = float(park.config.ground_resolution_m)
        self._rows, self._cols = terrain_blocked.shape

        # --- static footprints: packed arrays + hash grid ---
        circles, boxes = [], []
        for o in park.objects:
            for f in o.footprints:
                if f.shape == "circle":
                    circles.append((f.x, f.y, f.r))
                else:
                    boxes.append((f.x, f.y, f.hx, f.hy, math.cos(f.yaw), math.sin(f.yaw)))
        self.circles = np.array(circles, dtype=float).reshape(-1, 3)  # x, y, r
        self.boxes = np.array(boxes, dtype=float).reshape(-1, 6)  # x, y, hx, hy, cos yaw, sin yaw
        self._n = max(1, math.ceil(self.size / CELL_M))
        cells_c: list[list] = [[] for _ in range(self._n * self._n)]
        cells_b: list[list] = [[] for _ in range(self._n * self._n)]
        for (x, y, r) in circles:
            for k in self._cells_near(x, y, r + self._r):
                cells_c[k].append((x, y, (r + self._r) ** 2))
        for (x, y, hx, hy, c, s) in boxes:
            for k in self._cells_near(x, y, math.hypot(hx, hy) + self._r):
                cells_b[k].append((x, y, hx, hy, c, s))
        self._cells_c = [tuple(c) for c in cells_c]
        self._cells_b = [tuple(b) for b in cells_b]

        # --- moving agents ---
        self._agents = [_Agent(a, self._r) for a in park.agents]

        # --- sensors ---
        self._make_sensors(seed)

        self.state = RobotState(self.size / 2, self.size / 2, 0.0)
        self.time = 0.0
        self.collisions = 0
        self.odometer_m = 0.0
        self.steps = 0

    # --- set-up helpers ---

    def _cells_near(self, x: float, y: float, reach: float) -> list[int]:
        n = self._n
        i0 = max(0, int(math.floor((x - reach) / CELL_M)))
        i1 = min(n - 1, int(math.floor((x + reach) / CELL_M)))
        j0 = max(0, int(math.floor((y - reach) / CELL_M)))
        j1 = min(n - 1, int(math.floor((y + reach) / CELL_M)))
        out = []
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                # Keep only cells the reach disc actually overlaps.
                cx = min(max(x, i * CELL_M), (i + 1) * CELL_M)
                cy = min(max(y, j * CELL_M), (j + 1) * CELL_M)
                if (cx - x) ** 2 + (cy - y) ** 2 <= reach * reach:
                    out.append(j * n + i)
        return out

    def _make_sensors(self, seed: int) -> None:
        g, c = np.random.SeedSequence(int(seed)).spawn(2)
        self._gps = GpsSensor(self.park.frame, self.gps_config, np.random.default_rng(g))
        self._compass = Compass(self.compass_config, np.random.default_rng(c))

    # --- queries ---

    def collides(self, x: float, y: float, t: float) -> str | None:
        """What a robot centred at (x, y) at time t would collide with, or None."""
        r = self._r
        size = self.size
        if not (r <= x <= size - r and r <= y <= size - r):  # also catches nan
            return "boundary"
        if self._any_blocked:
            col = min(int(x / self._res), self._cols - 1)
            row = min(int((size - y) / self._res), self._rows - 1)
            if self.terrain_blocked[row, col]:
                return "terrain"
        n = self._n
        k = min(int(y / CELL_M), n - 1) * n + min(int(x / CELL_M), n - 1)
        for (cx, cy, rr2) in self._cells_c[k]:
            dx = x - cx
            dy = y - cy
            if dx * dx + dy * dy < rr2:
                return "static"
        r2 = r * r
        for (bx, by, hx, hy, c, s) in self._cells_b[k]:
            dx = x - bx
            dy = y - by
            qx = abs(c * dx + s * dy) - hx
            qy = abs(c * dy - s * dx) - hy
            qx = qx if qx > 0.0 else 0.0
            qy = qy if qy > 0.0 else 0.0
            if qx * qx + qy * qy < r2:
                return "static"
        for a in self._agents:
            b = a.bbox
            if x < b[0] or x > b[2] or y < b[1] or y > b[3]:
                continue
            ax, ay, h = a.pose(t)
            dx = x - ax
            dy = y - ay
            if a.vehicle:
                c, s = math.cos(h), math.sin(h)
                qx = abs(c * dx + s * dy) - a.half_length
                qy = abs(c * dy - s * dx) - a.radius
                qx = qx if qx > 0.0 else 0.0
                qy = qy if qy > 0.0 else 0.0
                if qx * qx + qy * qy < r2:
                    return "vehicle"
            elif dx * dx + dy * dy < (a.radius + r) ** 2:
                return "pedestrian"
        return None

    def agent_poses(self, t: float | None = None) -> np.ndarray:
        """[n_agents, 3] (x, y, heading) at time t (default: now)."""
        t = self.time if t is None else float(t)
        if not self._agents:
            return np.zeros((0, 3))
        return np.array([a.pose(t) for a in self._agents], dtype=float)

    @property
    def agent_kinds(self) -> list[str]:
        return [a.kind for a in self._agents]

    def agent_footprints(self) -> np.ndarray:
        """[n_agents, 2] (half width, half length along the heading) of each agent: a pedestrian is a disc of radius
        half width (half length 0), a vehicle a box."""
        return np.array([(a.radius, a.half_length) for a in self._agents], dtype=float).reshape(-1, 2)

    # --- episode ---

    def reset(self, x: float, y: float, yaw: float, t: float = 0.0, *, seed: int | None = None) -> None:
        """Place the robot (at rest) at (x, y, yaw) at time t; raises ValueError if that pose is in collision.
        `seed`, if given, re-seeds the sensors; either way they start a new episode (fresh biases)."""
        x, y, yaw, t = float(x), float(y), float(yaw), float(t)
        hit = self.collides(x, y, t)
        if hit is not None:
            raise ValueError(f"start pose ({x:.2f}, {y:.2f}) at t={t:.1f} s collides ({hit})")
        if seed is not None:
            self._make_sensors(seed)
        else:
            self._gps.reset()
            self._compass.reset()
        for a in self._agents:
            a.phase = a.start_phase
        self.state = RobotState(x, y, math.pi - ((math.pi - yaw) % (2 * math.pi)))
        self.time = t
        self.collisions = 0
        self.odometer_m = 0.0
        self.steps = 0

    def step(self, v_cmd: float, w_cmd: float) -> StepResult:
        """Advance one control period `robot.dt`."""
        dt = self.robot.dt
        s = self.state
        new = step_unicycle(s, v_cmd, w_cmd, self.robot, dt)
        t1 = self.time + dt
        if self.agents_yield:
            self._yield_to(s.x, s.y, t1, dt)
        hit = self.collides(new.x, new.y, t1)
        self.time = t1
        self.steps += 1
        if hit is not None:
            self.state = RobotState(s.x, s.y, s.yaw, 0.0, 0.0)
            self.collisions += 1
            return StepResult(True, hit)
        self.state = new
        self.odometer_m += abs(new.v) * dt  # arc length of this step
        return StepResult(False, None)

    def _yield_to(self, x: float, y: float, t1: float, dt: float) -> None:
        """Every agent that would have the robot (at x, y) in its way at t1 waits this step instead."""
        r = self._r
        for a in self._agents:
            gap = YIELD_GAP_M[a.kind] + a.half_length + r
            b = a.bbox
            if x < b[0] - gap or x > b[2] + gap or y < b[1] - gap or y > b[3] + gap:
                continue
            ax, ay, h = a.pose(t1)
            dx, dy = x - ax, y - ay
            c, s = math.cos(h), math.sin(h)
            along, across = c * dx + s * dy, abs(c * dy - s * dx)
            if 0.0 < along <= gap and across < a.radius + r + YIELD_SIDE_M:
                a.phase -= a.speed * dt  # stands where it was at the start of the step

    # --- sensors ---

    def gps(self) -> GpsFix:
        return self._gps.read(self.state.x, self.state.y, self.time)

    def heading(self) -> float:
        return self._compass.read(self.state.yaw)
