"""The scripted expert: reaches goals along free paths, records at a fixed rate, passes close beside objects, and
records its bumps (into objects and into blocked ground) with the spans of those manoeuvres."""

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


def _drives(expert: ScriptedExpert, seeds) -> list:
    """The drives of these seeds that found a path."""
    return [t for t in (expert.drive(f"d{k}", seed=k) for k in seeds) if t is not None]


def test_expert_reaches_goals_without_collisions(setup):
    park, tmap, renderer = setup
    expert = ScriptedExpert(park, tmap, renderer, config=ExpertConfig(min_distance_m=15, max_distance_m=50,
                                                                      bumps_per_drive=0.0),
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
        assert traj.extras["manoeuvres"] == []
    assert reached >= 3


def test_expert_bumps_are_recorded_at_obstacles(setup):
    park, tmap, renderer = setup
    expert = ScriptedExpert(park, tmap, renderer, config=ExpertConfig(min_distance_m=20, max_distance_m=60,
                                                                      bumps_per_drive=3.0),
                            terrain_blocked=terrain_blocked(park))
    events = []
    for traj in _drives(expert, range(100, 106)):
        events += traj.extras["events"]
        spans = traj.extras["manoeuvres"]
        t_end = traj.extras["timestamps"][-1]
        assert all(0 <= a <= b <= t_end + 1e-9 for a, b in spans)
        # every recorded bump falls inside a manoeuvre span
        for ev in traj.extras["events"]:
            assert any(a - 1e-6 <= ev["t"] <= b + 1e-6 for a, b in spans)
    assert len(events) >= 6, "too few bumps for three a drive"
    for ev in events:
        assert ev["type"] in ("collision", "blocked")
        # The contact point lies at the edge of an obstacle: not traversable once inflated by the robot radius.
        assert not tmap.is_free(ev["contact_x"], ev["contact_y"])


def test_expert_bumps_into_blocked_ground_not_only_objects():
    """Bumps aimed at blocked ground reach terrain (ditch banks here) or the park edge, not only objects, and the
    contacts lie on blocked ground."""
    park = generate_park(ParkConfig(kind="unstructured", seed=1, size_m=60))
    tmap = traversability_map(park)
    with ParkRenderer(park, 16, 16) as renderer:
        expert = ScriptedExpert(park, tmap, renderer,
                                config=ExpertConfig(min_distance_m=20, max_distance_m=45, bumps_per_drive=4.0,
                                                    ground_bump_fraction=1.0, close_passes_per_drive=0.0),
                                terrain_blocked=terrain_blocked(park))
        events = [ev for traj in _drives(expert, range(200, 204)) for ev in traj.extras["events"]]
    assert {ev["with"] for ev in events} & {"terrain", "boundary"}, events
    assert all(not tmap.is_free(ev["contact_x"], ev["contact_y"]) for ev in events)


def test_close_passes_drive_next_to_objects(setup):
    """Via-points beside objects bring the robot much closer to them than the clearance-keeping planner does."""
    park, tmap, renderer = setup
    centres = np.array([[f.x, f.y] for o in park.objects if o.type != "hedge" for f in o.footprints])

    def closest(cfg: ExpertConfig) -> float:
        expert = ScriptedExpert(park, tmap, renderer, config=cfg, terrain_blocked=terrain_blocked(park))
        ds = [np.linalg.norm(t.positions[:, None, :] - centres[None], axis=2).min(axis=1)
              for t in _drives(expert, range(300, 304))]
        return float(np.median([np.percentile(d, 5) for d in ds]))

    plain = closest(ExpertConfig(min_distance_m=20, max_distance_m=60, bumps_per_drive=0.0,
                                 close_passes_per_drive=0.0))
    close = closest(ExpertConfig(min_distance_m=20, max_distance_m=60, bumps_per_drive=0.0,
                                 close_passes_per_drive=4.0))
    assert close < plain


def test_expert_config_refuses_bad_values_by_name():
    from kiterunner.errors import ConfigError

    for kw, name in (({"bumps_per_drive": -1.0}, "bumps_per_drive"), ({"ground_bump_fraction": 1.5}, "ground_bump"),
                     ({"bump_reach_m": (8.0, 1.5)}, "bump_reach_m"), ({"close_pass_gap_m": (-1.0, 1.0)}, "close_pass"),
                     ({"bump_timeout_s": 0.0}, "bump_timeout_s")):
        with pytest.raises(ConfigError, match=name):
            ExpertConfig(**kw)
