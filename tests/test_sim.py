"""Robot kinematics, sensors and the rendering-free park simulation, on small hand-built parks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kiterunner.errors import ConfigError
from kiterunner.world.objects import Footprint
from kiterunner.world.park import AgentRoute, Park, ParkConfig, ParkObject, Surface
from kiterunner.world.robot import RobotConfig, RobotState, step_unicycle, wrap_angle
from kiterunner.world.sensors import Compass, CompassConfig, GpsConfig, GpsSensor
from kiterunner.world.sim import ParkSim

SIZE = 50.0
RES = 0.5


def _obj(i, fps, x=0.0, y=0.0):
    return ParkObject(id=i, type="test", category="prop", x=x, y=y, yaw=0.0, z=0.0, colour="grey", size="medium",
                      geoms=[], footprints=fps)


def make_park(objects=(), agents=(), surface=None) -> Park:
    cfg = ParkConfig(kind="structured", seed=0, size_m=SIZE, ground_resolution_m=RES, elevation_spacing_m=2.5)
    n_el = int(SIZE / 2.5) + 1
    n = int(SIZE / RES)
    return Park(config=cfg, elevation=np.zeros((n_el, n_el)),
                surface=np.zeros((n, n), np.uint8) if surface is None else surface,
                paths=[], objects=list(objects), agents=list(agents), works_area=None)


@pytest.fixture(scope="module")
def park() -> Park:
    objects = [
        _obj(1, [Footprint("circle", 10.0, 10.0, r=1.0)], 10, 10),
        # A long thin box rotated by 45 degrees, centred at (30, 30).
        _obj(2, [Footprint("box", 30.0, 30.0, hx=3.0, hy=0.2, yaw=math.pi / 4)], 30, 30),
    ]
    # A pedestrian walking east along y = 40 from x = 5 at 1 m/s; a vehicle driving north along x = 45.
    ped = AgentRoute("pedestrian", np.array([[5.0, 40.0], [25.0, 40.0]]), speed=1.0, phase_m=0.0, radius=0.3)
    car = AgentRoute("vehicle", np.array([[45.0, 5.0], [45.0, 25.0]]), speed=2.0, phase_m=0.0, radius=0.9,
                     half_length=2.1)
    return make_park(objects, [ped, car])


# --- robot ----------------------------------------------------------------------------------------------------


def test_robot_config_validation():
    with pytest.raises(ConfigError):
        RobotConfig(radius_m=-1)
    with pytest.raises(ConfigError):
        RobotConfig(max_reverse_speed=5.0)
    with pytest.raises(ConfigError):
        RobotConfig(dt=0.0)


def test_wrap_angle():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(0.3 + 4 * math.pi) == pytest.approx(0.3)


def test_unicycle_limits():
    cfg = RobotConfig()
    s = RobotState(0.0, 0.0, 0.0)
    # Acceleration-limited from rest.
    s1 = step_unicycle(s, 10.0, 10.0, cfg)
    assert s1.v == pytest.approx(cfg.max_accel * cfg.dt)
    assert s1.w == pytest.approx(cfg.max_turn_accel * cfg.dt)
    # Held long enough: reaches the clamped limits and stays there.
    for _ in range(50):
        s1 = step_unicycle(s1, 10.0, 10.0, cfg)
    assert s1.v == pytest.approx(cfg.max_speed)
    assert s1.w == pytest.approx(cfg.max_turn_rate)
    # Braking uses max_decel.
    s2 = step_unicycle(RobotState(0, 0, 0, v=1.0), 0.0, 0.0, cfg)
    assert s2.v == pytest.approx(1.0 - cfg.max_decel * cfg.dt)
    # Reverse is clamped to max_reverse_speed.
    s3 = RobotState(0, 0, 0)
    for _ in range(50):
        s3 = step_unicycle(s3, -10.0, -10.0, cfg)
    assert s3.v == pytest.approx(-cfg.max_reverse_speed)
    assert s3.w == pytest.approx(-cfg.max_turn_rate)
    # Through zero: brake then accelerate the other way within one step.
    s4 = step_unicycle(RobotState(0, 0, 0, v=0.1), -0.4, 0.0, cfg)
    t_stop = 0.1 / cfg.max_decel
    assert s4.v == pytest.approx(-cfg.max_accel * (cfg.dt - t_stop))
    # Non-finite commands stop the robot rather than poison the state.
    s5 = step_unicycle(RobotState(0, 0, 0, v=0.1), math.nan, math.inf, cfg)
    assert math.isfinite(s5.x) and s5.v == pytest.approx(0.0)


def test_straight_drive_covers_v_t():
    cfg = RobotConfig()
    s = RobotState(1.0, 2.0, math.radians(30), v=cfg.max_speed)
    for _ in range(100):
        s = step_unicycle(s, cfg.max_speed, 0.0, cfg)
    d = cfg.max_speed * 100 * cfg.dt
    assert s.x == pytest.approx(1.0 + d * math.cos(math.radians(30)))
    assert s.y == pytest.approx(2.0 + d * math.sin(math.radians(30)))
    assert s.yaw == pytest.approx(math.radians(30))


def test_exact_arc_integration():
    cfg = RobotConfig()
    v, w = 1.0, 0.5
    s = RobotState(0.0, 0.0, 0.0, v=v, w=w)
    n = 40  # 4 s at constant (v, w): a circle of radius v / w = 2 m centred at (0, 2)
    for _ in range(n):
        s = step_unicycle(s, v, w, cfg)
    th = w * n * cfg.dt
    assert s.x == pytest.approx(2.0 * math.sin(th), abs=1e-9)
    assert s.y == pytest.approx(2.0 - 2.0 * math.cos(th), abs=1e-9)
    assert s.yaw == pytest.approx(wrap_angle(th))
    # Step size does not matter with exact integration.
    s_big = step_unicycle(RobotState(0.0, 0.0, 0.0, v=v, w=w), v, w, cfg, dt=n * cfg.dt)
    assert (s_big.x, s_big.y) == pytest.approx((s.x, s.y), abs=1e-9)


# --- collisions -----------------------------------------------------------------------------------------------


def test_no_collision_in_free_space(park):
    sim = ParkSim(park)
    sim.reset(20.0, 5.0, 0.0)
    for _ in range(100):
        r = sim.step(1.2, 0.0)
        assert not r.collision
    assert sim.collisions == 0
    assert sim.state.x > 30.0
    assert sim.odometer_m == pytest.approx(sim.state.x - 20.0, rel=1e-6)


def test_circle_collision(park):
    sim = ParkSim(park)
    sim.reset(5.0, 10.0, 0.0)  # heading east at the circle (centre x = 10, r = 1)
    hit = None
    for _ in range(200):
        r = sim.step(1.0, 0.0)
        if r.collision:
            hit = r
            break
    assert hit is not None and hit.collided_with == "static"
    assert sim.collisions == 1
    assert sim.state.v == 0.0 and sim.state.w == 0.0
    # Stopped just short of contact: distance between centres >= 1.0 + 0.3.
    assert 1.3 <= 10.0 - sim.state.x < 1.3 + 0.15
    # Pushing on: creeps up to the obstacle, never into it, and every blocked step is counted.
    blocked = 0
    for _ in range(30):
        x_before = sim.state.x
        r = sim.step(1.0, 0.0)
        if r.collision:
            blocked += 1
            assert sim.state.x == x_before
        assert 10.0 - sim.state.x >= 1.3
    assert blocked >= 5 and sim.collisions == 1 + blocked


def test_rotated_box_collision(park):
    sim = ParkSim(park)
    # The box's long axis runs along (1, 1); approach its centre along (1, -1), perpendicular to it.
    start = (30.0 - 4.0 / math.sqrt(2), 30.0 + 4.0 / math.sqrt(2))
    sim.reset(*start, -math.pi / 4)
    for _ in range(100):
        r = sim.step(0.5, 0.0)
        if r.collision:
            break
    assert r.collided_with == "static"
    d = math.hypot(sim.state.x - 30.0, sim.state.y - 30.0)
    assert 0.5 <= d < 0.5 + 0.1  # half thickness 0.2 + robot radius 0.3
    # Beyond the box end (hx = 3 along the diagonal) the same approach is free.
    assert sim.collides(30.0 + 3.5 / math.sqrt(2), 30.0 + 3.5 / math.sqrt(2), 0.0) is None
    assert sim.collides(30.0 + 2.9 / math.sqrt(2), 30.0 + 2.9 / math.sqrt(2), 0.0) == "static"
    # Axis-aligned it would cover this point; rotated, it does not.
    assert sim.collides(32.9, 30.0, 0.0) is None


def test_collides_matches_brute_force():
    rng = np.random.default_rng(3)
    fps = []
    for _ in range(60):
        x, y = rng.uniform(0, SIZE, 2)
        if rng.random() < 0.5:
            fps.append(Footprint("circle", x, y, r=rng.uniform(0.1, 2.0)))
        else:
            fps.append(Footprint("box", x, y, hx=rng.uniform(0.05, 5.0), hy=rng.uniform(0.05, 2.0),
                                 yaw=rng.uniform(-3, 3)))
    sim = ParkSim(make_park([_obj(1, fps)]))
    R = sim.robot.radius_m
    for x, y in rng.uniform(R, SIZE - R, (3000, 2)):
        hit = False
        for f in fps:
            dx, dy = x - f.x, y - f.y
            if f.shape == "circle":
                hit |= math.hypot(dx, dy) < f.r + R
            else:
                c, s = math.cos(f.yaw), math.sin(f.yaw)
                lx, ly = c * dx + s * dy, -s * dx + c * dy
                px, py = np.clip(lx, -f.hx, f.hx), np.clip(ly, -f.hy, f.hy)
                hit |= math.hypot(lx - px, ly - py) < R
        assert (sim.collides(x, y, 0.0) == "static") == hit, (x, y)


def test_moving_pedestrian_collision_at_the_right_time(park):
    sim = ParkSim(park)
    # The pedestrian is at x = 5 + t on y = 40; the robot waits at (15, 40) facing west.
    sim.reset(15.0, 40.0, math.pi)
    np.testing.assert_allclose(sim.agent_poses(0.0)[0], [5.0, 40.0, 0.0])
    first = None
    for k in range(200):
        r = sim.step(0.0, 0.0)
        if r.collision:
            first = sim.time
            assert r.collided_with == "pedestrian"
            break
    # Contact when 15 - (5 + t) < 0.3 + 0.3, i.e. t > 9.4 s.
    assert first == pytest.approx(9.5, abs=1e-6)
    assert sim.collisions == 1
    assert (sim.state.x, sim.state.y) == (15.0, 40.0)
    # Same position, earlier: free.
    assert sim.collides(15.0, 40.0, 9.3) is None


def test_yielding_agents_wait_for_a_standing_robot_and_go_on_once_it_has_left(park):
    """With agents_yield the pedestrian stops short of the robot standing in its way (no collision, however long it
    stands), stays late on its loop by the time it waited, and walks on once the robot drives off; a reset puts it
    back on its loop's schedule. The vehicle stops short too."""
    sim = ParkSim(park, agents_yield=True)
    sim.reset(15.0, 40.0, math.pi)
    for _ in range(300):
        assert not sim.step(0.0, 0.0).collision
    ped = sim.agent_poses()[0]
    gap = 15.0 - ped[0] - 0.3 - sim.robot.radius_m  # between the pedestrian's and the robot's discs
    assert 0.0 < gap <= 1.0 + 0.2 and ped[1] == pytest.approx(40.0)
    sim.state = RobotState(15.0, 45.0, math.pi)  # the robot has gone: the walk goes on, late
    for _ in range(20):
        sim.step(0.0, 0.0)
    x_late = sim.agent_poses()[0][0]
    assert ped[0] < x_late < 5.0 + sim.time  # moved on, behind where the loop alone puts it
    assert x_late == pytest.approx(ped[0] + 2.0, abs=1e-6)  # 20 steps of 0.1 s at 1 m/s
    sim.reset(15.0, 40.0, math.pi, t=3.0)
    np.testing.assert_allclose(sim.agent_poses()[0], [8.0, 40.0, 0.0])
    # The vehicle (north along x = 45 at 2 m/s, half length 2.1) meets a robot standing on its road.
    sim.reset(45.0, 20.0, 0.0)
    for _ in range(200):
        assert not sim.step(0.0, 0.0).collision
    car = sim.agent_poses()[1]
    assert 0.0 < 20.0 - car[1] - 2.1 - sim.robot.radius_m <= 2.5 + 0.2
    blind = ParkSim(park)
    blind.reset(15.0, 40.0, math.pi)
    assert any(blind.step(0.0, 0.0).collision for _ in range(200))  # the default world's agents walk on


def test_a_robot_driving_into_a_waiting_agent_still_collides(park):
    sim = ParkSim(park, agents_yield=True)
    sim.reset(15.0, 40.0, math.pi)
    for _ in range(150):
        sim.step(0.0, 0.0)  # the pedestrian now waits in front of it
    hits = [sim.step(1.0, 0.0) for _ in range(30)]
    assert any(r.collision and r.collided_with == "pedestrian" for r in hits)


def test_vehicle_box_collision(park):
    sim = ParkSim(park)
    # Vehicle centre at (45, 5 + 2t), heading north; half length 2.1 along y, half width 0.9 along x.
    assert sim.collides(45.0 + 0.9 + 0.25, 5.0 + 2 * 3.0, 3.0) == "vehicle"
    assert sim.collides(45.0 + 0.9 + 0.35, 5.0 + 2 * 3.0, 3.0) is None
    assert sim.collides(45.0, 11.0 + 2.1 + 0.25, 3.0) == "vehicle"
    assert sim.collides(45.0, 11.0 + 2.1 + 0.35, 3.0) is None
    np.testing.assert_allclose(sim.agent_poses(3.0)[1], [45.0, 11.0, math.pi / 2])


def test_agent_poses_match_routes(park):
    sim = ParkSim(park)
    for t in (0.0, 3.3, 17.0, 41.2, 1234.5):
        want = np.array([a.pose_at(t) for a in park.agents])
        np.testing.assert_allclose(sim.agent_poses(t), want, atol=1e-9)
    assert sim.agent_poses().shape == (2, 3)


def test_leaving_the_park_is_a_collision(park):
    sim = ParkSim(park)
    sim.reset(2.0, 20.0, math.pi)  # facing west, 2 m from the edge
    results = [sim.step(1.0, 0.0) for _ in range(60)]
    hits = [r for r in results if r.collision]
    assert hits and all(r.collided_with == "boundary" for r in hits)
    assert sim.state.x >= sim.robot.radius_m
    assert sim.collides(-1.0, 20.0, 0.0) == "boundary"
    assert sim.collides(20.0, SIZE + 0.1, 0.0) == "boundary"


def test_terrain_collision():
    n = int(SIZE / RES)
    surface = np.zeros((n, n), np.uint8)
    # A pond at x in [20, 30], y in [20, 30]; rows count from the north edge.
    surface[int((SIZE - 30) / RES):int((SIZE - 20) / RES), int(20 / RES):int(30 / RES)] = Surface.WATER
    sim = ParkSim(make_park(surface=surface))
    assert sim.collides(25.0, 25.0, 0.0) == "terrain"
    assert sim.collides(25.0, 31.0, 0.0) is None
    sim.reset(15.0, 25.0, 0.0)
    for _ in range(100):
        r = sim.step(1.0, 0.0)
        if r.collision:
            break
    assert r.collided_with == "terrain"
    assert sim.state.x < 20.0
    # An explicit raster overrides the surface classes.
    sim2 = ParkSim(make_park(surface=surface), terrain_blocked=np.zeros_like(surface, bool))
    assert sim2.collides(25.0, 25.0, 0.0) is None
    with pytest.raises(ValueError):
        ParkSim(make_park(), terrain_blocked=np.zeros((3, 3), bool))


def test_reset_in_collision_raises(park):
    sim = ParkSim(park)
    with pytest.raises(ValueError):
        sim.reset(10.0, 10.5, 0.0)
    with pytest.raises(ValueError):
        sim.reset(0.1, 20.0, 0.0)


# --- sensors --------------------------------------------------------------------------------------------------


def test_gps_fix_near_truth(park):
    sim = ParkSim(park, seed=5)
    sim.reset(20.0, 20.0, 0.0)
    cfg = sim.gps_config
    sigma = math.hypot(cfg.noise_std_m, cfg.bias_std_m)
    n_valid = 0
    for _ in range(50):
        fix = sim.gps()
        sim.step(0.0, 0.0)
        if not fix.valid:
            continue
        n_valid += 1
        x, y = park.frame.wgs84_to_local(fix.lat, fix.lon)
        assert math.hypot(float(x) - 20.0, float(y) - 20.0) < 5 * sigma
    assert n_valid > 0


def test_gps_noise_statistics():
    frame = make_park().frame
    cfg = GpsConfig(dropout_rate=0.0)
    errs = []
    # Many short episodes: each draws a fresh bias; the total error std is hypot(noise, bias).
    gps = GpsSensor(frame, cfg, np.random.default_rng(0))
    for ep in range(300):
        gps.reset()
        b = gps.error()
        for k in range(5):
            fix = gps.read(25.0, 25.0, k * 0.1)
            x, y = frame.wgs84_to_local(fix.lat, fix.lon)
            errs.append((float(x) - 25.0, float(y) - 25.0, b[0], b[1]))
    e = np.array(errs)
    total = e[:, :2]
    noise = e[:, :2] - e[:, 2:]  # the bias barely moves over 0.4 s
    assert np.abs(total.mean(axis=0)).max() < 0.3
    assert total.std() == pytest.approx(math.hypot(cfg.noise_std_m, cfg.bias_std_m), rel=0.15)
    assert noise.std() == pytest.approx(cfg.noise_std_m, rel=0.1)


def test_gps_bias_is_gauss_markov():
    frame = make_park().frame
    cfg = GpsConfig(noise_std_m=0.0, dropout_rate=0.0, bias_tau_s=10.0)
    gps = GpsSensor(frame, cfg, np.random.default_rng(1))
    b = []
    for k in range(20000):
        gps.read(25.0, 25.0, k * 1.0)
        b.append(gps.error())
    b = np.array(b)
    assert b.std() == pytest.approx(cfg.bias_std_m, rel=0.15)
    # Lag-1 autocorrelation of a Gauss-Markov process sampled every 1 s: exp(-1 / tau).
    rho = np.corrcoef(b[:-1, 0], b[1:, 0])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0 / cfg.bias_tau_s), abs=0.02)


def test_gps_dropouts():
    frame = make_park().frame
    cfg = GpsConfig(dropout_rate=0.05, dropout_mean_s=2.0)
    gps = GpsSensor(frame, cfg, np.random.default_rng(2))
    dt = 0.1
    valid = np.array([gps.read(25.0, 25.0, k * dt).valid for k in range(100_000)])  # 10^4 s
    frac = 1.0 - valid.mean()
    assert frac == pytest.approx(cfg.dropout_rate, abs=0.015)
    # Mean burst length.
    d = np.diff(np.concatenate([[1], valid.astype(int), [1]]))
    starts, ends = np.flatnonzero(d == -1), np.flatnonzero(d == 1)
    assert len(starts) > 100
    assert (ends - starts).mean() * dt == pytest.approx(cfg.dropout_mean_s, rel=0.25)
    # Invalid fixes carry nan coordinates.
    for k in range(100_000, 101_000):
        fix = gps.read(25.0, 25.0, k * dt)
        if not fix.valid:
            assert math.isnan(fix.lat) and math.isnan(fix.lon)
            break
    else:
        pytest.fail("no dropout in 100 s")


def test_gps_config_validation():
    with pytest.raises(ConfigError):
        GpsConfig(dropout_rate=1.0)
    with pytest.raises(ConfigError):
        GpsConfig(bias_tau_s=0.0)
    with pytest.raises(ConfigError):
        CompassConfig(noise_std_deg=-1)


def test_compass_noise():
    cfg = CompassConfig(noise_std_deg=3.0, bias_std_deg=2.0)
    comp = Compass(cfg, np.random.default_rng(4))
    yaw = math.pi - 0.01  # near the wrap, to check the error is wrapped
    bias_err = []
    for _ in range(200):
        comp.reset()
        e = np.array([wrap_angle(comp.read(yaw) - yaw) for _ in range(200)])
        assert np.all(np.abs(e) < math.radians(30))
        assert math.degrees(e.std()) == pytest.approx(cfg.noise_std_deg, rel=0.25)
        bias_err.append(math.degrees(e.mean()))
        assert -math.pi < comp.read(yaw) <= math.pi
    assert np.std(bias_err) == pytest.approx(math.hypot(cfg.bias_std_deg, cfg.noise_std_deg / math.sqrt(200)),
                                             rel=0.2)


def test_same_seed_same_readings(park):
    def run(seed):
        sim = ParkSim(park, seed=seed)
        sim.reset(20.0, 20.0, 0.3)
        out = []
        for k in range(100):
            sim.step(0.5, 0.2 * math.sin(k / 10))
            f = sim.gps()
            out.append((f.lat, f.lon, f.valid, sim.heading()))
        return np.array(out, dtype=float)

    a, b, c = run(7), run(7), run(8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(np.nan_to_num(a), np.nan_to_num(c))
    # Re-seeding on reset reproduces readings too.
    sim = ParkSim(park, seed=1)
    sim.reset(20.0, 20.0, 0.0, seed=9)
    r1 = [sim.heading() for _ in range(5)]
    sim.reset(20.0, 20.0, 0.0, seed=9)
    assert [sim.heading() for _ in range(5)] == r1
