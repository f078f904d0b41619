"""The Gymnasium park environment, on small generated parks."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import math
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from kiterunner.world.env import ENV_ID, ParkEnv, pursue_waypoint
from kiterunner.world.park import ParkConfig
from kiterunner.world.robot import RobotConfig

SMALL = ParkConfig(kind="unstructured", seed=0, size_m=60)
OPEN = ParkConfig(kind="unstructured", seed=0, size_m=60, pedestrians_per_hectare=0.0, vehicles=0)


@pytest.fixture(scope="module")
def env():
    e = ParkEnv(park_config=SMALL, render_mode="rgb_array")
    yield e
    e.close()


@pytest.fixture(scope="module")
def open_env():
    e = ParkEnv(park_config=OPEN, action_mode="waypoint", max_steps=600)
    yield e
    e.close()


def _free_segment(env: ParkEnv, length: float, rng: np.random.Generator):
    """A start and goal `length` apart with a clear straight line between them (and 2 m beyond)."""
    tm = env.traversability
    size = env.park.size_m
    for _ in range(5000):
        x, y = rng.uniform(0, size, 2)
        a = rng.uniform(-math.pi, math.pi)
        u = np.array([math.cos(a), math.sin(a)])
        p, q = np.array([x, y]), np.array([x, y]) + length * u
        if not (0 < q[0] < size and 0 < q[1] < size):
            continue
        if tm.is_free(*p) and tm.is_free(*(q + 2 * u)) and tm.segment_free(p, q + 2 * u):
            return (float(p[0]), float(p[1]), float(a)), (float(q[0]), float(q[1]))
    pytest.skip("no clear straight segment in this park")


# What check_env flags and why it is fine: actions are in physical units (m/s, rad/s; reverse is slower than
# forward), the episode clock is unbounded, and a directly constructed env has no spec for the render-mode probe.
BENIGN = ("symmetric and normalized", "maximum value is infinity", "not having a spec")


def test_check_env(env):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=False)
    msgs = [str(w.message) for w in caught]
    assert not [m for m in msgs if not any(b in m for b in BENIGN)], msgs


def test_check_env_waypoint_via_make():
    e = gymnasium.make(ENV_ID, park_config=OPEN, action_mode="waypoint", render_mode="rgb_array")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(e.unwrapped, skip_render_check=False)
        msgs = [str(w.message) for w in caught]
        assert not [m for m in msgs if not any(b in m for b in BENIGN)], msgs
    finally:
        e.close()


def test_observation_shapes_and_dtypes(env):
    obs, info = env.reset(seed=3)
    assert set(obs) == {"rgb", "gps", "heading", "time"}
    assert obs["rgb"].shape == (96, 96, 3) and obs["rgb"].dtype == np.uint8
    assert obs["gps"].shape == (3,) and obs["gps"].dtype == np.float64
    assert obs["heading"].shape == (1,) and obs["heading"].dtype == np.float32
    assert obs["time"].shape == (1,) and obs["time"].dtype == np.float32
    assert env.observation_space.contains(obs)
    assert obs["rgb"].std() > 5
    assert set(info) == {"pose", "goal", "collision", "collided_with", "collisions", "distance_travelled",
                         "distance_to_goal"}
    d = math.hypot(info["pose"][0] - info["goal"][0], info["pose"][1] - info["goal"][1])
    assert d == pytest.approx(info["distance_to_goal"])
    assert 30.0 <= d <= 150.0  # 30 m fits in a 60 m park
    # A valid GPS fix is near the true position.
    for _ in range(20):
        obs, _, _, _, info = env.step(np.zeros(2, np.float32))
        if obs["gps"][2] == 1.0:
            x, y = env.park.frame.wgs84_to_local(obs["gps"][0], obs["gps"][1])
            assert math.hypot(float(x) - info["pose"][0], float(y) - info["pose"][1]) < 10.0
            break
    assert obs["time"][0] == pytest.approx(env.sim.time)


def test_reset_is_seeded(env):
    o1, i1 = env.reset(seed=11)
    o2, i2 = env.reset(seed=11)
    assert i1 == i2
    np.testing.assert_array_equal(o1["gps"], o2["gps"])
    np.testing.assert_array_equal(o1["rgb"], o2["rgb"])
    _, i3 = env.reset(seed=12)
    assert i3["pose"] != i1["pose"]


def test_reset_options_and_reward(env):
    rng = np.random.default_rng(0)
    start, goal = _free_segment(env, 20.0, rng)
    obs, info = env.reset(seed=0, options={"start": start, "goal": goal})
    assert info["pose"] == pytest.approx(start) and info["goal"] == pytest.approx(goal)
    total, d0 = 0.0, info["distance_to_goal"]
    for _ in range(20):
        _, r, _, _, info = env.step(np.array([1.2, 0.0], np.float32))
        total += r
    # Reward is progress in metres (no collisions expected on a clear segment, unless an agent walks by).
    assert total == pytest.approx(d0 - info["distance_to_goal"] - info["collisions"], abs=1e-6)
    assert info["distance_travelled"] > 1.0
    with pytest.raises(ValueError):
        env.reset(options={"start": (-5.0, 10.0, 0.0), "goal": goal})


def test_render(env):
    env.reset(seed=1)
    for _ in range(10):
        env.step(np.array([1.0, 0.3], np.float32))
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8
    assert max(img.shape[:2]) <= 800 and img.std() > 5


def test_with_yielding_agents_the_camera_sees_them_where_they_waited():
    """A pedestrian that waits in front of a standing robot (agents_yield) is rendered where the simulation has
    it, not where its loop alone would have walked it."""
    e = ParkEnv(park_config=SMALL, agents_yield=True)
    try:
        a = e.park.agents[0]
        t0 = 5.0
        x, y, h = a.pose_at(t0 + 3.0 / a.speed)  # 3 m along its walk from where it is at t0
        start = (x, y, h + math.pi)  # facing it
        if e.sim.collides(x, y, t0) is not None:
            pytest.skip("the pedestrian's walk runs through an object here")
        obs, _ = e.reset(options={"start": start, "time": t0})
        for _ in range(80):
            obs, *_ = e.step(np.zeros(2))
        waited = e.sim.agent_poses()[0]
        assert math.hypot(*(waited[:2] - a.pose_at(e.sim.time)[:2])) > 1.0  # it waited
        s = e.sim.state
        r = e._renderer
        seen = r.fpv(s.x, s.y, s.yaw, e.sim.time, camera_height=e.robot.camera_height_m,
                     pitch_deg=e.robot.camera_pitch_deg, agent_poses=e.sim.agent_poses())
        assert np.array_equal(obs["rgb"], seen)
        loop = r.fpv(s.x, s.y, s.yaw, e.sim.time, camera_height=e.robot.camera_height_m,
                     pitch_deg=e.robot.camera_pitch_deg)
        assert not np.array_equal(obs["rgb"], loop)
    finally:
        e.close()


def test_pursue_waypoint():
    cfg = RobotConfig()
    v, w = pursue_waypoint(4.0, 0.0, cfg)
    assert v == pytest.approx(cfg.max_speed) and w == pytest.approx(0.0)
    v, w = pursue_waypoint(2.0, 2.0, cfg)  # ahead-left: forward while turning left, within limits
    assert 0 < v <= cfg.max_speed and 0 < w <= cfg.max_turn_rate + 1e-9
    v, w = pursue_waypoint(-2.0, -0.5, cfg)  # behind-right: turn right on the spot
    assert v == 0.0 and w == pytest.approx(-cfg.max_turn_rate)
    assert pursue_waypoint(0.0, 0.0, cfg) == (0.0, 0.0)
    # Slows down on the last metre.
    assert pursue_waypoint(0.3, 0.0, cfg)[0] < pursue_waypoint(1.5, 0.0, cfg)[0]


def test_waypoint_mode_drives_towards_waypoint(open_env):
    env = open_env
    assert env.action_space.shape == (2,) and float(env.action_space.high[0]) == 5.0
    rng = np.random.default_rng(1)
    start, goal = _free_segment(env, 12.0, rng)
    _, info = env.reset(seed=0, options={"start": start, "goal": goal})
    x0, y0, yaw = start
    # A waypoint 4 m ahead and 1 m to the left, in the robot frame at the start.
    wx = x0 + 4 * math.cos(yaw) - 1 * math.sin(yaw)
    wy = y0 + 4 * math.sin(yaw) + 1 * math.cos(yaw)
    d_start = math.hypot(wx - x0, wy - y0)
    for _ in range(25):
        x, y, th = info["pose"]
        dx, dy = wx - x, wy - y
        local = (math.cos(th) * dx + math.sin(th) * dy, -math.sin(th) * dx + math.cos(th) * dy)
        _, _, _, _, info = env.step(np.array(local, np.float32))
    x, y, th = info["pose"]
    assert math.hypot(wx - x, wy - y) < 0.5 * d_start
    assert info["collisions"] == 0


def test_terminates_at_goal(open_env):
    env = open_env
    rng = np.random.default_rng(2)
    start, goal = _free_segment(env, 15.0, rng)
    _, info = env.reset(seed=0, options={"start": start, "goal": goal})
    terminated = truncated = False
    steps = 0
    while not (terminated or truncated):
        x, y, th = info["pose"]
        dx, dy = info["goal"][0] - x, info["goal"][1] - y
        local = np.array([math.cos(th) * dx + math.sin(th) * dy, -math.sin(th) * dx + math.cos(th) * dy])
        local = np.clip(local, -5.0, 5.0).astype(np.float32)
        _, _, terminated, truncated, info = env.step(local)
        steps += 1
    assert terminated and not truncated
    assert info["distance_to_goal"] <= env.goal_radius_m
    assert info["collisions"] == 0
    assert 13.0 < info["distance_travelled"] < 20.0
    assert steps < 300


def test_truncates_at_max_steps():
    e = ParkEnv(park_config=OPEN, max_steps=5)
    try:
        e.reset(seed=0)
        flags = [e.step(np.zeros(2, np.float32))[3] for _ in range(5)]
        assert flags == [False] * 4 + [True]
    finally:
        e.close()


def test_gymnasium_make():
    assert ENV_ID in gymnasium.registry
    e = gymnasium.make(ENV_ID, kind="unstructured", seed=2, size_m=60, image_size=(48, 64))
    try:
        obs, info = e.reset(seed=0)
        assert obs["rgb"].shape == (48, 64, 3)
        obs, r, term, trunc, info = e.step(e.action_space.sample())
        assert isinstance(r, float)
    finally:
        e.close()
    # Re-importing the module does not register twice.
    import importlib

    import kiterunner.world.env as envmod

    importlib.reload(envmod)
