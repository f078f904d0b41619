"""Evaluation figures: box plots and paths on the orthophoto, from small synthetic inputs."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from kiterunner.errors import ConfigError
from kiterunner.evaluation.figures import box_plots, paths_on_map


def _records():
    rng = np.random.default_rng(0)
    rs = []
    for kind in ("structured", "unstructured"):
        for method in ("kiterunner", "gnm"):
            for t in range(5):
                rs.append({"method": method, "kind": kind, "interventions": int(rng.integers(0, 5)),
                           "pe": None if t == 4 else float(rng.uniform(1.0, 2.0)),
                           "execution_time_s": float(rng.uniform(80, 200))})
    return rs


def test_box_plots_write_a_png(tmp_path):
    out = box_plots(_records(), tmp_path / "box.png", ["kiterunner", "gnm", "vint"])
    assert out == tmp_path / "box.png" and out.stat().st_size > 10_000
    with Image.open(out) as im:
        w, h = im.size
    assert 1500 <= w <= 2200 and 800 <= h <= 1200  # 3 columns x 2 kinds at 150 dpi


def test_paths_on_map_write_a_png(tmp_path):
    bg = np.zeros((64, 64, 3), np.uint8)
    bg[..., 1] = np.linspace(40, 200, 64, dtype=np.uint8)[None, :]
    route = np.array([[5.0, 5.0], [30.0, 10.0], [55.0, 50.0]])
    driven = route + np.array([[0.0, 1.0], [1.0, -1.0], [-1.0, 0.0]])
    out = paths_on_map(bg, 64.0, tmp_path / "map.png", reference=route,
                       paths={"kiterunner": [driven, driven + 1.0], "gnm": [driven - 2.0]},
                       landmarks=[(30.0, 10.0, "blue bench"), (55.0, 50.0, "fountain")],
                       interventions=[(20.0, 8.0)], start=(5.0, 5.0, 0.0))
    assert out.stat().st_size > 10_000
    with Image.open(out) as im:
        assert 800 <= im.size[0] <= 1300 and 800 <= im.size[1] <= 1300


def test_paths_on_map_refuses_bad_background(tmp_path):
    with pytest.raises(ConfigError, match="background_rgb"):
        paths_on_map(np.zeros((8, 8), np.uint8), 10.0, tmp_path / "x.png", paths={})
    with pytest.raises(ConfigError, match="extent_m"):
        paths_on_map(np.zeros((8, 8, 3), np.uint8), 0.0, tmp_path / "x.png", paths={})
