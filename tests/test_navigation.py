"""The navigation policy interface, every registered method through one contract, the instruction -> route seam,
faults the policy must survive, and short closed-loop trials through the harness on a small park."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from kiterunner.baselines import METHODS as BASELINES
from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.evaluation.navigation import (
    HarnessConfig,
    RecordWriter,
    prepare_park,
    read_records,
    run_evaluation,
    run_trials,
)
from kiterunner.navigation import Action, NavigationPolicy, NavigationTask, Observation, make_policy, policy_names
from kiterunner.navigation.kiterunner import KiteRunnerConfig
from kiterunner.navigation.route import UnmatchedLandmarkError, plan_instruction_route

# Fast settings for tests: DDIM with 2 steps (the paper's DDPM-50 is the default and is measured by the benchmark).
FAST = {"sampler": "ddim", "denoising_steps": 2}


def small_config(**kw) -> HarnessConfig:
    base = dict(kind="structured", park_seed=3, size_m=70.0, trials=1, tasks=1, task_length_m=60.0,
                allow_training_seeds=True, methods=("gp-only",), policy=FAST, time_factor=1.5, time_margin_s=30.0)
    base.update(kw)
    return HarnessConfig(**base)


@pytest.fixture(scope="module")
def small_park(tmp_path_factory):
    """A 70 m park with its exploration graph, orthophoto and one ~60 m task (made once for the module)."""
    from kiterunner.outputs import prepare_output_dir

    out = prepare_output_dir(tmp_path_factory.mktemp("eval"), "navigation eval")
    cfg = small_config()
    return cfg, out, prepare_park(cfg, out, progress=False)


@pytest.fixture(scope="module")
def env_and_task(small_park):
    from kiterunner.world import ParkConfig, ParkEnv

    cfg, _, assets = small_park
    spec = assets.tasks[0]
    env = ParkEnv(park_config=ParkConfig(kind=cfg.kind, seed=cfg.park_seed, size_m=cfg.size_m),
                  action_mode="waypoint", camera_hz=5.0)
    obs, _ = env.reset(seed=0, options={"start": spec.start})
    task = NavigationTask(spec.instruction, assets.graph_dir, assets.orthophoto)
    yield env, obs, task
    env.close()


def test_harness_refuses_training_seeds():
    with pytest.raises(ConfigError, match="training seed"):
        HarnessConfig(park_seed=12)
    with pytest.raises(ConfigError, match="unknown navigation method"):
        HarnessConfig(methods=("nope",))
    with pytest.raises(ConfigError, match="given twice"):
        HarnessConfig(methods=("kiterunner", "kiterunner"))


def test_registry_builds_every_method_and_refuses_unknown_ones():
    assert {"kiterunner", "lp-only", "gp-only"} <= set(policy_names())
    with pytest.raises(ConfigError, match="unknown navigation method"):
        make_policy("does-not-exist")
    with pytest.raises(ConfigError, match="cannot be overridden"):
        make_policy("gp-only", candidates="local_planner")


def test_a_method_spec_sets_config_fields_so_a_run_can_compare_a_method_with_itself():
    """name[field=value;...] builds the registered method with those fields (nested ones dotted; they win over
    the harness-wide settings) and keeps the spec as its name; malformed specs are refused naming the problem."""
    from kiterunner.navigation.registry import parse_method

    assert parse_method("kiterunner") == ("kiterunner", {})
    assert parse_method("gp-only[min_traversability=0.5; follower.arrive_m=2.5;sampler='ddim']") == (
        "gp-only", {"min_traversability": 0.5, "follower": {"arrive_m": 2.5}, "sampler": "ddim"})
    spec = "kiterunner[min_traversability=0.2;follower.arrive_m=2.5]"
    policy = make_policy(spec, sampler="ddpm", min_traversability=0.5, follower={"view_m": 7.0})
    cfg = policy.config
    assert policy.name == spec and cfg.min_traversability == 0.2 and cfg.sampler == "ddpm"
    assert cfg.follower.arrive_m == 2.5 and cfg.follower.view_m == 7.0
    assert HarnessConfig(park_seed=1000, methods=("kiterunner", spec)).methods == ("kiterunner", spec)
    for bad, why in (("kiterunner[", "not a name"), ("kiterunner[x]", "not field=value"),
                     ("kiterunner[sampler=ddim]", "not a Python literal"), ("kiterunner[]", "sets no field"),
                     ("kiterunner[seed=1;seed=2]", "twice"), ("nope[seed=1]", "unknown navigation method")):
        with pytest.raises(ConfigError, match=why):
            parse_method(bad)
    with pytest.raises(ConfigError, match="no_such_field"):
        make_policy("kiterunner[no_such_field=1]")
    with pytest.raises(ConfigError, match="cannot be overridden"):
        make_policy("gp-only[candidates='local_planner']")


@pytest.mark.parametrize("name", policy_names())
def test_every_policy_meets_the_contract(name, env_and_task):
    """Builds, resets on a task, acts on real observations (alone and batched), and plans deterministically."""
    env, obs, task = env_and_task
    policy = make_policy(name, seed=7, **FAST)
    assert isinstance(policy, NavigationPolicy) and policy.name == name
    with pytest.raises(KiterunnerError):
        policy.act(Observation.from_env(obs))  # before reset
    policy.reset(task)
    o = Observation.from_env(obs)
    action = policy.act(o)
    assert isinstance(action, Action) and len(action.waypoint) == 2
    assert all(math.isfinite(v) for v in action.waypoint) and not action.done
    twin, other = make_policy(name, seed=7, **FAST), make_policy(name, seed=8, **FAST)
    twin.reset(task)
    other.reset(task)
    assert np.allclose(type(policy).act_batch([twin], [o])[0].waypoint, action.waypoint)  # same seed, same plan
    third = make_policy(name, seed=9, **FAST)
    third.reset(task)
    both = type(policy).act_batch([third, other], [o, o])  # two trials in lockstep: one batched planner call
    assert len(both) == 2 and all(math.isfinite(v) for a in both for v in a.waypoint)
    # A second step within the planning period holds the plan.
    later = Observation(o.rgb, o.gps, o.heading, o.time + 0.1)
    assert np.allclose(policy.act(later).waypoint, action.waypoint)


def test_local_planner_candidates_can_be_joined_by_the_arc_lattice(env_and_task):
    """kiterunner-lattice (candidates="local_planner+arc_lattice"): the Local Planner's samples (the same ones, for the same seed) and
    then every arc of the lattice, all scored on the map, and the best of them all is driven."""
    env, obs, task = env_and_task
    o = Observation.from_env(obs)
    plain = make_policy("kiterunner", seed=4, **FAST)
    joined = make_policy("kiterunner-lattice", seed=4, **FAST)
    for p in (plain, joined):
        p.reset(task)
    a, b = plain.act(o), joined.act(o)
    samples, both = np.asarray(a.info["candidates"]), np.asarray(b.info["candidates"])
    assert len(both) == len(samples) + len(joined.lattice)
    assert np.allclose(both[:len(samples)], samples, atol=1e-5)
    assert np.allclose(both[len(samples):], joined.lattice)
    scores = np.asarray(b.info["scores"])
    assert b.info["chosen"] == int(np.argmax(scores)) and np.isfinite(scores.max())
    with pytest.raises(ConfigError, match="score them with the map"):
        KiteRunnerConfig(candidates="local_planner+arc_lattice", scoring="goal_only")
    with pytest.raises(ConfigError, match="waypoint count"):
        make_policy("kiterunner-lattice", lattice_waypoints=5, **FAST)


def test_the_camera_gate_drives_what_the_camera_rates_free_and_falls_back_to_the_lattice(env_and_task, monkeypatch):
    """kiterunner-clearance: with the camera rating only arc 10 free, the driven candidate is one nearest to arc 10
    (a Local Planner sample, else the lattice's arc 10); when the map rates everything undrivable the camera's
    gate alone decides; when nothing passes, the best-scoring sample is driven as without the gate."""
    from kiterunner.clearance import candidate_blocked

    env, obs, task = env_and_task
    o = Observation.from_env(obs)
    policy = make_policy("kiterunner-clearance", seed=4, **FAST)
    policy.reset(task)
    net = policy.clearance
    only_10 = np.where(np.arange(len(net.arcs)) == 10, 0.1, 0.9)

    def act(arc_p, map_p):
        monkeypatch.setattr(net, "blocked_probability", lambda frames: arc_p[None])
        monkeypatch.setattr(policy.map, "min_probability", lambda c, pose: np.full(len(c), map_p))
        policy._last_plan_t = -math.inf  # plan now
        return policy.act(o)

    for map_p, gate in ((0.9, "camera and map"), (0.05, "camera")):
        a = act(only_10, map_p)
        assert a.info["gated_by"] in (f"samples: {gate}", f"lattice: {gate}")
        assert candidate_blocked(only_10, net.arcs, net.config.arc_step_m, a.trajectory[None])[0] == 0.1
        if a.info["gated_by"].startswith("lattice"):
            assert np.allclose(a.trajectory, policy.lattice[10])
    a = act(np.full(len(net.arcs), 0.9), 0.9)
    assert a.info["gated_by"] == "none passed" and len(a.info["candidates"]) == policy.config.num_candidates
    with pytest.raises(ConfigError, match="camera gate"):
        KiteRunnerConfig(camera_gate=True, scoring="goal_only")


@pytest.mark.parametrize("name", [n for n in policy_names() if n != "gp-only" and n not in BASELINES])
def test_checkpoints_round_trip_to_identical_actions(name, env_and_task, tmp_path):
    """The policy built from re-saved copies of its checkpoints acts exactly as the one from the shipped ones
    (the baselines' own checkpoints: tests/test_baselines.py)."""
    from kiterunner.global_planner import load_planner
    from kiterunner.local_planner import default_weights
    from kiterunner.local_planner.model import LocalPlanner

    env, obs, task = env_and_task
    LocalPlanner.from_pretrained(default_weights()).save_pretrained(tmp_path / "lp")
    model, stats = load_planner()
    model.save_pretrained(tmp_path / "gp", stats)
    a = make_policy(name, seed=3, **FAST)
    b = make_policy(name, seed=3, local_planner=str(tmp_path / "lp"), global_planner=str(tmp_path / "gp"), **FAST)
    o = Observation.from_env(obs)
    for p in (a, b):
        p.reset(task)
    assert np.allclose(a.act(o).waypoint, b.act(o).waypoint, atol=1e-4)


def test_route_seam_names_a_landmark_that_matches_nothing(small_park):
    from kiterunner.graph.graph import TopologicalGraph

    _, _, assets = small_park
    graph = TopologicalGraph.load(assets.graph_dir)
    route = plan_instruction_route(graph, assets.tasks[0].instruction, start=0)
    assert len(route.landmarks) == len(assets.tasks[0].phrases)
    assert route.path[0] == 0 and route.path[-1] == route.landmark_nodes[-1]
    assert all(s >= 0.22 for s in route.best_scores)
    with pytest.raises(UnmatchedLandmarkError, match="'zebra crossing'"):
        plan_instruction_route(graph, landmarks=["zebra crossing"], start=0)


def test_policy_routes_around_what_the_instruction_says_to_avoid(small_park, env_and_task, monkeypatch):
    """The instruction's landmarks to avoid reach the route planner, with their similarity to every node."""
    import kiterunner.navigation.follower as follower

    _, _, assets = small_park
    env, obs, _ = env_and_task
    phrases = assets.tasks[0].phrases
    seen = {}
    real = follower.route_for_landmarks

    def spy(*args, **kwargs):
        seen["avoid"], seen["similarity"] = args[8:10] if len(args) > 8 else (kwargs["avoid"], kwargs["avoid_similarity"])
        return real(*args, **kwargs)

    monkeypatch.setattr(follower, "route_for_landmarks", spy)
    policy = make_policy("gp-only")
    policy.reset(NavigationTask(f"Go to the {phrases[-1]}, and stay away from the bench.", assets.graph_dir,
                                assets.orthophoto))
    assert policy.landmarks == [phrases[-1]] and policy.avoid == ["bench"]
    policy.act(Observation.from_env(obs))
    assert seen["avoid"] == ["bench"] and np.shape(seen["similarity"]) == (len(policy.graph), 1)


def test_policy_reports_a_black_camera_and_gps_dropouts(env_and_task):
    env, obs, task = env_and_task
    policy = make_policy("kiterunner", seed=0, **FAST)
    policy.reset(task)
    o = Observation.from_env(obs)
    first = policy.act(o)
    assert not first.done
    black = Observation(np.zeros_like(o.rgb), np.array([0.0, 0.0, 0.0]), o.heading, o.time + 1.0)
    action = policy.act(black)
    assert all(math.isfinite(v) for v in action.waypoint)
    messages = " ".join(policy.status())
    assert "camera frame is black" in messages and "no GPS fix" in messages


def test_pose_filter_restarts_at_a_jump_instead_of_smoothing_it():
    from kiterunner.navigation.follower import PoseFilter

    f = PoseFilter(0.35, 0.05, jump_m=6.0)
    for k in range(10):  # standing at the origin
        f.update(np.array([0.0, 0.0]), 0.0, 0.2 * k)
    f.update(np.array([3.0, 0.0]), 0.0, 2.0)  # GPS noise: smoothed
    assert not f.jumped and 0.5 < f.pose[0] < 1.5
    before = f.pose[:2]
    f.update(np.array([40.0, 5.0]), 0.0, 2.2)  # carried away: taken as it is, without a velocity kick
    assert f.jumped and f.pose[:2] == (40.0, 5.0) and np.allclose(f.v, 0.0)
    assert np.allclose(f.jumped_from, before, atol=0.2)  # where it believed it was
    f.update(np.array([40.0, 5.0]), 0.0, 2.4)
    assert not f.jumped and f.pose[:2] == (40.0, 5.0)


def _started(env_and_task, **follower):
    """A GPS-only policy (route following configured by `follower`) that has acted once on the task (its route
    planned), and that first observation."""
    _, obs, task = env_and_task
    policy = make_policy("gp-only", seed=0, **FAST, **({"follower": follower} if follower else {}))
    policy.reset(task)
    o = Observation.from_env(obs)
    policy.act(o)
    return policy, o


def test_policy_moved_along_its_route_relocalises_and_counts_the_landmarks_passed(env_and_task):
    policy, o = _started(env_and_task)
    f = policy.follower
    r = f.route
    assert len(r.landmark_index) >= 2 and f.passed == 0
    first, cfg = r.landmark_index[0], f.config
    # Carried past the first landmark's node to a route node away from the way there (a route out to a landmark and
    # back passes its ground twice: carried onto it, the robot is on the way out, tested below) and far enough to
    # read as a jump.
    k = next(k for k in range(first + 1, min(len(r.nodes), cfg.relocalise_ahead + 1))
             if np.hypot(*(r.positions[:first] - r.positions[k]).T).min() > cfg.relocalise_m
             and np.hypot(*(r.positions[k] - r.positions[0])) > cfg.gps_jump_m)
    policy.act(_observation_at(policy, o, r.positions[k], 0.2))
    assert f.current >= first and f.passed == 1
    assert any("moved by GPS" in m for m in policy.status())
    assert len(policy.frames) <= 1  # the view history of the old place was dropped


def test_carried_off_the_routes_way_it_plans_around_where_it_was(env_and_task):
    """An operator carrying the robot to a place beside no route node ahead says the route's way was wrong there:
    the edges at the graph nodes near where it was are blocked and the route planned anew; carried along the route,
    nothing is blocked."""
    policy, _ = _started(env_and_task)
    f, r = policy.follower, policy.follower.route
    cfg = f.config

    def aside_of(k: int, sign: float) -> np.ndarray:  # a point beside the route at node k + 2
        ahead = r.positions[k + 1] - r.positions[k]
        side = sign * np.array([-ahead[1], ahead[0]]) / max(np.hypot(*ahead), 1e-9)
        return r.positions[k + 2] + side * 0.5 * (cfg.detour_block_m + cfg.replan_m)

    # Where the route does not double back on itself: nothing ahead lies beside the place carried to, and the
    # route never comes back to where the robot was (a route out to a landmark and back needs that ground).
    k, sign = next((k, sign) for k in range(len(r.nodes) - 3) for sign in (1.0, -1.0)
                   if np.hypot(*(r.positions[k:k + cfg.relocalise_ahead + 1] - aside_of(k, sign)).T).min()
                   > cfg.detour_block_m
                   and np.hypot(*(r.positions[k + 3:] - r.positions[k]).T).min() > 2 * cfg.detour_block_m)
    f.current = k
    f.relocate(r.positions[k + 2], 10.0, came_from=r.positions[k])  # carried on along the route
    assert not f.blocked and f.plans == 1
    aside, was = aside_of(k, sign), r.positions[k].copy()
    f.current = k
    f.relocate(aside, 20.0, came_from=was)
    assert f.blocked and f.plans == 2 and "planning around" in " ".join(f.events)
    near = set(np.flatnonzero(np.hypot(*(f.node_positions - was).T) <= cfg.detour_block_m).tolist())
    assert all(u in near or v in near for u, v in f.blocked)
    assert not set(f.route.nodes) & (near - set(np.flatnonzero(
        np.hypot(*(f.node_positions - aside).T) <= cfg.detour_block_m).tolist()))


def test_relocalised_onto_ground_the_route_passes_twice_it_takes_the_first_pass(env_and_task):
    """On a route out to a landmark and back, a robot carried a short way is put on the way out, not on the way back
    beside it (which would count a landmark it never reached as passed), both by a GPS jump and by drift."""
    from kiterunner.navigation.follower import RouteState

    policy, _ = _started(env_and_task)
    f, r = policy.follower, policy.follower.route
    idx = list(range(6)) + list(range(4, -1, -1))  # out to route node 5 (a landmark) and back
    side = np.array([0.0, 1.0])
    back = r.positions[0] + np.array([[8.0 * k, 0.0] for k in idx])  # nodes 8 m apart, as on the parks' lanes
    back[6:] += 1.5 * side  # the way back runs 1.5 m beside the way out
    f.route = RouteState([r.nodes[i] for i in idx], back, [r.headings[i] for i in idx], r.images[idx],
                         [5, len(idx) - 1], [None, None])
    f.current, f.passed = 1, 0
    f.relocate(back[2] + 1.4 * side, 10.0, came_from=back[1])  # a little nearer the way back's node
    assert f.current == 2 and f.passed == 0 and f.route.landmark_index == [5, len(idx) - 1]
    f.current = 1
    f.localise(None, (*(back[3] + 1.4 * side), 0.0), True, 11.0)  # by GPS, far from the localised node
    assert f.current == 3 and f.passed == 0


def test_a_short_carry_relocalises_no_further_along_the_route_than_it_was_carried(env_and_task):
    """On a route out to a landmark and back whose way back runs nearer the spot a robot is carried to than the way
    out does, a 2 m carry stays on the way out (before the landmark); a carry as long as the way to the landmark
    may put it there."""
    from kiterunner.navigation.follower import RouteState

    policy, _ = _started(env_and_task)
    f, r = policy.follower, policy.follower.route
    origin = r.positions[0]
    out = [origin + np.array([8.0 * k, 0.0]) for k in range(6)]  # the landmark is route node 5
    back = [origin + np.array([8.0 * k + 4.0, 0.5]) for k in range(4, -1, -1)]  # between the way out's nodes
    pos = np.array(out + back)
    idx = list(range(6)) + list(range(4, -1, -1))
    f.route = RouteState([r.nodes[i] for i in idx], pos, [r.headings[i] for i in idx], r.images[idx],
                         [5, len(pos) - 1], [None, None])
    f.current, f.passed = 1, 0
    to = origin + np.array([12.0, 0.5])  # on the way back's node 9, 4 m from the way out's nodes
    assert np.argmin(np.hypot(*(pos - to).T)) == 9
    f.relocate(to, 10.0, came_from=origin + np.array([10.0, 0.0]))
    assert f.current in (1, 2) and f.passed == 0
    f.relocate(out[5], 20.0, came_from=out[2] - np.array([4.0, 0.0]))  # carried 20 m on, to the landmark
    assert f.current == 5 and f.passed == 1


def test_a_plan_starts_from_the_nearest_node_joined_to_the_landmarks(env_and_task):
    """A robot beside a graph node that the exploration left unjoined plans from the nearest node of the graph that
    holds the landmarks' best matches, not from that node (whose route would be itself, every landmark 'at' it)."""
    from scipy import sparse

    policy, _ = _started(env_and_task)
    f = policy.follower
    cut = f.route.nodes[len(f.route.nodes) // 2]
    adj = sparse.lil_matrix(f.adjacency)
    adj[cut, :] = 0
    adj[:, cut] = 0
    f.adjacency, f._free_components = sparse.csr_matrix(adj), None
    f.plan(f.node_positions[cut], 30.0)
    r = f.route
    assert cut not in r.nodes and len(r.nodes) > 1
    assert [r.nodes[k] for k in r.landmark_index[-1:]] != [cut]


def test_blocked_edges_that_cut_the_robot_off_from_a_landmark_are_lifted(env_and_task):
    """Blocks that leave the start no way to the nodes that look like a landmark would make the route visit
    look-alikes within reach (a drive once "arrived" far from its goal): a replan lifts them; a caller that has
    just blocked edges (strict) gets NoRouteError instead, and keeps its route."""
    from kiterunner.graph.route import NoRouteError

    policy, _ = _started(env_and_task)
    f = policy.follower
    xy = f.route.positions[0].copy()
    free = (list(f.route.nodes), list(f.route.landmark_index))
    start = f.route.nodes[0]
    rows = f.adjacency.tocsr()
    boxed = {tuple(sorted((start, int(v)))) for v in rows.indices[rows.indptr[start]:rows.indptr[start + 1]]}
    assert f._cut_off(start, list(range(len(f.landmarks)))) == []
    f.blocked = set(boxed)
    assert f._cut_off(start, list(range(len(f.landmarks))))
    with pytest.raises(NoRouteError, match="cut the robot off"):
        f.plan(xy, 5.0, strict=True)
    assert f.blocked == boxed
    f.plan(xy, 6.0)
    assert not f.blocked and "lifting all" in " ".join(f.events)
    assert (list(f.route.nodes), list(f.route.landmark_index)) == free
    f.blocked = {next(iter(boxed))}  # one edge of several: the start still reaches everything
    if len(boxed) > 1:
        assert f._cut_off(start, list(range(len(f.landmarks)))) == []
    # Reachable but only through look-alikes below the calibrated threshold: lifted too.
    f._cut_off = lambda start, columns: []
    f.blocked = set(boxed)
    f.plan(xy, 7.0)
    assert not f.blocked and (list(f.route.nodes), list(f.route.landmark_index)) == free


def _views_seeing(f, place: np.ndarray, j: int, score: float) -> tuple[np.ndarray, np.ndarray]:
    """(node of each image, similarity [K, n]) where every view looking at `place` (within 30 degrees) scores
    `score` for landmark j and every other view -1."""
    node_of = np.concatenate([[u] * len(f.graph.image_headings(u)) for u in range(len(f.graph))])
    headings = np.concatenate([f.graph.image_headings(u) for u in range(len(f.graph))])
    to_place = place - f.node_positions[node_of]
    bearing = np.arctan2(to_place[:, 1], to_place[:, 0])
    sees = np.abs((bearing - headings + np.pi) % (2 * np.pi) - np.pi) <= np.radians(30)
    sims = np.full((len(node_of), len(f.landmarks)), -1.0)
    sims[:, j] = np.where(sees & (np.hypot(*to_place.T) > 1.0), score, -1.0)
    return node_of, sims


def test_a_landmark_is_approached_where_the_views_around_its_node_locate_it(env_and_task):
    """The views of the nodes around a landmark's matched node that match it vote for where it is: a place further
    than approach_beyond_m from the node makes the node nearest it the landmark's, and the route goes on there; a
    place near the node leaves it."""
    from dataclasses import replace

    policy, o = _started(env_and_task)
    f = policy.follower
    default = f.config
    # The voters (nodes within approach_radius_m of v) all stand on v's side of a place near their edge, so their
    # cones locate it a few metres short, towards v: a smaller approach_beyond_m keeps the located place beyond it
    # whatever node the route matched.
    cfg = f.config = replace(default, approach_beyond_m=3.0)
    j = len(f.landmarks) - 1
    # The node the route matched to the last landmark, before any approach moved it (no views: no approach).
    f.view_similarity = None
    f.plan(f.route.positions[0], 4.0)
    v = f.route.nodes[-1]
    d = np.hypot(*(f.node_positions - f.node_positions[v]).T)
    window = np.flatnonzero((d > cfg.approach_beyond_m + 2.0) & (d < cfg.approach_radius_m - 2.0))
    far = int(window[np.argmax(d[window])])
    f.view_similarity = _views_seeing(f, f.node_positions[far], j, float(f.similarity[v, j]) + 0.1)
    u, place = f._approach_node(v, j)
    gap = np.hypot(*(f.node_positions[u] - f.node_positions[far]))
    assert u != v and gap <= 0.5 * d[far]  # (4 views a node: the located place is a few metres off)
    assert np.hypot(*(place - f.node_positions[far])) <= 0.5 * d[far]
    f.plan(f.route.positions[0], 5.0)
    assert f.route.nodes[-1] == u and f.route.nodes[f.route.landmark_index[-1]] == u
    assert np.array_equal(f.route.landmark_places[-1], place)
    from scipy.sparse.csgraph import dijkstra

    marks = f.route.landmark_index
    leg = f.route.nodes[marks[-2]:marks[-1] + 1]  # from the landmark before: straight there, not out and back from v
    driven = sum(f.adjacency[a, b] for a, b in zip(leg[:-1], leg[1:]))
    assert driven == pytest.approx(dijkstra(f.adjacency, indices=leg[0])[u])
    cfg = f.config = default
    near = int(np.flatnonzero((d > 1.5) & (d < cfg.approach_beyond_m - 2.0))[0])
    f.view_similarity = _views_seeing(f, f.node_positions[near], j, float(f.similarity[v, j]) + 0.1)
    u, place = f._approach_node(v, j)
    assert u == v and np.hypot(*(place - f.node_positions[near])) < cfg.approach_beyond_m
    f.view_similarity = _views_seeing(f, f.node_positions[near], j, -1.0)  # no view matches it
    assert f._approach_node(v, j) == (v, None)


def _facing(xy: np.ndarray, heading: float, metres: float) -> tuple[float, float, float]:
    """A pose `metres` before xy (negative: past it), driving along `heading` towards it."""
    return (*(np.asarray(xy) - metres * np.array([math.cos(heading), math.sin(heading)])), heading)


def test_a_landmark_is_passed_at_its_node_by_gps_not_when_the_localiser_reaches_it(env_and_task):
    """With a fix, a landmark counts as passed (and the last as arrived at) only once its node is within
    landmark_reach_m, or within landmark_pass_m (arrive_m) and abeam or behind; until then the localised node stays
    before it, so the subgoal and the Global Planner's goal are the landmark's node. Without a fix, the localiser's
    index and the distance head decide."""
    import torch

    policy, _ = _started(env_and_task, approach_radius_m=0.0)  # the route ends at the matched nodes
    f, r = policy.follower, policy.follower.route
    cfg = f.config
    first = r.landmark_index[0]
    assert len(r.landmark_index) >= 2 and first >= 1
    r.images = torch.arange(len(r.nodes), dtype=torch.float32)[:, None]  # each node's "image" is its index
    f.distance_fn = lambda context, goals, loc: (goals[:, 0] - first).abs()  # the localiser: "at the landmark"
    context = torch.zeros(1, 1)
    f.current = first - 1
    h = 0.3
    short = _facing(r.positions[first], h, 0.8 * cfg.landmark_pass_m)  # the node ahead, not yet reached
    assert 0.8 * cfg.landmark_pass_m > cfg.landmark_reach_m
    f.localise(context, short, True, 0.0)
    assert f.passed == 0 and f.current == first - 1 and f.subgoal_index() == first
    assert np.allclose(f.point_ahead(1000.0), r.positions[first])
    f.localise(context, _facing(r.positions[first], h, -0.8 * cfg.landmark_pass_m), True, 1.0)  # just past it
    assert f.passed == 1 and f.current >= first
    assert not np.allclose(f.point_ahead(1000.0), r.positions[first])
    f.distance_fn = None
    while len(r.landmark_index) > 1:  # on to the last landmark through the others' nodes
        f.current = r.landmark_index[0] - 1
        f.localise(None, (*r.positions[r.landmark_index[0]], h), True, 2.0)
    last = r.positions[-1]
    approach = 0.5 * (cfg.landmark_reach_m + cfg.arrive_m)
    assert not f.arrived(_facing(last, h, approach), True)  # still ahead, beyond the reach radius
    assert f.arrived(_facing(last, h, -approach), True)  # abeam or behind
    assert f.arrived(_facing(last, h + 2.0, 0.9 * cfg.landmark_reach_m), True)  # within reach, any bearing
    assert not f.arrived(_facing(last, h, -1.1 * cfg.arrive_m), True)
    # Without a fix: the distance head on the last node.
    f.distance_fn, f.current = (lambda context, goals, loc: goals[:, 0]), f.last_index
    f.last_distances = {f.last_index: cfg.arrive_frames + 1.0}
    assert not f.arrived(_facing(last, h, 0.0), False)
    f.last_distances = {f.last_index: cfg.arrive_frames}
    assert f.arrived(_facing(last, h, 100.0), False)


def test_a_landmark_is_reached_near_where_its_views_place_it_before_its_node(env_and_task):
    """A landmark whose views place it beside its node counts as passed once GPS puts the robot within
    landmark_place_m of that place (the last as arrived at within arrive_place_m), though the node is still ahead
    beyond its reach; landmark_place_m 0 turns this off."""
    policy, _ = _started(env_and_task, approach_radius_m=0.0)
    f, r = policy.follower, policy.follower.route
    cfg = f.config
    first, h = r.landmark_index[0], 0.3
    ahead = np.array([math.cos(h), math.sin(h)])
    r.landmark_places = [r.positions[k] - 2.0 * ahead for k in r.landmark_index]  # each 2 m short of its node
    f.current = first - 1
    before = _facing(r.positions[first], h, cfg.landmark_place_m + 2.0 - 0.5)  # node ahead, 0.5 m inside the place's
    assert np.hypot(*(r.positions[first] - before[:2])) > cfg.landmark_pass_m
    far = _facing(r.positions[first], h, cfg.landmark_place_m + 2.0 + 0.5)
    f.localise(None, far, True, 0.0)
    assert f.passed == 0
    f.localise(None, before, True, 1.0)
    assert f.passed == 1 and f.current >= first
    f.route.landmark_index, f.route.landmark_places = r.landmark_index[-1:], r.landmark_places[-1:]
    last = r.positions[r.landmark_index[0]]
    assert not f.arrived(_facing(last, h, cfg.arrive_place_m + 2.0 + 0.5), True)  # the stop: arrive_place_m
    assert f.arrived(_facing(last, h, cfg.arrive_place_m + 2.0 - 0.5), True)
    off = _started(env_and_task, approach_radius_m=0.0, landmark_place_m=0.0)[0].follower
    off.route.landmark_places = [off.route.positions[k] - 2.0 * ahead for k in off.route.landmark_index]
    off.current = off.route.landmark_index[0] - 1
    off.localise(None, _facing(off.route.positions[off.route.landmark_index[0]], h, cfg.landmark_place_m + 1.5),
                 True, 0.0)
    assert off.passed == 0


def test_without_a_fix_the_localiser_passes_a_landmark(env_and_task):
    import torch

    policy, _ = _started(env_and_task)
    f, r = policy.follower, policy.follower.route
    first = r.landmark_index[0]
    r.images = torch.arange(len(r.nodes), dtype=torch.float32)[:, None]
    f.distance_fn = lambda context, goals, loc: (goals[:, 0] - first).abs()
    f.current = first - 1
    f.localise(torch.zeros(1, 1), _facing(r.positions[first], 0.0, 50.0), False, 0.0)
    assert f.current == first and f.passed == 1


def _observation_at(policy, o, xy, dt: float) -> Observation:
    lon, lat = policy._gps_to_map.transform(*xy, direction="INVERSE")
    return Observation(o.rgb, np.array([lat, lon, 1.0]), o.heading, o.time + dt)


def test_the_last_landmark_seen_as_well_as_its_node_sees_it_ends_the_drive(env_and_task):
    """Once carried back from the last stretch, within view_m of the last landmark's node by GPS, every earlier
    landmark passed, camera views matching the landmark's words view_ratio times as well as the node's own views on
    view_cycles planning cycles in a row are arrival; before such a carry, fewer cycles, a poorer match in between,
    leaving the reach, or an earlier landmark still to pass are not."""
    policy, _ = _started(env_and_task, landmark_place_m=0.0, arrive_place_m=0.0)  # (4 m off may be at its place)
    f, r = policy.follower, policy.follower.route
    last = (*(r.positions[-1] + np.array([0.5 * f.config.view_m, 0.0])), 0.0)
    assert len(r.landmark_index) > 1 and f.last_landmark_in_reach(last, True) is None  # earlier landmarks first
    while len(r.landmark_index) > 1:
        f.current = r.landmark_index[0]
        f.localise(None, (*r.positions[f.current], 0.0), True, 0.0)
    node_s = float(f.similarity[r.nodes[-1], len(f.landmarks) - 1])
    far = (*(r.positions[-1] + np.array([2.0 * f.config.view_m, 0.0])), 0.0)
    assert f.last_landmark_in_reach(last, True) is None  # not carried back yet: it drives on to the node
    f.relocate(r.positions[-2], 39.0, came_from=np.array(far[:2]))  # carried from further off: nothing changes
    assert not f.view_armed and f.last_landmark_in_reach(last, True) is None
    f.relocate(r.positions[-2], 40.0, came_from=np.array(last[:2]))  # carried back from near the last landmark
    assert f.view_armed and "carried back from near the last landmark" in f.events[-2]
    assert f.last_landmark_in_reach(last, True) == (f.landmarks[-1], pytest.approx(node_s))
    assert f.last_landmark_in_reach(far, True) is None and f.last_landmark_in_reach(last, False) is None
    good = f.config.view_ratio * node_s
    n = f.config.view_cycles
    assert n > 1
    for k in range(n - 1):  # matching cycles, one short of enough, then a poorer one: the count starts again
        f.see_last_landmark(good + 0.01, node_s, 10.0 + k)
    f.see_last_landmark(good - 0.02, node_s, 10.0 + n)
    assert not f.arrived(last, True)
    for k in range(n - 1):
        f.see_last_landmark(good + 0.01, node_s, 20.0 + k)
    assert not f.arrived(last, True) and f.last_landmark_in_reach(far, True) is None  # out of reach: starts again too
    for k in range(n):
        assert not f.arrived(last, True)
        f.see_last_landmark(good + 0.01, node_s, 30.0 + k)
    assert f.arrived(last, True) and "sees the last landmark" in f.events[-1]
    assert f.last_landmark_in_reach(last, True) is None  # asked once, not every cycle after


def test_policy_compares_its_view_with_the_last_landmark_when_near_it(env_and_task, monkeypatch):
    policy, o = _started(env_and_task)
    f = policy.follower
    monkeypatch.setattr(f, "last_landmark_in_reach", lambda pose, fix_ok: (f.landmarks[-1], 0.3))
    asked = []
    monkeypatch.setattr(policy, "_view_similarity", lambda rgb, words: asked.append(words) or 0.2)
    assert not policy.act(Observation(o.rgb, o.gps, o.heading, o.time + 0.5)).done
    black = Observation(np.zeros_like(o.rgb), o.gps, o.heading, o.time + 1.0)
    policy.act(black)  # nothing to compare on a black frame
    assert asked == [f.landmarks[-1]]
    monkeypatch.setattr(policy, "_view_similarity", lambda rgb, words: asked.append(words) or 0.4)
    monkeypatch.setattr(f.route, "landmark_index", f.route.landmark_index[-1:])
    n = f.config.view_cycles
    monkeypatch.setattr(policy, "_stuck", lambda: False)  # the same frame again and again is not being stuck here
    done = [policy.act(Observation(o.rgb, o.gps, o.heading, o.time + 1.5 + 0.5 * k)).done for k in range(n)]
    assert done == [False] * (n - 1) + [True]


def test_view_similarity_is_the_matchers_cosine_of_the_frame_and_the_words(env_and_task):
    from kiterunner.language.factory import load_matcher

    env, obs, task = env_and_task
    policy = make_policy("gp-only", seed=0, **FAST)
    policy.reset(task)
    rgb = np.asarray(obs["rgb"])
    want = float(load_matcher("kite").similarity([rgb], ["a red telephone box"])[0, 0])
    assert policy._view_similarity(rgb, "a red telephone box") == pytest.approx(want, abs=1e-5)


def test_policy_refuses_a_map_that_does_not_overlap_the_graph(env_and_task, tmp_path):
    from kiterunner.geo import GeoFrame, write_rgb_geotiff

    _, _, task = env_and_task
    far = GeoFrame(52.52, 13.40, 50.0, 50.0)  # Berlin, not the park
    ortho = write_rgb_geotiff(tmp_path / "elsewhere.tif", np.full((100, 100, 3), 100, np.uint8), far, 0.5)
    policy = make_policy("kiterunner", **FAST)
    with pytest.raises(KiterunnerError, match="do not overlap"):
        policy.reset(NavigationTask(task.instruction, task.graph_dir, ortho))


def test_short_trials_of_every_method_end_to_end(small_park):
    cfg, out, assets = small_park
    for name in policy_names():
        records = run_trials(small_config(methods=(name,), time_factor=0.3, time_margin_s=8.0), assets, name, [0],
                             progress=False)
        (r,) = records
        assert r["status"] == "ok", r.get("traceback")
        assert r["method"] == name and r["planning_cycles"] > 0 and r["path_length_m"] >= 0
        assert r["execution_time_s"] > 0 and len(r["path"]) >= 2 and r["landmarks"] == len(assets.tasks[0].phrases)
        for e in r["intervention_events"]:  # a collision says what was hit
            assert (e["kind"] == "collision") == ("with" in e)
            assert e.get("with", "static") in {"static", "pedestrian", "vehicle", "terrain", "boundary"}


def test_an_unmatched_instruction_is_recorded_as_a_crashed_trial(small_park):
    cfg, out, assets = small_park
    bad = assets.tasks[0]
    assets_bad = type(assets)(assets.folder, assets.graph_dir, assets.orthophoto,
                              [type(bad)(**{**bad.__dict__, "instruction": "Drive to the helicopter pad."})])
    (r,) = run_trials(small_config(), assets_bad, "gp-only", [0], progress=False)
    assert r["status"] == "crashed" and "helicopter pad" in r["reason"] and not r["success"]


def test_evaluation_resumes_without_repeating_a_trial(small_park):
    cfg, out, _ = small_park
    run_evaluation(small_config(trials=1, time_factor=0.2, time_margin_s=5.0), out, progress=False)
    first = read_records(out)
    assert len(first) == 1
    # An interrupted writer left half a line behind: it is ignored and the next record stands alone.
    with open(out / "trials.jsonl", "a") as f:
        f.write('{"method": "gp-only", "kind": "struct')
    run_evaluation(small_config(trials=2, time_factor=0.2, time_margin_s=5.0), out, progress=False)
    records = read_records(out)
    assert [r["trial"] for r in records] == [0, 1]
    assert records[0] == first[0]
    assert (out / "table1.md").is_file() and (out / "table2.md").is_file() and (out / "box_plots.png").is_file()
    assert json.loads((out / "summary.json").read_text())
    # The trials ran in the world whose agents wait for the robot, and say so; a resume in the other world (its
    # trials could not be paired with these) is refused before anything runs.
    assert all(r["agents_yield"] is True for r in records)
    with pytest.raises(ConfigError, match="agents_yield=True"):
        run_evaluation(small_config(trials=3, agents_yield=False), out, progress=False)
    assert len(read_records(out)) == 2
    with pytest.raises(ConfigError, match="agents_yield"):
        small_config(agents_yield="yes")


def test_a_trial_whose_start_time_puts_an_agent_on_the_start_waits_for_it_to_pass(env_and_task):
    """A vehicle or pedestrian standing on the start at the trial's random start time made the reset refuse the
    start (the trial was recorded as crashed, for every method alike); the start now waits until it has passed."""
    from kiterunner.evaluation.navigation import free_start_time

    env, _, _ = env_and_task
    sim = env.sim
    assert sim.agent_kinds, "the test park has moving agents"
    x, y, _ = sim.agent_poses(5.0)[0]
    assert sim.collides(x, y, 5.0) is not None
    t = free_start_time(sim, x, y, 5.0)
    assert 5.0 < t <= 5.0 + 120.0 and sim.collides(x, y, t) is None
    free = next((px, py) for px, py in ((10.0, 10.0), (20.0, 30.0), (35.0, 35.0), (50.0, 15.0))
                if sim.collides(px, py, 5.0) is None)
    assert free_start_time(sim, *free, 5.0) == 5.0


def test_record_writer_survives_a_torn_line(tmp_path):
    path = tmp_path / "trials.jsonl"
    path.write_text('{"a": 1}\n{"b"')
    RecordWriter(path).write({"method": "m", "kind": "k", "park_seed": 1, "task": 0, "trial": 0})
    lines = path.read_text().splitlines()
    assert lines[-1].startswith('{"method"') and lines[1] == '{"b"'


def test_trials_run_as_ray_tasks_on_a_local_ray(small_park, tmp_path):
    """`--ray-address local`: the lockstep groups run as Ray tasks and their records land in the driver's folder."""
    pytest.importorskip("ray", reason="Ray is not installed (pip install 'kiterunner[ray]')")
    import shutil

    from kiterunner.outputs import prepare_output_dir

    _, src, _ = small_park
    out = prepare_output_dir(tmp_path / "ray", "navigation eval")
    shutil.copytree(src / "parks", out / "parks")  # the park's assets are made once (a worker would rebuild them)
    cfg = small_config(trials=2, workers=2, time_factor=0.2, time_margin_s=5.0)
    records = run_evaluation(cfg, out, ray_address="local", progress=False)
    assert sorted(r["trial"] for r in records) == [0, 1] and all(r["status"] == "ok" for r in records)
    assert len(read_records(out)) == 2


def test_an_evaluation_worker_ends_when_its_parent_is_killed(tmp_path):
    import subprocess
    import sys
    import time

    script = tmp_path / "parent.py"
    script.write_text(
        "import multiprocessing as mp, os, time\n"
        "from kiterunner.evaluation.navigation import _exit_with_parent\n"
        "def child(parent):\n"
        "    _exit_with_parent(parent, 0.1)\n"
        "    time.sleep(60)\n"
        "if __name__ == '__main__':\n"
        "    p = mp.get_context('spawn').Process(target=child, args=(os.getpid(),))\n"
        "    p.start()\n"
        "    print(p.pid, flush=True)\n"
        "    time.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    parent.kill()  # SIGKILL: no handler of the parent runs
    parent.wait()

    def alive(pid: int) -> bool:
        try:
            with open(f"/proc/{pid}/status") as f:
                return "\tZ" not in next(line for line in f if line.startswith("State:"))
        except FileNotFoundError:
            return False

    deadline = time.time() + 10
    while alive(child) and time.time() < deadline:
        time.sleep(0.1)
    assert not alive(child)


def test_policies_and_planners_never_import_the_simulator():
    """The wall that keeps the numbers honest: every module of the policies' packages (their command-line modules
    aside, which sit above the harness) and every registered policy, built, load no kiterunner.world module."""
    import subprocess
    import sys

    code = (
        "import importlib, pkgutil, sys\n"
        "import kiterunner\n"
        "for pkg in ('navigation', 'baselines', 'global_planner', 'local_planner', 'language', 'graph', 'clearance'):\n"
        "    mod = importlib.import_module('kiterunner.' + pkg)\n"
        "    for info in pkgutil.walk_packages(mod.__path__, mod.__name__ + '.'):\n"
        "        if not info.name.endswith('.cli'):\n"
        "            importlib.import_module(info.name)\n"
        "from kiterunner.navigation import make_policy, policy_names\n"
        "for name in policy_names():\n"
        "    make_policy(name)\n"
        "bad = sorted(m for m in sys.modules if m.startswith('kiterunner.world') or m.startswith('kiterunner.evaluation'))\n"
        "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)


def test_policy_side_commands_never_import_the_evaluation():
    """The planners' and policies' command modules are part of the wall too: a command that scores a part against
    the simulator (gp eval, lp eval) is registered by the evaluation, not imported by the part."""
    import ast

    import kiterunner

    root = Path(kiterunner.__file__).parent
    offenders = []
    for pkg in ("navigation", "baselines", "global_planner", "local_planner", "language", "graph", "clearance"):
        for path in sorted((root / pkg).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                names = ([node.module or ""] if isinstance(node, ast.ImportFrom)
                         else [a.name for a in node.names] if isinstance(node, ast.Import) else [])
                offenders += [f"{path.relative_to(root)}: {n}" for n in names if n.startswith("kiterunner.evaluation")]
    assert not offenders, offenders
