"""A Gymnasium environment: a ground robot in a simulated park, seeing a first-person camera image, a noisy GPS
fix and a noisy compass heading, asked to reach a goal.

The observation holds only what the robot's own sensors give. `info` carries ground truth (pose, goal, distances,
collisions) for the evaluation harness and scripted experts; a policy under test must not read it.

GPS observation: [lat, lon, valid] (float64: float32 would round a latitude to ~0.5 m). Without a fix it is
[0, 0, 0], not nan, so that it stays inside the observation space.
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
from gymnasium import spaces
from PIL import Image, ImageDraw
from scipy import ndimage

from kiterunner.errors import ConfigError
from kiterunner.world.park import Park, ParkConfig
from kiterunner.world.robot import RobotConfig
from kiterunner.world.sensors import CompassConfig, GpsConfig
from kiterunner.world.sim import ParkSim, StepResult
from kiterunner.world.traversability import TraversabilityMap

ENV_ID = "kiterunner/Park-v0"
WAYPOINT_RANGE_M = 5.0
GOAL_DISTANCE_M = (30.0, 150.0)
RENDER_MAX_PX = 800
TRAIL_MAX = 20000


def pursue_waypoint(dx: float, dy: float, config: RobotConfig) -> tuple[float, float]:
    """Pure pursuit towards a point (dx forward, dy left) in the robot frame: the (v, w) command of the arc
    through that point, slowed so that the turn rate stays within limits and the robot stops at the point.
    A point behind the robot (more than 90 degrees off) is turned towards on the spot."""
    dx, dy = float(dx), float(dy)
    d2 = dx * dx + dy * dy
    if not math.isfinite(d2) or d2 < 0.05 ** 2:
        return 0.0, 0.0
    alpha = math.atan2(dy, dx)
    if abs(alpha) > math.pi / 2:
        return 0.0, math.copysign(config.max_turn_rate, alpha)
    d = math.sqrt(d2)
    kappa = 2.0 * dy / d2  # curvature of the arc tangent to the heading through the point
    # Braking distance: v^2 / (2 decel) <= d, with a margin.
    v = min(config.max_speed, math.sqrt(config.max_decel * d), d)
    if abs(kappa) * v > config.max_turn_rate:
        v = config.max_turn_rate / abs(kappa)
    return v, kappa * v


class ParkEnv(gymnasium.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, kind: str = "structured", seed: int = 0, *, park_config: ParkConfig | None = None,
                 size_m: float | None = None, image_size: tuple[int, int] = (96, 96),
                 action_mode: str = "velocity", max_steps: int = 3000, goal_radius_m: float = 1.5,
                 render_mode: str | None = None, robot: RobotConfig = RobotConfig(), gps: GpsConfig = GpsConfig(),
                 compass: CompassConfig = CompassConfig(), camera_hz: float | None = None,
                 park: Park | None = None, traversability: TraversabilityMap | None = None,
                 agents_yield: bool = False) -> None:
        from kiterunner.world.generate import generate_park
        from kiterunner.world.traversability import TraversabilityConfig, traversability_map

        if action_mode not in ("velocity", "waypoint"):
            raise ConfigError(f"action_mode must be 'velocity' or 'waypoint', got {action_mode!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        try:
            h, w = (int(v) for v in image_size)
        except (TypeError, ValueError):
            raise ConfigError(f"image_size must be (height, width), got {image_size!r}") from None
        if not (8 <= h <= 2048 and 8 <= w <= 2048):
            raise ConfigError(f"image size must be within 8-2048 px, got {image_size!r}")
        if int(max_steps) < 1:
            raise ConfigError(f"max_steps must be >= 1, got {max_steps}")
        if not goal_radius_m > 0:
            raise ConfigError(f"goal radius must be > 0, got {goal_radius_m}")
        if camera_hz is not None and not (isinstance(camera_hz, (int, float)) and 0 < camera_hz <= 1.0 / robot.dt):
            raise ConfigError(f"camera_hz must be within (0, {1.0 / robot.dt:g}] (the control rate), got {camera_hz!r}")
        if park is not None:
            park_config = park.config
        elif park_config is None:
            park_config = ParkConfig(kind=kind, seed=int(seed), **({} if size_m is None else {"size_m": float(size_m)}))
        self.park_config = park_config
        self.image_size = (h, w)
        self.action_mode = action_mode
        self.max_steps = int(max_steps)
        self.goal_radius_m = float(goal_radius_m)
        self.render_mode = render_mode
        self.robot = robot
        self._init_seed = int(seed)

        # A park and its ground truth may be shared by many environments (trials run side by side).
        self.park = park if park is not None else generate_park(park_config)
        # Where the robot centre may be placed (footprints inflated by the robot radius, the edge band, ...).
        self.traversability = traversability if traversability is not None else traversability_map(
            self.park, config=TraversabilityConfig(robot_radius_m=robot.radius_m))
        # The camera's frame rate: between its frames the observation repeats the last image (None: every step).
        self.camera_period_s = None if camera_hz is None else 1.0 / float(camera_hz)
        self._frame: np.ndarray | None = None
        self._frame_t = -math.inf
        self._labels, _ = ndimage.label(self.traversability.traversable)
        # agents_yield: pedestrians and vehicles wait while the robot is in their way (see world.sim).
        self.sim = ParkSim(self.park, robot=robot, gps=gps, compass=compass, seed=int(seed), agents_yield=agents_yield)

        self.observation_space = spaces.Dict({
            "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
            "gps": spaces.Box(np.array([-90.0, -180.0, 0.0]), np.array([90.0, 180.0, 1.0]), (3,), np.float64),
            "heading": spaces.Box(-np.pi, np.pi, (1,), np.float32),
            "time": spaces.Box(0.0, np.inf, (1,), np.float32),
        })
        if action_mode == "velocity":
            self.action_space = spaces.Box(np.array([-robot.max_reverse_speed, -robot.max_turn_rate], np.float32),
                                           np.array([robot.max_speed, robot.max_turn_rate], np.float32),
                                           (2,), np.float32)
        else:
            self.action_space = spaces.Box(-WAYPOINT_RANGE_M, WAYPOINT_RANGE_M, (2,), np.float32)

        self._renderer = None
        self._ortho: Image.Image | None = None
        self.goal: tuple[float, float] = (park_config.size_m / 2, park_config.size_m / 2)
        self._trail: list[tuple[float, float]] = []
        self._steps = 0
        self._dist = 0.0

    # --- episode set-up ---------------------------------------------------------------------------------------

    def _label_at(self, x: float, y: float) -> int:
        res = self.traversability.resolution_m
        rows, cols = self._labels.shape
        c = min(max(int(x / res), 0), cols - 1)
        r = min(max(int((self.park.size_m - y) / res), 0), rows - 1)
        return int(self._labels[r, c])

    def _placeable(self, x: float, y: float, t: float) -> bool:
        return bool(self.traversability.is_free(x, y)) and self.sim.collides(x, y, t) is None

    def _sample_start(self, rng: np.random.Generator, t: float) -> tuple[float, float]:
        size = self.park.size_m
        for _ in range(20000):
            x, y = (float(v) for v in rng.uniform(0.0, size, 2))
            if self._placeable(x, y, t):
                return x, y
        raise RuntimeError(f"no free start pose found in park {self.park_config}")

    def _sample_goal(self, rng: np.random.Generator, start: tuple[float, float]) -> tuple[float, float]:
        size = self.park.size_m
        lo, hi = GOAL_DISTANCE_M
        lo = min(lo, 0.5 * size)  # small test parks cannot fit 30-150 m everywhere
        label = self._label_at(*start)
        best, best_d = None, -1.0
        for _ in range(5000):
            d = float(rng.uniform(lo, hi))
            a = float(rng.uniform(-math.pi, math.pi))
            gx, gy = start[0] + d * math.cos(a), start[1] + d * math.sin(a)
            if not (0.0 < gx < size and 0.0 < gy < size):
                # Fall back on any point of the park, to keep the search finite in small parks.
                gx, gy = (float(v) for v in rng.uniform(0.0, size, 2))
                d = math.hypot(gx - start[0], gy - start[1])
            if not self.traversability.is_free(gx, gy) or self._label_at(gx, gy) != label:
                continue
            if lo <= d <= hi:
                return gx, gy
            if d > best_d and d <= hi:
                best, best_d = (gx, gy), d
        if best is None:
            raise RuntimeError(f"no reachable goal found from {start} in park {self.park_config}")
        return best

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if seed is None and self._np_random is None:
            seed = self._init_seed  # deterministic by default: the constructor seed
        super().reset(seed=seed)
        rng = self.np_random
        options = dict(options or {})
        t0 = float(options.get("time", 0.0))  # start time: where the pedestrians and vehicles are
        if not (math.isfinite(t0) and t0 >= 0):
            raise ConfigError(f"reset option 'time' must be a non-negative number, got {options.get('time')!r}")
        if options.get("start") is not None:
            sx, sy, syaw = (float(v) for v in options["start"])
        else:
            sx, sy = self._sample_start(rng, t0)
            syaw = float(rng.uniform(-math.pi, math.pi))
        if options.get("goal") is not None:
            gx, gy = (float(v) for v in options["goal"])
        else:
            gx, gy = self._sample_goal(rng, (sx, sy))
        self.sim.reset(sx, sy, syaw, t0, seed=int(rng.integers(2 ** 63 - 1)))
        self._frame, self._frame_t = None, -math.inf
        self.goal = (gx, gy)
        self._steps = 0
        self._trail = [(sx, sy)]
        self._dist = self._distance_to_goal()
        return self._observation(), self._info(None)

    # --- stepping ---------------------------------------------------------------------------------------------

    def _distance_to_goal(self) -> float:
        s = self.sim.state
        return math.hypot(self.goal[0] - s.x, self.goal[1] - s.y)

    def command(self, action) -> tuple[float, float]:
        """The (v, w) command an action gives."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,):
            raise ValueError(f"action must have 2 values, got shape {np.shape(action)}")
        if self.action_mode == "waypoint":
            a = np.clip(a, -WAYPOINT_RANGE_M, WAYPOINT_RANGE_M)
            return pursue_waypoint(a[0], a[1], self.robot)
        return float(a[0]), float(a[1])

    def step(self, action):
        v, w = self.command(action)
        res = self.sim.step(v, w)
        self._steps += 1
        s = self.sim.state
        if not res.collision:
            if len(self._trail) >= TRAIL_MAX:
                self._trail = self._trail[::2]
            self._trail.append((s.x, s.y))
        d = self._distance_to_goal()
        reward = (self._dist - d) - (1.0 if res.collision else 0.0)
        self._dist = d
        terminated = d <= self.goal_radius_m
        truncated = (not terminated) and self._steps >= self.max_steps
        return self._observation(), float(reward), bool(terminated), bool(truncated), self._info(res)

    def _observation(self) -> dict:
        fix = self.sim.gps()
        gps = np.array([fix.lat, fix.lon, 1.0] if fix.valid else [0.0, 0.0, 0.0], dtype=np.float64)
        return {
            "rgb": self._fpv(),
            "gps": gps,
            "heading": np.array([self.sim.heading()], dtype=np.float32),
            "time": np.array([self.sim.time], dtype=np.float32),
        }

    def teleport(self, x: float, y: float, yaw: float) -> None:
        """Put the robot at rest at (x, y, yaw) without touching time or sensors: what a person does in an
        intervention. Raises ValueError if that pose is in collision."""
        from kiterunner.world.robot import RobotState

        hit = self.sim.collides(float(x), float(y), self.sim.time)
        if hit is not None:
            raise ValueError(f"cannot put the robot at ({x:.2f}, {y:.2f}): it would collide ({hit})")
        self.sim.state = RobotState(float(x), float(y), float(yaw))
        if len(self._trail) >= TRAIL_MAX:
            self._trail = self._trail[::2]
        self._trail.append((float(x), float(y)))

    def _fpv(self) -> np.ndarray:
        if self.camera_period_s is not None:
            if self._frame is not None and self.sim.time - self._frame_t < self.camera_period_s - 1e-6:
                return self._frame
            self._frame_t = self.sim.time
            self._frame = self._render_fpv()
            return self._frame
        return self._render_fpv()

    def _render_fpv(self) -> np.ndarray:
        if self._renderer is None:
            from kiterunner.world.render import ParkRenderer

            h, w = self.image_size
            self._renderer = ParkRenderer(self.park, width=w, height=h, fovy_deg=self.robot.camera_fovy_deg)
        s = self.sim.state
        img = self._renderer.fpv(s.x, s.y, s.yaw, self.sim.time, camera_height=self.robot.camera_height_m,
                                 pitch_deg=self.robot.camera_pitch_deg,
                                 agent_poses=self.sim.agent_poses() if self.sim.agents_yield else None)
        return np.ascontiguousarray(img, dtype=np.uint8)

    def _info(self, res: StepResult | None) -> dict:
        s = self.sim.state
        return {
            "pose": (float(s.x), float(s.y), float(s.yaw)),
            "goal": (float(self.goal[0]), float(self.goal[1])),
            "collision": bool(res.collision) if res else False,
            "collided_with": res.collided_with if res else None,
            "collisions": int(self.sim.collisions),
            "distance_travelled": float(self.sim.odometer_m),
            "distance_to_goal": float(self._distance_to_goal()),
        }

    # --- debug view -------------------------------------------------------------------------------------------

    def _orthophoto(self) -> Image.Image:
        if self._ortho is None:
            from kiterunner.world.render import render_orthophoto

            size = self.park.size_m
            img = np.asarray(render_orthophoto(self.park, size / RENDER_MAX_PX), dtype=np.uint8)
            im = Image.fromarray(img[..., :3]).convert("RGB")
            if max(im.size) > RENDER_MAX_PX:
                k = RENDER_MAX_PX / max(im.size)
                im = im.resize((max(1, round(im.width * k)), max(1, round(im.height * k))), Image.BILINEAR)
            self._ortho = im
        return self._ortho

    def render(self) -> np.ndarray:
        """Top-down debug view: orthophoto, the robot's trail and pose, agents now, and the goal."""
        base = self._orthophoto()
        im = base.copy()
        draw = ImageDraw.Draw(im)
        size = self.park.size_m
        kx, ky = im.width / size, im.height / size

        def px(x, y):
            return (x * kx, (size - y) * ky)

        gx, gy = px(*self.goal)
        gr = max(4.0, self.goal_radius_m * kx)
        draw.ellipse([gx - gr, gy - gr, gx + gr, gy + gr], outline=(255, 215, 0), width=2)
        draw.line([gx - gr, gy, gx + gr, gy], fill=(255, 215, 0), width=1)
        draw.line([gx, gy - gr, gx, gy + gr], fill=(255, 215, 0), width=1)

        if len(self._trail) > 1:
            draw.line([px(x, y) for x, y in self._trail], fill=(255, 60, 200), width=2)

        for (ax, ay, h), kind, route in zip(self.sim.agent_poses(), self.sim.agent_kinds, self.park.agents):
            if kind == "vehicle":
                c, s = math.cos(h), math.sin(h)
                hl, hw = route.half_length, route.radius
                corners = [(ax + c * u - s * v, ay + s * u + c * v)
                           for u, v in ((hl, hw), (hl, -hw), (-hl, -hw), (-hl, hw))]
                draw.polygon([px(*p) for p in corners], fill=(230, 120, 30), outline=(0, 0, 0))
            else:
                cx, cy = px(ax, ay)
                r = max(2.5, route.radius * kx)
                draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=(40, 90, 255), outline=(0, 0, 0))

        st = self.sim.state
        L = max(1.6 * self.robot.radius_m, 7.0 / kx)  # at least 7 px long
        pts = [(st.x + L * math.cos(st.yaw), st.y + L * math.sin(st.yaw))]
        for da in (2.5, -2.5):
            pts.append((st.x + 0.7 * L * math.cos(st.yaw + da), st.y + 0.7 * L * math.sin(st.yaw + da)))
        draw.polygon([px(*p) for p in pts], fill=(230, 20, 20), outline=(255, 255, 255))
        return np.asarray(im, dtype=np.uint8)

    def close(self) -> None:
        if self._renderer is not None:
            try:
                self._renderer.close()
            finally:
                self._renderer = None
        super().close()


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="kiterunner.world.env:ParkEnv")
