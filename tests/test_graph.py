import json

import numpy as np
import pytest

from kiterunner.errors import ConfigError
from kiterunner.geo import GeoFrame, write_geotiff
from kiterunner.graph.build import GraphBuildConfig, GraphBuilder, Sample, build_from_visualnav, subsample_by_travel
from kiterunner.graph.draw import draw_graph
from kiterunner.graph.graph import GraphError, TopologicalGraph
from kiterunner.graph.similarity import max_over_images, similarity_matrix
from kiterunner.language.matching_kite import KiteMatcher, KiteMatcherConfig

FRAME = GeoFrame(48.137, 11.575, 40.0, 40.0)


def _image(seed):
    """A smooth image (JPEG keeps it close) that differs by seed."""
    base = np.random.default_rng(seed).integers(40, 200, 3)
    ramp = np.linspace(0, 50, 24)[:, None, None]
    return np.broadcast_to(base + ramp, (24, 24, 3)).astype(np.uint8)


def _utm(x, y):
    e, n = FRAME.local_to_utm(x, y)
    return float(e), float(n)


def _small_graph(folder):
    g = TopologicalGraph(FRAME.utm_epsg, folder, {"note": "test"})
    for k in range(4):
        i = g.add_node(_utm(5 + 3 * k, 5), FRAME.local_to_wgs84(5 + 3 * k, 5), 0.1 * k)
        for h in range(2):
            g.add_image(i, _image(10 * k + h))
    for k in range(3):
        g.add_edge(k, k + 1, "traversal")
    g.add_edge(0, 2, "proximity")
    g.save()
    return g


def test_save_load_round_trip(tmp_path):
    g = _small_graph(tmp_path / "g")
    h = TopologicalGraph.load(tmp_path / "g")
    assert h.crs_epsg == g.crs_epsg and h.meta == g.meta and len(h) == 4
    np.testing.assert_allclose(h.positions(), g.positions(), atol=1e-3)
    assert sorted(h.nx.edges(data="kind")) == sorted(g.nx.edges(data="kind"))
    assert h.nx.edges[0, 1]["length_m"] == pytest.approx(3.0, abs=1e-3)
    assert h.node(2).images == g.node(2).images
    assert np.abs(h.load_images(1)[0].astype(int) - _image(10).astype(int)).mean() < 4  # JPEG
    # Saving into another folder carries the images along.
    h.save(tmp_path / "copy")
    k = TopologicalGraph.load(tmp_path / "copy")
    assert len(k.image_paths()) == 8 and all(p.exists() for _, p in k.image_paths())
    raw = json.loads((tmp_path / "g" / "graph.json").read_text())
    assert raw["format"] == "kiterunner-topological-graph" and raw["crs"] == f"EPSG:{FRAME.utm_epsg}"


@pytest.mark.parametrize("change, message", [
    (lambda r: r.update(version=99), "version"),
    (lambda r: r.update(format="other"), "not a kiterunner"),
    (lambda r: r["edges"].append({"u": 0, "v": 17, "length_m": 1.0, "kind": "traversal"}), "outside"),
    (lambda r: r["nodes"][1].update(id=5), "ids"),
    (lambda r: r["edges"][0].update(kind="teleport"), "edge kind"),
])
def test_load_rejects_bad_files(tmp_path, change, message):
    _small_graph(tmp_path / "g")
    path = tmp_path / "g" / "graph.json"
    raw = json.loads(path.read_text())
    change(raw)
    path.write_text(json.dumps(raw))
    with pytest.raises(GraphError, match=message):
        TopologicalGraph.load(tmp_path / "g")


def test_load_missing_and_corrupt(tmp_path):
    with pytest.raises(GraphError, match="no graph.json"):
        TopologicalGraph.load(tmp_path)
    (tmp_path / "graph.json").write_text("{not json")
    with pytest.raises(GraphError, match="not valid JSON"):
        TopologicalGraph.load(tmp_path)


def test_builder_merges_crossing_passes_and_adds_proximity_edges(tmp_path):
    cfg = GraphBuildConfig(node_spacing_m=3.0, merge_radius_m=1.5, proximity_radius_m=4.0, images_per_node=2)
    b = GraphBuilder(FRAME.utm_epsg, tmp_path, cfg)

    def samples(points):
        return [Sample(_utm(x, y), None, 0.0, lambda: [_image(0), _image(1), _image(2)]) for x, y in points]

    b.add_pass(samples([(5, 20), (8, 20), (11, 20), (14, 20)]), 0)  # east along y = 20
    b.add_pass(samples([(11.5, 11), (11.5, 14), (11.2, 17), (11.3, 20.4), (11.5, 23)]), 1)  # north, crossing (11, 20)
    b.add_pass(samples([(20, 5), (23, 5)]), 2)  # far away, separate
    g = b.finish()
    assert len(g) == 4 + 4 + 2  # (11.3, 20.4) merged into (11, 20)
    assert g.nx.has_edge(2, 6) and g.nx.edges[2, 6]["kind"] == "traversal"  # pass 1 continues through node 2
    assert all(len(g.node(i).images) == 2 for i in range(len(g)))
    kinds = {d["kind"] for _, _, d in g.nx.edges(data=True)}
    assert kinds == {"traversal", "proximity"}
    pos = g.positions()
    for u, v, d in g.nx.edges(data=True):
        if d["kind"] == "proximity":
            assert np.linalg.norm(pos[u] - pos[v]) <= 4.0
    assert not any(g.nx.has_edge(u, 8) for u in range(8))  # nothing within 4 m of the far pass
    assert TopologicalGraph.load(tmp_path).nx.number_of_edges() == g.nx.number_of_edges()


def test_build_config_and_subsampling():
    assert subsample_by_travel(np.array([0, 1, 2, 3.1, 4, 6.2, 6.3]), 3.0) == [0, 3, 5]
    with pytest.raises(ConfigError):
        GraphBuildConfig(merge_radius_m=5.0, node_spacing_m=3.0)
    with pytest.raises(ConfigError):
        GraphBuildConfig(images_per_node=0)


def test_build_from_visualnav_dataset_with_gps(tmp_path):
    from kiterunner.data.visualnav import Trajectory, write_trajectory

    t = np.arange(40)
    pos = np.stack([2.0 + 0.5 * t, np.full(40, 10.0)], axis=1)  # 19.5 m east at 0.5 m per frame
    lat, lon = FRAME.local_to_wgs84(pos[:, 0], pos[:, 1])
    gps = [[float(a), float(o), 1] for a, o in zip(lat, lon)]
    gps[20] = [float("nan"), float("nan"), 0]
    write_trajectory(tmp_path / "data", Trajectory("run0", pos, np.zeros(40), [_image(i) for i in t],
                                                   {"gps": gps, "geo_frame": FRAME.to_dict()}))
    g = build_from_visualnav(tmp_path / "data", tmp_path / "graph", GraphBuildConfig(images_per_node=3), progress=False)
    assert len(g) == 7  # a node every 3 m of 19.5 m
    np.testing.assert_allclose(g.positions()[:, 0] - g.positions()[0, 0], np.arange(7) * 3.0, atol=0.6)
    assert all(1 <= len(g.node(i).images) <= 3 for i in range(len(g)))
    assert all(g.nx.has_edge(i, i + 1) for i in range(6))
    with pytest.raises(Exception, match="GPS"):
        write_trajectory(tmp_path / "nogps", Trajectory("run0", pos, np.zeros(40), [_image(i) for i in t]))
        build_from_visualnav(tmp_path / "nogps", tmp_path / "graph2", progress=False)


def test_similarity_is_max_over_node_images_and_cached(tmp_path):
    g = _small_graph(tmp_path / "g")
    import torch

    torch.manual_seed(0)
    matcher = KiteMatcher(KiteMatcherConfig(image_size=16, channels=(4, 8)))
    texts = ["a red road post", "trees on a lawn", "a fountain"]
    S = similarity_matrix(g, matcher, texts)
    txt = matcher.encode_texts(texts)
    for i in range(len(g)):
        sims = matcher.encode_images(g.load_images(i)) @ txt.T
        np.testing.assert_allclose(S[i], sims.max(axis=0), atol=2e-3)  # fp16 cache
    cache = list((tmp_path / "g" / "embeddings").glob("*.npz"))
    assert len(cache) == 1 and cache[0].stem == matcher.matcher_id
    np.testing.assert_array_equal(similarity_matrix(g, matcher, texts), S)  # from the cache
    out = max_over_images(np.array([0, 0, 2]), np.array([[1.0], [3.0], [2.0]]), 3)
    assert out[:, 0].tolist() == [3.0, -np.inf, 2.0]


def test_draw_on_orthophoto(tmp_path):
    g = _small_graph(tmp_path / "g")
    ortho = tmp_path / "ortho.tif"
    write_geotiff(ortho, np.full((3, 80, 80), 90, np.uint8), FRAME.transform(0.5), FRAME.crs)
    png = draw_graph(g, ortho, tmp_path / "g.png", route=[0, 1, 2], landmark_nodes=[2], labels=["x"])
    from PIL import Image

    im = np.asarray(Image.open(png))
    assert im.shape == (80, 80, 3)
    assert (im != 90).any(axis=2).sum() > 20  # something was drawn
    r, c = int((40 - 5) / 0.5), int(11 / 0.5)  # node 2 at local (11, 5)
    assert tuple(im[r, c]) == (255, 30, 30)
    other = GeoFrame(-33.9, 151.2, 40.0, 40.0)
    write_geotiff(tmp_path / "far.tif", np.zeros((3, 80, 80), np.uint8), other.transform(0.5), other.crs)
    with pytest.raises(GraphError, match="EPSG"):
        draw_graph(g, tmp_path / "far.tif", tmp_path / "x.png")


def test_exploration_graph_of_a_small_park(tmp_path):
    from kiterunner.data.exploration import ExplorationConfig, explore_park
    from kiterunner.world import ParkConfig

    cfg = ExplorationConfig(node_spacing_m=4.0, lane_spacing_m=12.0, image_size=32, ortho_resolution_m=0.5)
    g = explore_park(ParkConfig(kind="structured", seed=1, size_m=60.0), tmp_path / "g", cfg, progress=False)
    h = TopologicalGraph.load(tmp_path / "g")
    assert len(h) == len(g) > 30
    assert all(len(h.node(i).images) == 4 for i in range(len(h)))
    assert h.load_images(0)[0].shape == (32, 32, 3)
    import networkx as nx

    assert max(len(c) for c in nx.connected_components(h.nx)) > 0.8 * len(h)
    pos = h.positions() - FRAME.__class__(48.137, 11.575, 60, 60).origin_utm
    assert (pos > -5).all() and (pos < 65).all()  # GPS positions inside the park (with GPS error)
    draw_graph(h, tmp_path / "g" / h.meta["orthophoto"], tmp_path / "g.png")
