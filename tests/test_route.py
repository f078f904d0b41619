import itertools

import numpy as np
import pytest
from scipy import sparse
from scipy.sparse.csgraph import shortest_path

from kiterunner.errors import ConfigError
from kiterunner.graph.route import (NoRouteError, RouteConfig, avoidance_penalty, matching_scores, neighbourhood_mean,
                                    plan_route)


def _random_graph(rng, n):
    """A random connected geometric graph: a spanning chain plus random extra edges, lengths = distances."""
    pts = rng.uniform(0, 50, (n, 2))
    edges = {(i, i + 1) for i in range(n - 1)}
    for _ in range(n):
        a, b = rng.choice(n, 2, replace=False)
        edges.add((min(a, b), max(a, b)))
    u, v = np.array(sorted(edges)).T
    w = np.linalg.norm(pts[u] - pts[v], axis=1)
    return sparse.csr_matrix((np.r_[w, w], (np.r_[u, v], np.r_[v, u])), shape=(n, n))


def _exhaustive(adj, S, start, beta):
    d = shortest_path(adj, directed=False)
    best, arg = -np.inf, None
    for seq in itertools.product(range(S.shape[0]), repeat=S.shape[1]):
        hops = (start,) + seq
        q = sum(S[v, j] for j, v in enumerate(seq)) - beta * sum(d[a, b] for a, b in zip(hops[:-1], hops[1:]))
        if q > best:
            best, arg = q, seq
    return best, arg


@pytest.mark.parametrize("scores,hops", [("cosine", 0), ("zscore", 0), ("softmax", 0), ("cosine", 2), ("zscore", 1)])
@pytest.mark.parametrize("seed", range(6))
def test_planner_matches_exhaustive_search(seed, scores, hops):
    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(5, 9)), int(rng.integers(1, 4))
    adj = _random_graph(rng, n)
    raw = rng.uniform(-0.2, 0.9, (n, k))
    beta = float(rng.choice([0.001, 0.01, 0.05]))
    start = int(rng.integers(n))
    cfg = RouteConfig(beta=beta, scores=scores, temperature=0.1, neighbourhood_hops=hops)
    plan = plan_route(adj, raw, start, cfg)
    S = matching_scores(raw, cfg, adj)  # Q is maximised over the matching scores M
    best, _ = _exhaustive(adj, S, start, beta)
    assert plan.value == pytest.approx(best, abs=1e-9)
    # The returned sequence achieves that value, and the path is a walk through it in order.
    d = shortest_path(adj, directed=False)
    hops = [start, *plan.landmark_nodes]
    q = sum(S[v, j] for j, v in enumerate(plan.landmark_nodes)) - beta * sum(d[a, b] for a, b in zip(hops[:-1], hops[1:]))
    assert q == pytest.approx(best, abs=1e-9)
    assert plan.path[0] == start and plan.path[-1] == plan.landmark_nodes[-1]
    dense = adj.toarray()
    assert all(dense[a, b] > 0 for a, b in zip(plan.path[:-1], plan.path[1:]))
    assert plan.length_m == pytest.approx(sum(dense[a, b] for a, b in zip(plan.path[:-1], plan.path[1:])))
    assert plan.length_m == pytest.approx(sum(d[a, b] for a, b in zip(hops[:-1], hops[1:])))
    pos = 0
    for v in plan.landmark_nodes:  # landmarks are visited in the instruction's order
        pos = plan.path.index(v, pos)
    assert plan.landmark_scores == [raw[v, j] for j, v in enumerate(plan.landmark_nodes)]


def test_matching_scores():
    rng = np.random.default_rng(0)
    S = rng.uniform(-0.1, 0.5, (40, 3))
    S[7, :] = -np.inf  # a node without images
    np.testing.assert_array_equal(matching_scores(S, RouteConfig(scores="cosine", neighbourhood_hops=0)), S)
    ok = np.isfinite(S[:, 0])
    z = matching_scores(S, RouteConfig(scores="zscore", neighbourhood_hops=0))
    np.testing.assert_allclose(z[ok].mean(axis=0), 0, atol=1e-9)
    np.testing.assert_allclose(z[ok].std(axis=0), 1, atol=1e-9)
    p = matching_scores(S, RouteConfig(scores="softmax", temperature=0.05, neighbourhood_hops=0))
    np.testing.assert_allclose(p[ok].sum(axis=0), 1, atol=1e-9)
    for m in (z, p):
        assert np.all(m[7] == -np.inf)
        # A per-landmark rescaling: each landmark's ranking of the nodes is kept.
        np.testing.assert_array_equal(np.argsort(m[ok], axis=0), np.argsort(S[ok], axis=0))
    # A lower temperature concentrates the probability on the best node.
    assert matching_scores(S, RouteConfig(scores="softmax", temperature=0.01, neighbourhood_hops=0))[ok].max(axis=0).min() > p[ok].max(axis=0).min()
    # z-scores do not depend on a text's typical cosine or spread: an affine change of a column leaves them alone.
    shifted = S * np.array([1.0, 0.2, 3.0]) + np.array([0.0, 0.3, -0.1])
    np.testing.assert_allclose(matching_scores(shifted, RouteConfig(scores="zscore", neighbourhood_hops=0))[ok], z[ok],
                               atol=1e-9)


def _chain(n):
    u = np.arange(n - 1)
    return sparse.csr_matrix((np.ones(2 * (n - 1)), (np.r_[u, u + 1], np.r_[u + 1, u])), shape=(n, n))


def test_neighbourhood_mean():
    adj = _chain(6)
    S = np.array([[0.0, 1.0], [1.0, 1.0], [2.0, 1.0], [3.0, 1.0], [-np.inf, -np.inf], [5.0, 1.0]])
    np.testing.assert_array_equal(neighbourhood_mean(adj, S, 0), S)
    m1 = neighbourhood_mean(adj, S, 1)
    # Node 0: {0, 1}; node 3: {2, 3} (node 4 has no images); node 4 itself: {3, 5}.
    np.testing.assert_allclose(m1[:, 0], [0.5, 1.0, 2.0, 2.5, 4.0, 5.0])
    np.testing.assert_allclose(m1[:, 1], 1.0)
    np.testing.assert_allclose(neighbourhood_mean(adj, S, 2)[0, 0], 1.0)  # {0, 1, 2}
    # The neighbourhood operator is kept per graph content: a changed graph gets its own.
    longer = _chain(7)
    assert neighbourhood_mean(longer, np.arange(7.0)[:, None], 1)[5, 0] == pytest.approx(5.0)
    np.testing.assert_allclose(neighbourhood_mean(adj, S, 1), m1)
    lonely = sparse.csr_matrix((2, 2))
    assert np.all(neighbourhood_mean(lonely, np.array([[-np.inf], [0.3]]), 3)[0] == -np.inf)
    with pytest.raises(ConfigError, match="adjacency"):
        matching_scores(S, RouteConfig(neighbourhood_hops=1))


def test_neighbourhood_prefers_the_landmarks_surroundings_to_a_lone_far_view():
    # Chain 0..20: nodes 3-7 all see the landmark (node 5 is at it); node 15 alone sees it best, from far.
    S = np.full((21, 1), 0.1)
    S[3:8, 0] = [0.3, 0.35, 0.36, 0.35, 0.3]
    S[15, 0] = 0.4
    adj = _chain(21)
    raw, near = (RouteConfig(scores="cosine", beta=1e-4, neighbourhood_hops=h) for h in (0, 2))
    assert plan_route(adj, S, 10, raw).landmark_nodes == [15]
    assert plan_route(adj, S, 10, near).landmark_nodes == [5]


def test_peak_weight_keeps_a_lone_strong_match_the_mean_dilutes():
    # Chain 0..20: node 15 alone sees a small landmark (0.6), on a sparse stretch whose neighbours see nothing;
    # nodes 3-7 see something else half-alike (0.3) all around. The 2-hop mean puts the landmark at node 5; the
    # node's own S blended back in keeps the lone peak.
    S = np.full((21, 1), 0.1)
    S[3:8, 0] = 0.3
    S[15, 0] = 0.6
    adj = _chain(21)
    mean, blend = (RouteConfig(scores="cosine", beta=1e-4, neighbourhood_hops=2, peak_weight=w) for w in (0.0, 0.5))
    assert plan_route(adj, S, 10, mean).landmark_nodes == [5]
    assert plan_route(adj, S, 10, blend).landmark_nodes == [15]
    # A landmark to avoid is located the same way: its full charge falls on the lone peak with the blend.
    assert np.argmax(avoidance_penalty(S, 0.2, 100.0, adj, hops=2)) == 5
    assert np.argmax(avoidance_penalty(S, 0.2, 100.0, adj, hops=2, peak_weight=0.5)) == 15
    # The blend is w S + (1 - w) mean; w = 1 is the node's own S; a node without images keeps its neighbours' mean.
    S[4, 0] = -np.inf
    m = neighbourhood_mean(adj, S, 2)
    blended = matching_scores(S, RouteConfig(scores="cosine", neighbourhood_hops=2, peak_weight=0.25), adj)
    np.testing.assert_allclose(blended[15], 0.25 * 0.6 + 0.75 * m[15])
    np.testing.assert_allclose(blended[4], m[4])
    own = matching_scores(S, RouteConfig(scores="cosine", neighbourhood_hops=2, peak_weight=1.0), adj)
    np.testing.assert_allclose(np.delete(own, 4), np.delete(S, 4))
    lonely = sparse.csr_matrix((2, 2))
    lone = matching_scores(np.array([[-np.inf], [0.3]]), RouteConfig(scores="cosine", peak_weight=1.0), lonely)
    assert lone[0] == -np.inf


def test_zscore_lets_distinctive_evidence_win_over_a_high_baseline():
    # Chain 0-1-2 of 1 m edges; one landmark. Node 2 stands out by 0.1 of cosine, 2 m away: at 0.2 per metre the
    # cosine score stays at the start, while in z-scores (std 0.045 here) the 0.1 is worth 2.2 and wins.
    adj = sparse.csr_matrix((np.ones(4), (np.array([0, 1, 1, 2]), np.array([1, 0, 2, 1]))), shape=(3, 3))
    S = np.array([[0.30], [0.31], [0.40]])
    assert plan_route(adj, S, 0, RouteConfig(scores="cosine", beta=0.2, neighbourhood_hops=0)).landmark_nodes == [0]
    assert plan_route(adj, S, 0, RouteConfig(beta=0.2, scores="zscore", neighbourhood_hops=0)).landmark_nodes == [2]


def test_order_is_honoured_against_a_greedy_shortcut():
    # Chain 0-1-2-3-4; landmark A is best at node 4, landmark B at node 1: the route must go to 4 and back to 1.
    n = 5
    w = np.ones(n - 1)
    u, v = np.arange(n - 1), np.arange(1, n)
    adj = sparse.csr_matrix((np.r_[w, w], (np.r_[u, v], np.r_[v, u])), shape=(n, n))
    S = np.zeros((n, 2))
    S[4, 0], S[1, 1] = 1.0, 1.0
    plan = plan_route(adj, S, 0, RouteConfig(scores="cosine", beta=0.01, neighbourhood_hops=0))
    assert plan.landmark_nodes == [4, 1]
    assert plan.path == [0, 1, 2, 3, 4, 3, 2, 1]
    assert plan.length_m == pytest.approx(7.0)
    # A large beta makes detours not worth it: the best score within reach wins instead.
    far = plan_route(adj, S, 0, RouteConfig(scores="cosine", beta=10.0, neighbourhood_hops=0))
    assert far.length_m < 7.0


def test_unreachable_nodes_are_never_matched():
    adj = sparse.csr_matrix((np.array([1.0, 1.0]), (np.array([0, 1]), np.array([1, 0]))), shape=(3, 3))
    S = np.array([[0.0], [0.1], [5.0]])  # node 2 scores best but is not connected
    plan = plan_route(adj, S, 0, RouteConfig(scores="cosine", neighbourhood_hops=0))
    assert plan.landmark_nodes == [1]


def test_errors():
    adj = sparse.csr_matrix(np.array([[0, 1.0], [1.0, 0]]))
    with pytest.raises(ConfigError):
        RouteConfig(beta=0)
    with pytest.raises(ConfigError, match="scores"):
        RouteConfig(scores="rank")
    with pytest.raises(ConfigError, match="temperature"):
        RouteConfig(scores="softmax", temperature=0.0)
    with pytest.raises(ConfigError, match="neighbourhood_hops"):
        RouteConfig(neighbourhood_hops=-1)
    for bad in (-0.1, 1.5, float("nan"), "half"):
        with pytest.raises(ConfigError, match="peak_weight"):
            RouteConfig(peak_weight=bad)
    with pytest.raises(ConfigError):
        plan_route(adj, np.zeros((2, 1)), 5)
    with pytest.raises(ConfigError):
        plan_route(adj, np.zeros((3, 1)), 0)
    with pytest.raises(NoRouteError):
        plan_route(adj, np.full((2, 1), -np.inf), 0)


def test_route_cli_end_to_end(tmp_path, capsys):
    """`kiterunner route` on a small graph with a (tiny, untrained) kite matcher: prints and draws the route."""
    import torch
    from PIL import Image

    from kiterunner.cli import main
    from kiterunner.geo import GeoFrame, write_geotiff
    from kiterunner.graph.graph import TopologicalGraph
    from kiterunner.language.matching_kite import KiteMatcher, KiteMatcherConfig

    frame = GeoFrame(48.137, 11.575, 40.0, 40.0)
    g = TopologicalGraph(frame.utm_epsg, tmp_path / "g", {"orthophoto": "ortho.tif"})
    rng = np.random.default_rng(0)
    for k in range(6):
        e, n = frame.local_to_utm(5 + 5 * k, 20)
        i = g.add_node((float(e), float(n)), None, 0.0)
        g.add_image(i, rng.integers(0, 255, (16, 16, 3), dtype=np.uint8))
        if k:
            g.add_edge(k - 1, k, "traversal")
    g.save()
    write_geotiff(tmp_path / "g" / "ortho.tif", np.full((3, 80, 80), 90, np.uint8), frame.transform(0.5), frame.crs)
    torch.manual_seed(0)
    KiteMatcher(KiteMatcherConfig(image_size=16, channels=(4, 8))).save_pretrained(tmp_path / "m")
    args = ["route", "--graph", str(tmp_path / "g"), "--matcher-path", str(tmp_path / "m"), "--start", "2",
            "--png", str(tmp_path / "route.png")]
    # An untrained matcher scores every node low: by default the route is refused, naming the landmarks.
    assert main(args + ["--landmarks", "a red road post; a fountain"]) == 2
    err = capsys.readouterr().err
    assert "no node of the graph matches 'a red road post'" in err and "threshold" in err
    args += ["--min-score", "-1"]
    assert main(args + ["--landmarks", "a red road post; a fountain"]) == 0
    out = capsys.readouterr().out
    assert "'a red road post'" in out and "'a fountain'" in out and "route from node 2" in out
    assert Image.open(tmp_path / "route.png").size == (80, 80)
    assert main(args + ["--instruction", "go past the red road post and stop at the fountain"]) == 0
    assert "route from node 2" in capsys.readouterr().out
    assert main(args + ["--landmarks", "a fountain", "--hops", "2", "--peak-weight", "0.25"]) == 0
    assert "neighbourhood 2 hops, peak weight 0.25" in capsys.readouterr().out
    assert main(args + ["--landmarks", "a fountain", "--peak-weight", "2"]) == 2
    assert "peak_weight" in capsys.readouterr().err
    assert main(["route", "--graph", str(tmp_path / "missing"), "--landmarks", "x"]) == 2


def _chain_case(S):
    """A ParkCase on a 1 m chain 0..N-1 along x, one landmark per column at the node where its column peaks."""
    from kiterunner.evaluation.retrieval import ParkCase

    n = S.shape[0]
    adj = _chain(n)
    pos = np.stack([np.arange(n, dtype=float), np.zeros(n)], axis=1)
    truth = pos[S.argmax(axis=0)]
    texts = [f"landmark {j}" for j in range(S.shape[1])]
    return ParkCase(park="structured_s0900", kind="structured", positions=pos, adjacency=adj, truth=truth,
                    queries={"description": texts}, similarity={"description": S},
                    instructions=[(np.array([1, 0]), 0), (np.array([0, 1]), 5)])


def test_route_scoring_and_sweep():
    from kiterunner.evaluation.retrieval import score_retrieval, score_routes, sweep_route_configs, visits_in_order

    assert visits_in_order(np.array([[0, 0], [5, 0], [9, 0]]), np.array([[5, 0], [9, 0]]), 1.0)
    assert not visits_in_order(np.array([[0, 0], [5, 0], [9, 0]]), np.array([[9, 0], [5, 0]]), 1.0)
    S = np.full((30, 2), 0.2)
    S[25, 0], S[3, 1] = 0.5, 0.5  # landmark 0 far down the chain, landmark 1 near the start
    S[2, 0] = 0.45  # a near decoy for landmark 0
    case = _chain_case(S)
    retrieval, misses = score_retrieval(case, radius_m=1.0)
    assert retrieval == {"description": [True, True]} and misses == []
    raw = RouteConfig(scores="cosine", beta=1e-4, neighbourhood_hops=0)
    ordered, matched, ms = score_routes(case, raw, radius_m=1.0)
    assert ordered == [True, True] and matched == [True, True] and len(ms) == 2
    # A beta that makes 23 m worth more than 0.05 of cosine takes the decoy: the sweep shows it.
    steep = RouteConfig(scores="cosine", beta=0.01, neighbourhood_hops=0)
    rows = sweep_route_configs([case], [raw, steep], radius_m=1.0)
    assert [r["route_order_success"] for r in rows] == [1.0, 0.0]
    assert rows[0]["by_kind"] == {"structured": 1.0} and rows[0]["routes"] == 2


# --- landmarks to avoid --------------------------------------------------------------------------------------------

def _ring():
    """Nodes 0-5 on a ring of 10 m edges, plus a 2 m shortcut 0-3 through nothing: 0 to 3 is 2 m direct, 30 m
    either way round (via 1, 2 or via 5, 4)."""
    edges = [(0, 1, 10), (1, 2, 10), (2, 3, 10), (3, 4, 10), (4, 5, 10), (5, 0, 10)]
    u, v, w = (np.array(x) for x in zip(*edges))
    return sparse.csr_matrix((np.r_[w, w].astype(float), (np.r_[u, v], np.r_[v, u])), shape=(6, 6))


def test_avoidance_penalty_is_full_at_the_best_node_and_zero_at_the_threshold():
    A = np.array([[0.1, 0.5], [0.3, 0.2], [0.5, 0.1], [-np.inf, -np.inf]])
    p = avoidance_penalty(A, threshold=0.2, penalty_m=100.0)
    np.testing.assert_allclose(p, [100.0, 100 / 3, 100.0, 0.0])
    # a landmark no node matches above the threshold charges nothing
    np.testing.assert_array_equal(avoidance_penalty(np.full((3, 1), 0.1), 0.2, 100.0), 0.0)
    assert avoidance_penalty(np.zeros((3, 0)), 0.2, 100.0).shape == (3,)
    with pytest.raises(ConfigError, match="avoid_penalty_m"):
        RouteConfig(avoid_penalty_m=-1)


def test_route_goes_around_the_node_of_an_avoided_landmark_and_stops_at_the_last():
    adj = _ring()
    S = np.full((6, 1), 0.0)
    S[4, 0] = 0.9  # the one landmark, the stop: node 4; the short way from 0 is 0-5-4, the long one 0-1-2-3-4
    cfg = RouteConfig(scores="cosine", beta=1e-3, neighbourhood_hops=0)
    plain = plan_route(adj, S, 0, cfg)
    assert plain.path == [0, 5, 4] and plain.length_m == pytest.approx(20)
    A = np.zeros((6, 1))
    A[5, 0] = 0.8  # 'stay away from the fountain': the fountain looks like node 5
    penalty = avoidance_penalty(A, threshold=0.22, penalty_m=cfg.avoid_penalty_m)
    around = plan_route(adj, S, 0, cfg, penalty)
    assert around.path == [0, 1, 2, 3, 4] and around.length_m == pytest.approx(40)
    assert around.path[-1] == around.landmark_nodes[-1] == 4  # the route ends where the robot stops
    # the value counts the penalty as length: going through node 5 would cost beta * (20 + 300)
    assert around.value == pytest.approx(0.9 - 1e-3 * 40)
    # a penalty smaller than the detour does not force it
    cheap = plan_route(adj, S, 0, cfg, avoidance_penalty(A, 0.22, penalty_m=5.0))
    assert cheap.path == [0, 5, 4]
    with pytest.raises(ConfigError, match="node_penalty_m"):
        plan_route(adj, S, 0, cfg, np.full(6, -1.0))


@pytest.mark.parametrize("seed", range(4))
def test_planner_with_penalties_matches_exhaustive_search(seed):
    rng = np.random.default_rng(100 + seed)
    n, k = int(rng.integers(5, 8)), int(rng.integers(1, 3))
    adj = _random_graph(rng, n)
    raw = rng.uniform(-0.2, 0.9, (n, k))
    penalty = rng.uniform(0, 40, n) * (rng.random(n) < 0.5)
    cfg = RouteConfig(scores="cosine", beta=0.01, neighbourhood_hops=0)
    plan = plan_route(adj, raw, 0, cfg, penalty)
    penalised = adj.tocsr(copy=True)
    penalised.data = penalised.data + penalty[penalised.indices]
    d = shortest_path(penalised, directed=True)
    best = max(sum(raw[v, j] for j, v in enumerate(seq))
               - cfg.beta * sum(d[a, b] for a, b in zip((0, *seq)[:-1], seq))
               for seq in itertools.product(range(n), repeat=k))
    assert plan.value == pytest.approx(best, abs=1e-9)


def test_instruction_seam_penalises_avoided_landmarks_and_still_refuses_unmatched_ones():
    from kiterunner.errors import KiterunnerError
    from kiterunner.navigation.route import UnmatchedLandmarkError, route_for_landmarks

    adj = _ring()
    S = np.full((6, 1), 0.1)
    S[4, 0] = 0.9
    A = np.full((6, 1), 0.1)
    A[5, 0] = 0.8
    cfg = RouteConfig(scores="cosine", beta=1e-3, neighbourhood_hops=0)
    plain = route_for_landmarks(None, ["bench"], S, 0, cfg, adjacency=adj)
    assert plain.path == [0, 5, 4] and plain.avoid == [] and plain.avoid_penalty_m is None
    route = route_for_landmarks(None, ["bench"], S, 0, cfg, adjacency=adj, avoid=["fountain"], avoid_similarity=A)
    assert route.path == [0, 1, 2, 3, 4] and route.avoid == ["fountain"]
    assert route.avoid_penalty_m[5] == pytest.approx(cfg.avoid_penalty_m) and route.avoid_penalty_m[0] == 0
    with pytest.raises(KiterunnerError, match="landmark.*to avoid"):
        route_for_landmarks(None, ["bench"], S, 0, cfg, adjacency=adj, avoid=["fountain"])
    with pytest.raises(UnmatchedLandmarkError, match="'zebra'"):
        route_for_landmarks(None, ["zebra"], np.full((6, 1), 0.1), 0, cfg, adjacency=adj)
