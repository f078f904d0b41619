"""Navigation metrics: PE, SPL, route progress and the intervention rules, on hand-made paths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kiterunner.errors import ConfigError
from kiterunner.evaluation.metrics import (InterventionConfig, InterventionMonitor, RouteProgress, path_efficiency,
                                           path_length, spl)

L_PATH = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])  # 3 east then 4 north; straight line 5
STRAIGHT = np.array([[0.0, 0.0], [100.0, 0.0]])


def test_path_length_pe_spl_by_hand():
    assert path_length(L_PATH) == pytest.approx(7.0)
    assert path_length(np.zeros((1, 2))) == 0.0
    assert path_length([]) == 0.0
    pe = path_efficiency(path_length(L_PATH), 5.0)
    assert pe == pytest.approx(1.4)
    assert spl(True, 5.0, 7.0) == pytest.approx(5 / 7)
    assert spl(False, 5.0, 7.0) == 0.0
    assert spl(True, 5.0, 4.0) == 1.0  # a run shorter than the optimum (stopping near the goal) is capped at 1


@pytest.mark.parametrize("optimal", [0.0, -1.0, math.nan, math.inf])
def test_bad_optimal_length_refused(optimal):
    with pytest.raises(ConfigError, match="optimal_m"):
        path_efficiency(7.0, optimal)
    with pytest.raises(ConfigError, match="optimal_m"):
        spl(True, optimal, 7.0)


def test_route_progress_on_an_l_route():
    route = RouteProgress(L_PATH)
    assert route.length == pytest.approx(7.0)
    assert route.project(1.5, -1.0) == pytest.approx((1.5, 1.0))
    assert route.project(4.0, 2.0) == pytest.approx((5.0, 1.0))
    assert route.project(-2.0, 0.0) == pytest.approx((0.0, 2.0))  # before the start: the start point
    x, y, heading = route.point_at(1.0)
    assert (x, y, heading) == pytest.approx((1.0, 0.0, 0.0))
    x, y, heading = route.point_at(5.0)
    assert (x, y, heading) == pytest.approx((3.0, 2.0, math.pi / 2))
    assert route.point_at(99.0)[:2] == pytest.approx((3.0, 4.0))  # clipped to the end
    for px, py in ((1.0, 0.2), (2.9, 1.0), (3.2, 3.0)):
        route.update(px, py)
    assert route.progress == pytest.approx(6.0)
    route.update(1.0, 0.0)  # going back does not lower the progress
    assert route.progress == pytest.approx(6.0)


def test_route_passing_near_itself_does_not_jump():
    # A U-turn: 50 m east, 4 m north, 50 m back west; the return leg passes 4 m from the outgoing one.
    route = RouteProgress(np.array([[0.0, 0.0], [50.0, 0.0], [50.0, 4.0], [0.0, 4.0]]))
    # Standing at x=5 slightly north of the outgoing leg: the return leg (s = 99) is closer on the whole route...
    assert route.project(5.0, 2.5)[0] == pytest.approx(99.0)
    # ...but progress is searched near the progress so far, so it stays on the outgoing leg.
    for x in np.arange(0.0, 10.0, 0.5):
        s, d = route.update(x, 2.5)
    assert route.progress == pytest.approx(9.5)
    assert d == pytest.approx(2.5)
    # Driving the whole loop brings the progress to the end as it should.
    for x in np.arange(10.0, 50.0, 0.5):
        route.update(x, 0.0)
    for y in np.arange(0.0, 4.01, 0.5):
        route.update(50.0, y)
    for x in np.arange(50.0, -0.01, -0.5):
        route.update(x, 4.0)
    assert route.progress == pytest.approx(104.0)


def test_route_with_repeated_points_and_bad_routes():
    route = RouteProgress(np.array([[0.0, 0.0], [0.0, 0.0], [10.0, 0.0], [10.0, 0.0]]))
    assert route.length == pytest.approx(10.0)
    assert route.point_at(10.0) == pytest.approx((10.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match="two distinct points"):
        RouteProgress(np.array([[1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(ConfigError, match="non-finite"):
        RouteProgress(np.array([[0.0, 0.0], [math.nan, 1.0]]))


def drive(monitor: InterventionMonitor, poses, dt: float = 0.1, t0: float = 0.0, collided=()):
    """Feed (x, y) poses at dt steps; returns the interventions that fired."""
    fired = []
    for i, (x, y) in enumerate(poses):
        ev = monitor.step(t0 + i * dt, x, y, i in collided)
        if ev is not None:
            fired.append(ev)
    return fired


def test_collision_fires_once_and_respects_grace():
    m = InterventionMonitor(STRAIGHT, InterventionConfig(grace_s=3.0))
    poses = [(0.1 * i, 0.0) for i in range(100)]  # 1 m/s along the route
    fired = drive(m, poses, collided={10, 11, 12, 20, 45})  # 20 falls in the grace after 10; 45 is after it
    assert [e.kind for e in fired] == ["collision", "collision"]
    assert [e.t for e in fired] == pytest.approx([1.0, 4.5])
    assert m.count == 2 and not m.exhausted
    assert fired[0].event() == {"t": fired[0].t, "kind": "collision", "x": pytest.approx(1.0), "y": 0.0}
    ignored = InterventionMonitor(STRAIGHT, InterventionConfig(collision=False))
    assert drive(ignored, poses, collided={10}) == []


def test_off_route_resets_on_the_route_ahead():
    m = InterventionMonitor(STRAIGHT, InterventionConfig(corridor_m=10.0, reset_ahead_m=2.0))
    poses = [(0.1 * i, 0.0) for i in range(101)]  # 10 m along
    poses += [(10.0, 0.5 * i) for i in range(1, 25)]  # then 12 m north, off the route
    fired = drive(m, poses)
    assert len(fired) == 1
    ev = fired[0]
    assert ev.kind == "off_route"
    assert ev.y > 10.0
    assert ev.reset_pose == pytest.approx((12.0, 0.0, 0.0))  # back on the route, 2 m past the progress, facing east
    assert ev.reset_s == pytest.approx(12.0) and ev.reset_free
    assert m.route.progress == pytest.approx(12.0)


def test_no_progress_after_30_s_not_29():
    def stand(seconds):
        m = InterventionMonitor(STRAIGHT, InterventionConfig(no_progress_s=30.0, grace_s=3.0))
        return drive(m, [(5.0, 1.0)] * int(round(seconds / 0.5)) + [(5.0, 1.0)], dt=0.5)

    assert stand(29.0) == []
    fired = stand(31.0)
    assert [e.kind for e in fired] == ["no_progress"]
    assert fired[0].t == pytest.approx(30.0)
    # Creeping forward by less than progress_m per no_progress_s is no progress either.
    m = InterventionMonitor(STRAIGHT, InterventionConfig(no_progress_s=30.0, progress_m=1.0))
    fired = drive(m, [(0.02 * i, 0.0) for i in range(40)], dt=1.0)
    assert [e.kind for e in fired] == ["no_progress"]
    # Steady progress never fires.
    m = InterventionMonitor(STRAIGHT)
    assert drive(m, [(0.5 * i, 0.0) for i in range(150)], dt=0.5) == []


def test_blocked_reset_point_is_skipped():
    blocked = lambda x, y: not (11.0 <= x <= 13.2)  # an obstacle on the route from x = 11 to 13.2 m
    m = InterventionMonitor(STRAIGHT, InterventionConfig(reset_ahead_m=2.0, reset_clearance_m=0.0), blocked)
    fired = drive(m, [(0.1 * i, 0.0) for i in range(101)], collided={100})
    assert fired[0].reset_pose == pytest.approx((13.5, 0.0, 0.0))  # 12.0, 12.5, 13.0 are blocked
    clear = InterventionMonitor(STRAIGHT, InterventionConfig(reset_ahead_m=2.0, reset_clearance_m=0.5), blocked)
    fired = drive(clear, [(0.1 * i, 0.0) for i in range(101)], collided={100})
    assert fired[0].reset_pose == pytest.approx((14.0, 0.0, 0.0))  # 13.5 is free but 0.3 m from the obstacle
    nowhere = InterventionMonitor(STRAIGHT, InterventionConfig(), lambda x, y: False)
    ev = nowhere.step(0.0, 0.0, 0.0, True)
    assert not ev.reset_free and ev.reset_pose == pytest.approx((2.0, 0.0, 0.0))


def test_reset_near_the_end_stays_on_the_route():
    m = InterventionMonitor(STRAIGHT, InterventionConfig(reset_ahead_m=5.0))
    ev = drive(m, [(0.5 * i, 0.0) for i in range(200)], dt=0.5, collided={199})[0]
    assert ev.reset_pose == pytest.approx((100.0, 0.0, 0.0))


def test_reset_at_the_end_falls_back_behind_when_every_point_ahead_is_taken():
    """A pedestrian standing on the last metres of the route: the robot is put back on the nearest free point
    behind them rather than into them."""
    person = lambda x, y: not (x >= 97.0)  # noqa: E731 - the route's last 3 m are taken
    m = InterventionMonitor(STRAIGHT, InterventionConfig(reset_ahead_m=2.0), person)
    ev = drive(m, [(0.5 * i, 0.0) for i in range(191)], dt=0.5, collided={190})[0]  # collides at x = 95 m
    assert ev.reset_free and ev.reset_pose == pytest.approx((96.0, 0.0, 0.0))  # 0.5 m clear of them


def test_reset_keeps_clear_of_what_the_route_grazes_and_settles_for_free_when_nothing_is_clear():
    bush = lambda x, y: not (14.0 <= x <= 16.0 and 0.2 <= y <= 2.0)  # noqa: E731 - beside the route, 0.2 m off it
    m = InterventionMonitor(STRAIGHT, InterventionConfig(reset_ahead_m=2.0), bush)
    ev = drive(m, [(0.1 * i, 0.0) for i in range(121)], collided={120})[0]  # collides at x = 12 m
    assert ev.reset_pose == pytest.approx((16.5, 0.0, 0.0))  # 14-16 m graze the bush; ahead is searched first
    narrow = lambda x, y: abs(y) < 0.3  # noqa: E731 - a 0.6 m wide lane: nowhere clear, everywhere on it free
    m = InterventionMonitor(STRAIGHT, InterventionConfig(reset_ahead_m=2.0), narrow)
    ev = drive(m, [(0.1 * i, 0.0) for i in range(121)], collided={120})[0]
    assert ev.reset_free and ev.reset_pose == pytest.approx((14.0, 0.0, 0.0))


def test_cap_exhausts():
    m = InterventionMonitor(STRAIGHT, InterventionConfig(max_interventions=3, grace_s=0.0))
    for i in range(3):
        assert not m.exhausted
        assert m.step(float(i), 0.0, 0.0, True) is not None
    assert m.count == 3 and m.exhausted


def test_time_must_not_go_back():
    m = InterventionMonitor(STRAIGHT)
    m.step(1.0, 0.0, 0.0, False)
    with pytest.raises(ConfigError, match="t must not decrease"):
        m.step(0.5, 0.0, 0.0, False)


@pytest.mark.parametrize("field,value", [("corridor_m", 0.0), ("no_progress_s", -1.0), ("progress_m", math.nan),
                                         ("collision", 1), ("max_interventions", 0), ("max_interventions", 2.5),
                                         ("reset_ahead_m", -0.5), ("grace_s", math.inf)])
def test_bad_config_refused_by_name(field, value):
    with pytest.raises(ConfigError, match=field):
        InterventionConfig(**{field: value})


def test_cost_to_go_deviation_tolerates_another_route_but_not_the_wrong_way():
    """With a cost-to-go, any route that keeps getting closer to the goal is fine however far it is from the
    reference; heading away from the goal by more than the corridor is off_route."""
    from kiterunner.evaluation.metrics import InterventionConfig, InterventionMonitor

    goal = np.array([100.0, 0.0])
    reference = np.array([[0.0, 0.0], [100.0, 0.0]])
    cost = lambda x, y: float(np.hypot(x - goal[0], y - goal[1]))  # noqa: E731 - open ground: straight-line cost
    cfg = InterventionConfig(corridor_m=10.0, no_progress_s=1000.0)
    wide = InterventionMonitor(reference, cfg, cost_to_go=cost)
    # Up 30 m to the side of the reference, then across to the goal: the cost-to-go rises by 4.4 m at most.
    detour = np.vstack([np.linspace([0.0, 0.0], [0.0, 30.0], 60), np.linspace([0.0, 30.0], [100.0, 0.0], 200)])
    assert all(wide.step(0.5 * k, x, y, False) is None for k, (x, y) in enumerate(detour))
    assert wide.count == 0
    wrong = InterventionMonitor(reference, cfg, cost_to_go=cost)
    events = [wrong.step(0.1 * k, -0.5 * k, 0.0, False) for k in range(40)]  # driving away from the goal
    fired = [e for e in events if e is not None]
    assert fired and fired[0].kind == "off_route"
    assert fired[0].reset_pose[0] >= 0.0 and abs(fired[0].reset_pose[1]) < 1e-9  # back on the route
