import itertools

import numpy as np
import pytest
from scipy import sparse
from scipy.sparse.csgraph import shortest_path

from kiterunner.errors import ConfigError
from kiterunner.graph.route import NoRouteError, RouteConfig, plan_route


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


@pytest.mark.parametrize("seed", range(12))
def test_planner_matches_exhaustive_search(seed):
    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(5, 9)), int(rng.integers(1, 4))
    adj = _random_graph(rng, n)
    S = rng.uniform(-0.2, 0.9, (n, k))
    beta = float(rng.choice([0.001, 0.01, 0.05]))
    start = int(rng.integers(n))
    plan = plan_route(adj, S, start, RouteConfig(beta=beta))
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


def test_order_is_honoured_against_a_greedy_shortcut():
    # Chain 0-1-2-3-4; landmark A is best at node 4, landmark B at node 1: the route must go to 4 and back to 1.
    n = 5
    w = np.ones(n - 1)
    u, v = np.arange(n - 1), np.arange(1, n)
    adj = sparse.csr_matrix((np.r_[w, w], (np.r_[u, v], np.r_[v, u])), shape=(n, n))
    S = np.zeros((n, 2))
    S[4, 0], S[1, 1] = 1.0, 1.0
    plan = plan_route(adj, S, 0, RouteConfig(beta=0.01))
    assert plan.landmark_nodes == [4, 1]
    assert plan.path == [0, 1, 2, 3, 4, 3, 2, 1]
    assert plan.length_m == pytest.approx(7.0)
    # A large beta makes detours not worth it: the best score within reach wins instead.
    far = plan_route(adj, S, 0, RouteConfig(beta=10.0))
    assert far.length_m < 7.0


def test_unreachable_nodes_are_never_matched():
    adj = sparse.csr_matrix((np.array([1.0, 1.0]), (np.array([0, 1]), np.array([1, 0]))), shape=(3, 3))
    S = np.array([[0.0], [0.1], [5.0]])  # node 2 scores best but is not connected
    plan = plan_route(adj, S, 0)
    assert plan.landmark_nodes == [1]


def test_errors():
    adj = sparse.csr_matrix(np.array([[0, 1.0], [1.0, 0]]))
    with pytest.raises(ConfigError):
        RouteConfig(beta=0)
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
    assert main(args + ["--landmarks", "a red road post; a fountain"]) == 0
    out = capsys.readouterr().out
    assert "'a red road post'" in out and "'a fountain'" in out and "route from node 2" in out
    assert Image.open(tmp_path / "route.png").size == (80, 80)
    assert main(args + ["--instruction", "go past the red road post and stop at the fountain"]) == 0
    assert "route from node 2" in capsys.readouterr().out
    assert main(["route", "--graph", str(tmp_path / "missing"), "--landmarks", "x"]) == 2
