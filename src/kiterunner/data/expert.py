"""A scripted expert that drives a simulated robot between random start and goal pairs and records the drive.

It follows a near-optimal path (the ground-truth planner, weighted to prefer paths and trails and to keep clear of
obstacles) with a pure-pursuit controller, plus what makes human or teleoperated data realistic: speed and steering
noise, detours around pedestrians and vehicles. Like an operator collecting traversability data it also
- passes close beside obstacles (via-points next to objects, under tree canopies), so the ground right next to
  things is driven and labelled, not only the open middle of paths and lawns;
- deliberately bumps into things (objects, and blocked ground: water, the works area, steep slopes, the park edge)
  and recovers by backing off and replanning. Bumps are recorded as `collision` events, the robot's bumper
  contacts, and terrain refusals as `blocked` events: the negatives that the Global Planner learns from. The time
  spans of these manoeuvres are listed in the side file (`manoeuvres`), so imitation learners can leave them out.

This module drives the simulator and so belongs to data collection, not to any policy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kiterunner.data.moving import MOVING_OBSTACLES, nearby_moving_obstacles
from kiterunner.data.visualnav import Trajectory
from kiterunner.errors import ConfigError
from kiterunner.world.park import Park
from kiterunner.world.render import ParkRenderer
from kiterunner.world.robot import RobotConfig
from kiterunner.world.sim import ParkSim
from kiterunner.world.traversability import NoPathError, TraversabilityMap


_BACKING_STEPS = 20  # control steps of reversing after a bump


@dataclass(frozen=True)
class ExpertConfig:
    record_hz: float = 5.0  # the recording period must be a whole number of control periods
    cruise_speed: float = 1.0
    speed_jitter: float = 0.15  # per-trajectory relative spread of the cruise speed
    lookahead_m: float = 1.6
    steer_noise: float = 0.25  # rad/s, Ornstein-Uhlenbeck steering disturbance
    min_distance_m: float = 25.0
    max_distance_m: float = 110.0
    bumps_per_drive: float = 3.0  # Poisson mean of deliberate bumps per drive
    ground_bump_fraction: float = 0.5  # share of bumps aimed at blocked ground (any blocked pixel) vs an object
    bump_reach_m: tuple[float, float] = (1.5, 8.0)  # how far away a bump's target may be
    bump_timeout_s: float = 15.0  # a bump that has not touched anything by then is given up
    close_passes_per_drive: float = 2.0  # Poisson mean of via-points close beside an object
    close_pass_gap_m: tuple[float, float] = (0.05, 1.2)  # clearance of such a via-point beyond robot and object
    max_duration_s: float = 360.0
    goal_radius_m: float = 1.0
    avoid_distance_m: float = 4.0

    def __post_init__(self) -> None:
        if self.record_hz <= 0 or self.cruise_speed <= 0 or self.lookahead_m <= 0:
            raise ConfigError("record_hz, cruise_speed and lookahead_m must be positive")
        if not 0 < self.min_distance_m < self.max_distance_m:
            raise ConfigError("need 0 < min_distance_m < max_distance_m")
        if not (0.0 <= self.bumps_per_drive <= 50.0 and 0.0 <= self.close_passes_per_drive <= 50.0):
            raise ConfigError("bumps_per_drive and close_passes_per_drive must be within 0-50")
        if not 0.0 <= self.ground_bump_fraction <= 1.0:
            raise ConfigError("ground_bump_fraction must be within 0-1")
        for name in ("bump_reach_m", "close_pass_gap_m"):
            lo, hi = getattr(self, name)
            if not 0.0 <= lo < hi:
                raise ConfigError(f"{name} must be (low, high) with 0 <= low < high, got {getattr(self, name)}")
        if self.bump_timeout_s <= 0:
            raise ConfigError("bump_timeout_s must be positive")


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
        # Every object footprint, built once per park: bump targets and close-pass via-points are drawn from them.
        self._footprints = [f for o in park.objects for f in o.footprints]
        self._centres = np.array([[f.x, f.y] for f in self._footprints]).reshape(-1, 2)
        self._passable_beside = np.array([o.type != "hedge" for o in park.objects for _ in o.footprints], bool)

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
        path = self._with_close_passes(path, goal, rng)
        sim = ParkSim(self.park, robot=rob, seed=seed, terrain_blocked=self.terrain_blocked)
        # Start at a random time so moving agents are anywhere on their routes.
        t0 = float(rng.uniform(0, 600))
        yaw0 = math.atan2(*(path[min(4, len(path) - 1)] - path[0])[::-1]) + rng.normal(0, 0.3)
        try:
            sim.reset(start[0], start[1], yaw0, t=t0)
        except ValueError:
            return None
        speed = cfg.cruise_speed * float(np.clip(1 + rng.normal(0, cfg.speed_jitter), 0.6, 1.3))
        # Fractions of the planned path at which a deliberate bump starts.
        bumps_at = sorted(rng.uniform(0.05, 0.95, rng.poisson(cfg.bumps_per_drive)).tolist())
        rec: dict[str, list] = {"pos": [], "yaw": [], "img": [], "t": [], "gps": [], "heading": [], "moving": []}
        events: list[dict] = []
        manoeuvres: list[list] = []  # [start, end] seconds of each bump and its recovery (end None while on)
        steer_dist, progress, bump_target, backing, last_progress_t = 0.0, 0, None, 0, sim.time
        bump_started, careful_until, replan = 0.0, 0.0, False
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
                rec["moving"].append(nearby_moving_obstacles(sim, s.x, s.y, sim.time))
            step += 1
            if np.linalg.norm(goal - pos) < cfg.goal_radius_m:
                break
            frac_done = progress / max(len(path) - 1, 1)
            if replan:
                replan = False
                manoeuvres[-1][1] = sim.time - t0
                careful_until = sim.time + 5.0
                try:
                    path = _densify(self.tmap.optimal_path(pos, goal, weighted=True).points)
                    progress = 0
                except (NoPathError, ValueError):
                    break
            was_backing = backing > 0
            if backing > 0:  # recovering from a bump: reverse, slightly turning
                v, w = -0.3, 0.6 * (1 if rng.random() < 0.5 else -1) if backing == _BACKING_STEPS else sim.state.w
                backing -= 1
                replan = backing == 0
            elif bump_target is None and bumps_at and frac_done >= bumps_at[0]:
                bumps_at.pop(0)
                bump_target = self._bump_target(pos, rng)
                if bump_target is not None:
                    bump_started = sim.time
                    manoeuvres.append([sim.time - t0, None])
                v, w = 0.0, 0.0
            elif bump_target is not None:
                if (sim.time - bump_started > cfg.bump_timeout_s
                        or np.linalg.norm(bump_target - pos) < 0.15):
                    bump_target, backing = None, _BACKING_STEPS  # it touched nothing: back off, replan
                    v, w = 0.0, 0.0
                else:
                    v, w = self._charge(s, bump_target)
            else:
                # Just after a bump the path is tracked closely: a long look-ahead would cut the corner of the
                # obstacle that was just hit.
                lookahead = 0.5 if sim.time < careful_until else cfg.lookahead_m
                target, progress = _lookahead_point(path, pos, progress, lookahead)
                target = self._avoid_agents(sim, s, target)
                v, w = self._pursue(s, target, speed)
                steer_dist += -steer_dist * 0.2 + rng.normal(0, cfg.steer_noise) * 0.45
                w += steer_dist
                v *= float(np.clip(1 + rng.normal(0, 0.05), 0.8, 1.2))
                if self._agent_ahead(sim, s, 1.6):
                    v = 0.0  # someone right in front: wait
            result = sim.step(v, w)
            if result.collision and was_backing:
                backing, replan = 0, True  # backed into something: stop reversing, replan from here
            elif result.collision and v != 0:
                kind = "blocked" if result.collided_with == "terrain" else "collision"
                if result.collided_with in ("static", "terrain", "boundary"):
                    heading = s.yaw if v > 0 else s.yaw + math.pi
                    contact = self._contact_point(sim, heading)
                    events.append({"type": kind, "t": sim.time - t0, "x": s.x, "y": s.y, "yaw": s.yaw,
                                   "contact_x": float(contact[0]), "contact_y": float(contact[1]),
                                   "with": result.collided_with})
                    if bump_target is None:  # an accidental bump starts a recovery manoeuvre too
                        manoeuvres.append([sim.time - t0, None])
                    bump_target, backing = None, _BACKING_STEPS
            remaining = float(np.linalg.norm(goal - pos))
            if remaining < best_remaining - 0.5:
                best_remaining, last_progress_t = remaining, sim.time
            elif sim.time - last_progress_t > 40.0 + cfg.bump_timeout_s:
                break  # stuck: end the drive here, what was recorded is still valid data
        if len(rec["pos"]) < 8:
            return None
        for m in manoeuvres:
            if m[1] is None:  # cut off by the end of the drive
                m[1] = rec["t"][-1]
        extras = {"timestamps": rec["t"], "gps": rec["gps"], "heading": rec["heading"],
                  MOVING_OBSTACLES: rec["moving"],
                  "park": {"kind": self.park.config.kind, "seed": self.park.config.seed}, "record_hz": cfg.record_hz,
                  "events": events, "manoeuvres": manoeuvres, "goal": goal.tolist(), "start_time_s": t0,
                  "reached_goal": bool(np.linalg.norm(goal - rec["pos"][-1]) < cfg.goal_radius_m + 0.6)}
        return Trajectory(name, np.array(rec["pos"]), np.array(rec["yaw"]), rec["img"], extras)

    def _with_close_passes(self, path: np.ndarray, goal: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The path re-planned through via-points close beside objects near it (see the module docstring)."""
        cfg = self.config
        n = rng.poisson(cfg.close_passes_per_drive)
        if n == 0 or len(path) < 10:
            return path
        vias = []
        for k in sorted(rng.integers(len(path) // 10, len(path) * 9 // 10, n).tolist()):
            near = np.flatnonzero(self._passable_beside & (np.linalg.norm(self._centres - path[k], axis=1) < 10.0))
            if near.size == 0:
                continue
            f = self._footprints[int(rng.choice(near))]
            for _ in range(8):
                ang = rng.uniform(-math.pi, math.pi)
                d = f.bounding_radius() + self.robot.radius_m + rng.uniform(*cfg.close_pass_gap_m)
                via = np.array([f.x + d * math.cos(ang), f.y + d * math.sin(ang)])
                if self.tmap.is_free(*via):
                    vias.append(via)
                    break
        if not vias:
            return path
        frm, legs = path[0], []
        for via in vias + [goal]:
            try:
                legs.append(_densify(self.tmap.optimal_path(frm, via, weighted=True).points))
                frm = via
            except (NoPathError, ValueError):
                continue  # skip an unreachable via-point
        if not legs or np.linalg.norm(legs[-1][-1] - goal) > 1e-6:
            return path  # the last leg to the goal failed: keep the plain path
        return np.concatenate([legs[0]] + [leg[1:] for leg in legs[1:]])

    def _charge(self, s, target: np.ndarray, speed: float = 0.6) -> tuple[float, float]:
        """Straight at a bump's target: turn on the spot to face it, then drive at it, correcting the heading."""
        err = math.atan2(target[1] - s.y, target[0] - s.x) - s.yaw
        err = math.atan2(math.sin(err), math.cos(err))
        w = float(np.clip(2.0 * err, -self.robot.max_turn_rate, self.robot.max_turn_rate))
        return (speed if abs(err) < 0.3 else 0.0), w

    def _contact_point(self, sim: ParkSim, heading: float) -> np.ndarray:
        """Where on the robot's rim the bump happened, as a segmented bumper reports it: of the directions within
        90 degrees of the motion, the ones in which a short move collides; the contact is on the rim at their
        mean direction (the motion direction when none does, e.g. a moving agent that has gone)."""
        s, r = sim.state, self.robot.radius_m
        offsets = np.radians(np.arange(-90, 91, 15))
        hits = [o for o in offsets
                if sim.collides(s.x + 0.06 * math.cos(heading + o), s.y + 0.06 * math.sin(heading + o), sim.time)]
        ang = heading + (float(np.mean(hits)) if hits else 0.0)
        return np.array([s.x + (r + 0.05) * math.cos(ang), s.y + (r + 0.05) * math.sin(ang)])

    def _bump_target(self, pos: np.ndarray, rng: np.random.Generator) -> np.ndarray | None:
        """Where to drive into for a bump: a random pixel of blocked ground nearby (water, the works area, slopes,
        the park edge, inflated objects, each in proportion to its area), or a random nearby object's footprint
        so that small objects are bumped into too."""
        cfg = self.config
        lo, hi = cfg.bump_reach_m
        if rng.random() < cfg.ground_bump_fraction:
            tm = self.tmap
            res, frame = tm.resolution_m, tm.frame
            c0, r0 = frame.local_to_pixel(pos[0], pos[1], res)
            h = int(math.ceil(hi / res))
            rows = np.arange(max(0, int(r0) - h), min(tm.shape[0], int(r0) + h + 1))
            cols = np.arange(max(0, int(c0) - h), min(tm.shape[1], int(c0) + h + 1))
            rr, cc = np.meshgrid(rows, cols, indexing="ij")
            x, y = frame.pixel_to_local(cc + 0.5, rr + 0.5, res)
            d = np.hypot(x - pos[0], y - pos[1])
            pick = np.flatnonzero(~tm.traversable[rr, cc] & (d > lo) & (d < hi))
            if pick.size:
                i = int(rng.choice(pick))
                return np.array([x.ravel()[i], y.ravel()[i]])
        d = np.linalg.norm(self._centres - pos, axis=1)
        near = np.flatnonzero((d > lo) & (d < hi))
        if near.size == 0:
            return None
        f = self._footprints[int(rng.choice(near))]
        return np.array([f.x, f.y])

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
