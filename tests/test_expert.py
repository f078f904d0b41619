"""The scripted expert: reaches goals along free paths, records at a fixed rate, and records its bumps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kiterunner.data.expert import ExpertConfig, ScriptedExpert
from kiterunner.world import ParkConfig, ParkRenderer, generate_park, traversability_map
from kiterunner.world.traversability import terrain_blocked


@pytest.fixture(scope="module")
def setup():
    park = generate_park(ParkConfig(kind="structured", seed=7, size_m=80))
    tmap = traversability_map(park)
    with ParkRenderer(park, 24, 24) as r:
        yield park, tmap, r


def test_expert_reaches_goals_without_collisions(setup):
    park, tmap, renderer = setup
    expert = ScriptedExpert(park, tmap, renderer, config=ExpertConfig(min_distance_m=15, max_distance_m=50,
                                                                      bump_probability=0.0),
                            terrain_blocked=terrain_blocked(park))
    reached = 0
    for k in range(4):
        traj = expert.drive(f"t{k}", seed=k)
        if traj is None:
            continue
        reached += traj.extras["reached_goal"]
        t = np.array(traj.extras["timestamps"])
        assert np.allclose(np.diff(t), 0.2, atol=1e-6)  # 5 Hz
        # The robot centre never enters an obstacle footprint.
        for x, y in traj.positions:
            for o in park.objects:
                for f in o.footprints:
                    if f.shape == "circle":
                        assert math.hypot(x - f.x, y - f.y) > f.r
        assert len(traj.images) == len(traj.positions)
    assert reached >= 3


def test_expert_bumps_are_recorded_at_obstacles(setup):
    park, tmap, renderer = setup
    expert = ScriptedExpert(park, tmap, renderer, config=ExpertConfig(min_distance_m=20, max_distance_m=60,
                                                                      bump_probability=1.0),
                            terrain_blocked=terrain_blocked(park))
    events = []
    for k in range(6):
        traj = expert.drive(f"b{k}", seed=100 + k)
        if traj is not None:
            events += traj.extras["events"]
    assert events, "no bump was recorded"
    for ev in events:
        assert ev["type"] in ("collision", "blocked")
        # The contact point lies at the edge of an obstacle: not traversable once inflated by the robot radius.
        assert not tmap.is_free(ev["contact_x"], ev["contact_y"])
