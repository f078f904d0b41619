"""Evaluation tasks: the ordered-landmark ground truth on hand-made maps, task drawing on small generated parks, and
the offline parser reading back every instruction wording."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from kiterunner.errors import ConfigError, DatasetError
from kiterunner.evaluation import tasks as T
from kiterunner.evaluation.tasks import (
    LandmarkRoutePlanner,
    TaskConfig,
    compose_instruction,
    instruction_parses,
    make_tasks,
    optimal_route,
    phrase_landmark,
    task_from_json,
    task_to_json,
)
from kiterunner.world import ParkConfig, generate_park, traversability_map
from kiterunner.world.objects import Footprint
from kiterunner.world.park import Park, ParkObject, Surface
from kiterunner.world.traversability import NoPathError


def open_map(footprints=(), size=60.0):
    """The traversability map of a flat lawn with the given obstacle footprints (0.1 m pixels)."""
    cfg = ParkConfig(size_m=size, ground_resolution_m=0.1)
    n = int(round(size / 0.1))
    objects = [ParkObject(i, "rock", "prop", fp.x, fp.y, 0.0, 0.0, "grey", "", [], [fp])
               for i, fp in enumerate(footprints)]
    park = Park(cfg, np.zeros((41, 41)), np.full((n, n), Surface.LAWN, dtype=np.uint8), [], objects, [], None)
    return traversability_map(park)


def visits_in_order(points, targets, reach):
    """Whether the polyline (densified to 5 cm) comes within reach of each target, in order."""
    dense = [points[0]]
    for a, b in zip(points[:-1], points[1:]):
        k = max(1, int(np.ceil(np.linalg.norm(b - a) / 0.05)))
        dense.extend(a + (b - a) * t for t in np.linspace(0, 1, k + 1)[1:])
    dense = np.array(dense)
    i = 0
    for t in targets:
        near = np.flatnonzero(np.linalg.norm(dense[i:] - t, axis=1) <= reach + 1e-9)
        if not near.size:
            return False
        i += int(near[0])
    return True


def check_route(tmap, route, start, targets, reach):
    assert tmap.path_free(route.points)
    assert np.allclose(route.points[0], start)
    assert np.allclose(route.points[-1], route.approach_points[-1])
    assert route.length_m == pytest.approx(float(np.linalg.norm(np.diff(route.points, axis=0), axis=1).sum()))
    assert route.length_m == pytest.approx(sum(route.leg_lengths))
    assert np.all(np.linalg.norm(route.approach_points - np.asarray(targets), axis=1) <= reach)
    assert visits_in_order(route.points, targets, reach)


# --- the ground truth -------------------------------------------------------------------------------------------


def test_straight_to_one_landmark_stops_at_reach():
    tmap = open_map()
    route = optimal_route(tmap, (10.0, 10.0), [(50.0, 10.0)], 6.0)
    check_route(tmap, route, (10.0, 10.0), [(50.0, 10.0)], 6.0)
    assert route.length_m == pytest.approx(34.0, rel=0.01)
    assert len(route.points) == 2


def test_two_landmarks_in_an_l():
    tmap = open_map()
    s, a, b = np.array([10.0, 10.0]), np.array([50.0, 10.0]), np.array([50.0, 40.0])
    route = optimal_route(tmap, s, [a, b], 6.0)
    check_route(tmap, route, s, [a, b], 6.0)
    # Hand optimum: touch a's reach circle at p, then straight to b's circle.
    theta = np.linspace(0, 2 * np.pi, 20001)
    p = a + 6.0 * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    best = float((np.linalg.norm(p - s, axis=1) + np.maximum(np.linalg.norm(p - b, axis=1) - 6.0, 0)).min())
    assert best - 1e-6 <= route.length_m <= best * 1.01
    assert len(route.leg_lengths) == 2


def test_wall_forces_a_detour():
    # A wall at x = 25 from y = 10 to 40 between the start and the landmark (inflated by the 0.3 m robot radius).
    tmap = open_map([Footprint("box", 25.0, 25.0, hx=0.1, hy=15.0)])
    s, goal = np.array([10.0, 25.0]), np.array([40.0, 25.0])
    route = optimal_route(tmap, s, [goal], 6.0)
    check_route(tmap, route, s, [goal], 6.0)
    c0, c1 = np.array([24.6, 40.3]), np.array([25.4, 40.3])  # the wall's top corners, inflated
    hand = np.linalg.norm(c0 - s) + np.linalg.norm(c1 - c0) + np.linalg.norm(goal - c1) - 6.0
    assert route.length_m == pytest.approx(hand, rel=0.03)
    assert route.length_m > np.linalg.norm(goal - s) - 6.0 + 5.0


def test_unreachable_landmark_raises():
    # A closed square of walls (half side 9 m) around a landmark at (40, 40).
    walls = [Footprint("box", 40.0, 49.0, hx=9.2, hy=0.2), Footprint("box", 40.0, 31.0, hx=9.2, hy=0.2),
             Footprint("box", 31.0, 40.0, hx=0.2, hy=9.2), Footprint("box", 49.0, 40.0, hx=0.2, hy=9.2)]
    tmap = open_map(walls)
    with pytest.raises(NoPathError):
        optimal_route(tmap, (10.0, 10.0), [(20.0, 10.0), (40.0, 40.0)], 6.0)
    # Reachable from inside the square.
    assert optimal_route(tmap, (38.0, 38.0), [(40.0, 40.0)], 1.0).length_m < 3.0


def test_lower_bound_and_grid_bracket_the_exact_length():
    tmap = open_map([Footprint("box", 25.0, 25.0, hx=0.1, hy=15.0), Footprint("circle", 40.0, 15.0, r=3.0)])
    planner = LandmarkRoutePlanner(tmap)
    s, lms = (10.0, 25.0), [(40.0, 25.0), (45.0, 5.0), (15.0, 50.0)]
    bound = planner.lower_bound(s, lms, 6.0)
    approach, grid = planner.grid_route(s, lms, 6.0)
    exact = planner.exact_route(s, lms, approach, 6.0)
    check_route(tmap, exact, s, lms, 6.0)
    assert bound <= grid + 1e-9
    assert exact.length_m <= grid + 1e-6
    assert exact.length_m >= grid / (1.0 / math.cos(math.pi / 8)) - 1.0  # 8-connected overestimate at most 8.2%
    with pytest.raises(ConfigError):
        LandmarkRoutePlanner(tmap, cell_m=0.0)


# --- instructions -----------------------------------------------------------------------------------------------


def test_every_wording_piece_parses():
    phrases = ["white gate", "large blue PV panel", "bronze figure on a pedestal", "grey bus stop"]
    for o in T._OPENERS:
        text = o.format(phrases[0]) + T._CONNECTIVES[0].format(phrases[1]) + T._CLOSERS[0].format(phrases[2])
        assert instruction_parses(text, phrases[:3]), text
    for c in T._CONNECTIVES:
        text = T._OPENERS[3] + c.format(phrases[1]) + c.format(phrases[2]) + T._CLOSERS[3].format(phrases[3])
        assert instruction_parses(text.format(phrases[0]), phrases), text
    for z in T._CLOSERS:
        text = T._OPENERS[0].format(phrases[0]) + T._CONNECTIVES[3].format(phrases[1]) + z.format(phrases[2])
        assert instruction_parses(text, phrases[:3]), text
    for listed in T._LISTED:
        text = listed.format(list="the white gate, the large blue PV panel and the bronze figure on a pedestal",
                             last="grey bus stop")
        assert instruction_parses(text, phrases), text
    assert not instruction_parses("Pass the white gate and stop at the kiosk.", ["white gate", "red kiosk"])


def test_parse_rate_over_many_parks():
    total, parsed, texts = 0, 0, set()
    for kind in ("structured", "unstructured"):
        for seed in range(5):
            park = generate_park(ParkConfig(kind=kind, seed=seed, size_m=80.0))
            lms = park.landmarks
            rng = np.random.default_rng([seed, 7])
            for _ in range(40):
                order = rng.choice(len(lms), size=int(rng.integers(3, 6)), replace=False)
                phrases = [phrase_landmark(lms[i], rng) for i in order]
                text = compose_instruction(phrases, rng)
                texts.add(text)
                total += 1
                parsed += instruction_parses(text, phrases)
    assert total == 400 and len(texts) > 390
    assert parsed / total >= 0.98


def test_phrase_uses_catalogue_words():
    park = generate_park(ParkConfig(kind="structured", seed=3, size_m=80.0))
    panel = park.landmark("solar_panel")
    rng = np.random.default_rng(0)
    names = {phrase_landmark(panel, rng) for _ in range(60)}
    assert all(n.startswith(f"{panel.size} {panel.colour} ") for n in names)
    assert f"{panel.size} {panel.colour} solar panel" in names and len(names) == 5
    post = park.landmark("red_road_post")
    assert all(phrase_landmark(post, rng).count("red") == 1 for _ in range(20))
    with pytest.raises(ConfigError):
        compose_instruction(["gate"], rng)


# --- tasks ------------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module", params=["structured", "unstructured"])
def small_park(request):
    park = generate_park(ParkConfig(kind=request.param, seed=11, size_m=100.0))
    return park, traversability_map(park)


def test_make_tasks_on_a_small_park(small_park):
    park, tmap = small_park
    config = TaskConfig(tasks=3, target_length_m=180.0, tries=80)
    tasks = make_tasks(park, tmap, config, seed=4)
    by_id = {o.id: o for o in park.landmarks}
    assert [t.index for t in tasks] == [0, 1, 2]
    for task in tasks:
        assert 3 <= len(task.landmark_ids) <= 5 and len(set(task.landmark_ids)) == len(task.landmark_ids)
        assert task.landmark_types == [by_id[i].type for i in task.landmark_ids]
        assert np.allclose(task.landmark_xy, [(by_id[i].x, by_id[i].y) for i in task.landmark_ids])
        x, y, yaw = task.start
        assert tmap.is_free(x, y)
        assert np.all(np.hypot(*(task.landmark_xy - (x, y)).T) > config.reach_m)
        first = task.optimal.points[1] - task.optimal.points[0]
        assert yaw == pytest.approx(math.atan2(first[1], first[0]))
        check_route(tmap, task.optimal, (x, y), task.landmark_xy, config.reach_m)
        assert instruction_parses(task.instruction, task.phrases)
        assert T._parser().extract(task.instruction) == task.phrases
        assert 0.5 * 180.0 < task.optimal.length_m < 1.3 * 180.0
    assert len({t.instruction for t in tasks}) == 3
    assert [task_to_json(t) for t in tasks] == [task_to_json(t) for t in make_tasks(park, tmap, config, seed=4)]
    assert [task_to_json(t) for t in tasks] != [task_to_json(t) for t in make_tasks(park, tmap, config, seed=5)]


def test_task_json_round_trip(small_park):
    park, tmap = small_park
    (task,) = make_tasks(park, tmap, TaskConfig(tasks=1, landmarks=(3, 3), tries=20), seed=0)
    record = json.loads(json.dumps(task_to_json(task)))
    back = task_from_json(record)
    assert task_to_json(back) == record
    for name in ("index", "instruction", "landmark_ids", "landmark_types", "phrases"):
        assert getattr(back, name) == getattr(task, name)
    assert np.allclose(back.start, task.start, atol=1e-6, rtol=0)
    assert np.allclose(back.landmark_xy, task.landmark_xy, atol=1e-6, rtol=0)
    for name in ("points", "approach_points", "leg_lengths", "length_m"):
        assert np.allclose(getattr(back.optimal, name), getattr(task.optimal, name), atol=1e-6, rtol=0)
    del record["optimal"]
    with pytest.raises(DatasetError):
        task_from_json(record)


def test_task_config_validation():
    assert TaskConfig(landmarks=[2, 4]).landmarks == (2, 4)
    for bad in ({"tasks": 0}, {"landmarks": (4, 3)}, {"landmarks": (1, 3)}, {"landmarks": 3},
                {"target_length_m": -1.0}, {"length_tolerance": 1.0}, {"reach_m": 0.0}, {"tries": 0}):
        field = next(iter(bad))
        with pytest.raises(ConfigError, match=field):
            TaskConfig(**bad)


def test_full_size_park_meets_the_paper_length():
    park = generate_park(ParkConfig(kind="unstructured", seed=1000))
    tmap = traversability_map(park)
    (task,) = make_tasks(park, tmap, TaskConfig(tasks=1), seed=2)
    assert abs(task.optimal.length_m - 430.0) <= 0.15 * 430.0
    check_route(tmap, task.optimal, task.start[:2], task.landmark_xy, 6.0)
