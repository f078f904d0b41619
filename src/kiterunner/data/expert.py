"""A scripted expert that drives a simulated robot between random start and goal pairs and records the drive.

It follows a near-optimal path (the ground-truth planner, weighted to prefer paths and trails and to keep clear of
obstacles) with a pure-pursuit controller, plus what makes human or teleoperated data realistic: speed and steering
noise, detours around pedestrians and vehicles, and occasional bumps into obstacles followed by a recovery
(backing off and replanning). Bumps are recorded as `collision` events, the robot's bumper contacts, and terrain
refusals (ditch edges, water) as `blocked` events: the negatives that the Global Planner learns from.

This module drives the simulator and so belongs to data collection, not to any policy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kiterunner.data.visualnav import Trajectory
from kiterunner.errors import ConfigError
from kiterunner.world.park import Park
from kiterunner.world.render import ParkRenderer
from kiterunner.world.robot import RobotConfig
from kiterunner.world.sim import ParkSim
from kiterunner.world.traversability import NoPathError, TraversabilityMap


@dataclass(frozen=True)
class ExpertConfig:
    record_hz: float = 5.0  # the recording period must be a whole number of control periods
    cruise_speed: float = 1.0
    speed_jitter: float = 0.15  # per-trajectory relative spread of the cruise speed
    lookahead_m: float = 1.6
    steer_noise: float = 0.25  # rad/s, Ornstein-Uhlenbeck steering disturbance
    min_distance_m: float = 25.0
    max_distance_m: float = 110.0
    bump_probability: float = 0.5  # chance per trajectory of one deliberate bump into a nearby obstacle
    max_duration_s: float = 360.0
    goal_radius_m: float = 1.0
    avoid_distance_m: float = 4.0

    def __post_init__(self) -> None:
        if self.record_hz <= 0 or self.cruise_speed <= 0 or self.lookahead_m <= 0:
            raise ConfigError("record_hz, cruise_speed and lookahead_m must be positive")
        if not 0 < self.min_distance_m < self.max_distance_m:
            raise ConfigError("need 0 < min_distance_m < max_distance_m")
        if not 0.0 <= self.bump_probability <= 1.0:
            raise ConfigError("bump_probability must be within 0-1")


def sample_start_goal(tmap: TraversabilityMap, rng: np.random.Generator, min_d: float, max_d: float,
                      tries: int = 500) -> tuple[np.ndarray, np.ndarray]:
    """A random free start and goal between min_d and max_d apart (straight-line)."""
    W = tmap.frame.width_m
    for _ in range(tries):
        s = rng.uniform(2, W - 2, 2)
        if not tmap.is_free(*s):
            continue
        ang, d = rng.uniform(-math.pi, math.pi), rng.uniform(min_d, max_d)
        g = s + d * np.array([math.cos(ang), math.sin(ang)])
        if 2 < g[0] < W - 2 and 2 < g[1] < W - 2 and tmap.is_free(*g):
            return s, g
    raise RuntimeError("could not sample a free start and goal")


def _lookahead_point(path: np.ndarray, pos: np.ndarray, progress: int, lookahead: float) -> tuple[np.ndarray, int]:
    """The first path point at least `lookahead` ahead of the closest point (searched forward from progress)."""
    window = path[progress:progress + 60]
    i = progress + int(np.argmin(np.linalg.norm(window - pos, axis=1)))
    j = i
    while j < len(path) - 1 and np.linalg.norm(path[j] - pos) < lookahead:
        j += 1
    return path[j], i


def _densify(points: np.ndarray, step: float = 0.25) -> np.ndarray:
    out = [points[0]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(np.linalg.norm(b - a) / step))
        out.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    return np.array(out)


class ScriptedExpert:
    """Drives one park. Reuse it for many trajectories of the same park (renderer and maps are built once)."""

    def __init__(self, park: Park, tmap: TraversabilityMap, renderer: ParkRenderer, *,
                 config: ExpertConfig = ExpertConfig(), robot: RobotConfig = RobotConfig(),
                 terrain_blocked: np.ndarray | None = None) -> None:
        self.park, self.tmap, self.renderer = park, tmap, renderer
        self.config, self.robot = config, robot
        self.terrain_blocked = terrain_blocked
        ratio = 1.0 / (config.record_hz * robot.dt)
        if abs(ratio - round(ratio)) > 1e-6:
            raise ConfigError(f"record_hz {config.record_hz} is not a whole fraction of the control rate "
                              f"{1 / robot.dt:g} Hz")
        self._record_every = int(round(ratio))

    def drive(self, name: str, seed: int, start=None, goal=None) -> Trajectory | None:
        """One recorded drive, or None when no path joins the sampled start and goal."""
        cfg, rob = self.config, self.robot
        rng = np.random.default_rng(seed)
        if start is None or goal is None:
            start, goal = sample_start_goal(self.tmap, rng, cfg.min_distance_m, cfg.max_distance_m)
        start, goal = np.asarray(start, float), np.asarray(goal, float)
        try:
            path = _densify(self.tmap.optimal_path(start, goal, weighted=True).points)
        except (NoPathError, ValueError):
            return None
        sim = ParkSim(self.park, robot=rob, seed=seed, terrain_blocked=self.terrain_blocked)
        # Start at a random time so moving agents are anywhere on their routes.
        t0 = float(rng.uniform(0, 600))
        yaw0 = math.atan2(*(path[min(4, len(path) - 1)] - path[0])[::-1]) + rng.normal(0, 0.3)
        try:
            sim.reset(start[0], start[1], yaw0, t=t0)
        except ValueError:
            return None
        speed = cfg.cruise_speed * float(np.clip(1 + rng.normal(0, cfg.speed_jitter), 0.6, 1.3))
        bump_at = float(rng.uniform(0.2, 0.8)) if rng.random() < cfg.bump_probability else None
        rec: dict[str, list] = {"pos": [], "yaw": [], "img": [], "t": [], "gps": [], "heading": []}
        events: list[dict] = []
        steer_dist, progress, bump_target, backing, last_progress_t = 0.0, 0, None, 0, sim.time
        best_remaining = float(np.linalg.norm(goal - start))
        step = 0
        while sim.time - t0 < cfg.max_duration_s:
            s = sim.state
            pos = np.array([s.x, s.y])
            if step % self._record_every == 0:
                fix = sim.gps()
                rec["pos"].append(pos.copy())
                rec["yaw"].append(s.yaw)
                rec["img"].append(self.renderer.fpv(s.x, s.y, s.yaw, t=sim.time, camera_height=rob.camera_height_m,
                                                    pitch_deg=rob.camera_pitch_deg))
                rec["t"].append(sim.time - t0)
                rec["gps"].append([fix.lat, fix.lon, int(fix.valid)])
                rec["heading"].append(sim.heading())
            step += 1
            if np.linalg.norm(goal - pos) < cfg.goal_radius_m:
                break
            frac_done = progress / max(len(path) - 1, 1)
            if backing > 0:  # recovering from a bump: reverse, slightly turning
                v, w = -0.3, 0.6 * (1 if rng.random() < 0.5 else -1) if backing == 12 else sim.state.w
                backing -= 1
                if backing == 0:
                    try:
                        path = _densify(self.tmap.optimal_path(pos, goal, weighted=True).points)
                        progress = 0
                    except (NoPathError, ValueError):
                        break
            elif bump_at is not None and frac_done >= bump_at and bump_target is None:
                bump_target = self._nearby_obstacle(pos)
                bump_at = None
                v, w = 0.0, 0.0
            elif bump_target is not None:
                v, w = self._pursue(s, bump_target, 0.6)
            else:
                target, progress = _lookahead_point(path, pos, progress, cfg.lookahead_m)
                target = self._avoid_agents(sim, s, target)
                v, w = self._pursue(s, target, speed)
                steer_dist += -steer_dist * 0.2 + rng.normal(0, cfg.steer_noise) * 0.45
                w += steer_dist
                v *= float(np.clip(1 + rng.normal(0, 0.05), 0.8, 1.2))
                if self._agent_ahead(sim, s, 1.6):
                    v = 0.0  # someone right in front: wait
            result = sim.step(v, w)
            if result.collision and v != 0:
                kind = "blocked" if result.collided_with == "terrain" else "collision"
                if result.collided_with in ("static", "terrain", "boundary"):
                    c = 1.0 if v > 0 else -1.0
                    events.append({"type": kind, "t": sim.time - t0, "x": s.x, "y": s.y, "yaw": s.yaw,
                                   "contact_x": s.x + c * (rob.radius_m + 0.05) * math.cos(s.yaw),
                                   "contact_y": s.y + c * (rob.radius_m + 0.05) * math.sin(s.yaw),
                                   "with": result.collided_with})
                    bump_target, backing = None, 12
            remaining = float(np.linalg.norm(goal - pos))
            if remaining < best_remaining - 0.5:
                best_remaining, last_progress_t = remaining, sim.time
            elif sim.time - last_progress_t > 40.0:
                break  # stuck: end the drive here, what was recorded is still valid data
        if len(rec["pos"]) < 8:
            return None
        extras = {"timestamps": rec["t"], "gps": rec["gps"], "heading": rec["heading"],
                  "park": {"kind": self.park.config.kind, "seed": self.park.config.seed}, "record_hz": cfg.record_hz,
                  "events": events, "goal": goal.tolist(), "start_time_s": t0,
                  "reached_goal": bool(np.linalg.norm(goal - rec["pos"][-1]) < cfg.goal_radius_m + 0.6)}
        return Trajectory(name, np.array(rec["pos"]), np.array(rec["yaw"]), rec["img"], extras)

    def _pursue(self, s, target: np.ndarray, speed: float) -> tuple[float, float]:
        dx, dy = target[0] - s.x, target[1] - s.y
        c, sn = math.cos(s.yaw), math.sin(s.yaw)
        fx, fy = c * dx + sn * dy, -sn * dx + c * dy
        d2 = max(fx * fx + fy * fy, 1e-6)
        curvature = 2 * fy / d2
        heading_err = math.atan2(fy, fx)
        v = speed * max(0.15, math.cos(heading_err)) if abs(heading_err) < 1.3 else 0.05
        w = float(np.clip(v * curvature if abs(heading_err) < 1.3 else math.copysign(1.2, heading_err),
                          -self.robot.max_turn_rate, self.robot.max_turn_rate))
        return v, w

    def _nearby_obstacle(self, pos: np.ndarray) -> np.ndarray | None:
        best, best_d = None, 7.0
        for o in self.park.objects:
            for f in o.footprints:
                d = math.hypot(f.x - pos[0], f.y - pos[1])
                if 1.5 < d < best_d:
                    best, best_d = np.array([f.x, f.y]), d
        return best

    def _agents_rel(self, sim: ParkSim, s):
        poses = sim.agent_poses()
        if len(poses) == 0:
            return np.zeros((0, 2))
        d = poses[:, :2] - np.array([s.x, s.y])
        c, sn = math.cos(s.yaw), math.sin(s.yaw)
        return np.stack([c * d[:, 0] + sn * d[:, 1], -sn * d[:, 0] + c * d[:, 1]], axis=1)

    def _agent_ahead(self, sim: ParkSim, s, dist: float) -> bool:
        rel = self._agents_rel(sim, s)
        return bool(((rel[:, 0] > 0) & (rel[:, 0] < dist + 1.0) & (np.abs(rel[:, 1]) < 1.2)).any())

    def _avoid_agents(self, sim: ParkSim, s, target: np.ndarray) -> np.ndarray:
        """Shift the pursuit target sideways, away from agents just ahead (a detour)."""
        rel = self._agents_rel(sim, s)
        close = (rel[:, 0] > 0) & (rel[:, 0] < self.config.avoid_distance_m) & (np.abs(rel[:, 1]) < 2.0)
        if not close.any():
            return target
        side = -1.0 if rel[close, 1].mean() > 0 else 1.0  # go round on the other side
        c, sn = math.cos(s.yaw), math.sin(s.yaw)
        shifted = target + 1.5 * side * np.array([-sn, c])
        return shifted if self.tmap.is_free(*shifted) else target
