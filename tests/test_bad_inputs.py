"""Hostile or bad input, through the real command line: a non-zero exit with one line on stderr naming the problem,
never a traceback, and nothing that was there before changed (nor anything new written) (issue: hardening)."""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch

from kiterunner.cli import main
from kiterunner.data.visualnav import TRAJ_DATA, Trajectory, write_trajectory
from kiterunner.geo import GeoFrame, write_geotiff, write_rgb_geotiff
from kiterunner.global_planner.config import GlobalPlannerConfig
from kiterunner.global_planner.model import TraversabilityUNet
from kiterunner.outputs import MARKER

FRAME = GeoFrame(48.137, 11.575, 8.0, 8.0)
STATS = {"mean": [0.5, 0.5, 0.5], "std": [0.25, 0.25, 0.25]}
TINY_GP = GlobalPlannerConfig(base_channels=4, levels=2, path_hidden=8, tile_px=64, tile_overlap_px=8)


# --- tiny inputs ---------------------------------------------------------------------------------------------------


def _ortho(path: Path, resolution_m: float = 0.2) -> Path:
    side = FRAME.raster_shape(resolution_m)[0]
    return write_rgb_geotiff(path, np.full((side, side, 3), 100, np.uint8), FRAME, resolution_m)


def _nan_ortho(path: Path) -> Path:
    return write_geotiff(path, np.full((3, 8, 8), np.nan, np.float32), FRAME.transform(1.0), FRAME.crs)


def _poison(weights: Path) -> None:
    from safetensors.torch import load_file, save_file

    state = load_file(str(weights))
    first = sorted(k for k, v in state.items() if v.is_floating_point())[0]
    state[first] = torch.full_like(state[first], float("nan"))
    save_file(state, str(weights))


def _gp_checkpoint(path: Path, stats: dict = STATS, poison: bool = False) -> Path:
    torch.manual_seed(0)
    TraversabilityUNet(TINY_GP).save_pretrained(path, stats)
    if poison:
        _poison(path / "model.safetensors")
    return path


def _kite_matcher(path: Path, poison: bool = False) -> Path:
    from kiterunner.language.matching_kite import KiteMatcher, KiteMatcherConfig

    torch.manual_seed(0)
    KiteMatcher(KiteMatcherConfig(image_size=16, channels=(4, 8))).save_pretrained(path)
    if poison:
        _poison(path / "model.safetensors")
    return path


def _trajectory(name: str, extras: dict | None = None, T: int = 3) -> Trajectory:
    return Trajectory(name=name, positions=np.stack([np.arange(T, dtype=float), np.zeros(T)], axis=1),
                      yaws=np.zeros(T), images=[np.full((8, 8, 3), 120, np.uint8)] * T, extras=extras)


def _dataset(root: Path, **extras) -> Path:
    write_trajectory(root, _trajectory("drive_0", extras))
    return root


def _graph(folder: Path) -> Path:
    from kiterunner.graph.graph import TopologicalGraph

    g = TopologicalGraph(FRAME.utm_epsg, folder)
    rng = np.random.default_rng(0)
    for k in range(3):
        e, n = FRAME.local_to_utm(2.0 * k, 4.0)
        i = g.add_node((float(e), float(n)), None, 0.0)
        g.add_image(i, rng.integers(0, 255, (16, 16, 3), dtype=np.uint8))
        if k:
            g.add_edge(k - 1, k, "traversal")
    g.save()
    return folder


def _edit_graph(folder: Path, edit: Callable[[dict], None]) -> Path:
    path = folder / "graph.json"
    raw = json.loads(path.read_text())
    edit(raw)
    path.write_text(json.dumps(raw))
    return folder


def _marked(folder: Path, purpose: str) -> Path:
    folder.mkdir(parents=True)
    (folder / MARKER).write_text(json.dumps({"purpose": purpose}))
    return folder


# --- the cases: (argv, words the error must contain), built in a fresh folder ------------------------------------

Case = Callable[[Path], tuple[list[str], str]]


def _predict(t: Path, *extra: str, ortho: Callable[[Path], Path] = _ortho, checkpoint: Path | None = None) -> list[str]:
    ortho_path = ortho(t / "ortho.tif")
    ck = checkpoint if checkpoint is not None else _gp_checkpoint(t / "ck")
    return ["gp", "predict", str(ortho_path), "--checkpoint", str(ck), *extra]


def _route(t: Path, graph: Path, matcher: Path | None = None) -> list[str]:
    matcher = matcher if matcher is not None else _kite_matcher(t / "m")
    return ["route", "--graph", str(graph), "--matcher-path", str(matcher), "--landmarks", "a bench",
            "--min-score", "-1"]


def _delete_images(folder: Path) -> Path:
    for p in (folder / "images").iterdir():
        p.unlink()
    return folder


def _set_node(key: str, value) -> Callable[[dict], None]:
    def edit(raw: dict) -> None:
        raw["nodes"][1][key] = value

    return edit


def _nan_pickle(key: str) -> Callable[[Path], Path]:
    def make(root: Path) -> Path:
        _dataset(root)
        path = root / "drive_0" / TRAJ_DATA
        data = pickle.loads(path.read_bytes())
        data[key] = np.asarray(data[key], dtype=float)
        data[key][1] = np.inf if key == "yaw" else np.nan
        path.write_bytes(pickle.dumps(data))
        return root

    return make


def _train_resume(t: Path, config_text: str) -> list[str]:
    run = _marked(t / "run", "gp train")
    (run / "config.json").write_text(config_text)
    data = _dataset(t / "ds", map="maps/a/ortho.tif", park={"seed": 3})
    return ["gp", "train", "--data", str(data), "--out", str(run), "--steps", "1"]


def _collected(folder: Path, **settings) -> Path:
    _marked(folder, "visualnav dataset")
    saved = {"structured": {"size_m": 200.0, "image_size": 96, "per_park": 8, **settings}}
    (folder / "collection.json").write_text(json.dumps(saved))
    return folder


CASES: dict[str, Case] = {
    # data loss
    "predict out is the input": lambda t: (_predict(t, "--out", str(t / "." / "ortho.tif"), "--overwrite"),
                                           "is the input"),
    "predict out exists": lambda t: (_predict(t, "--out", str(_ortho(t / "old.tif"))), "pass --overwrite"),
    "predict png is the input": lambda t: (_predict(t, "--out", str(t / "p.tif"), "--png", str(t / "ortho.tif"),
                                                    "--overwrite"), "is the input"),
    "collect resume, other settings": lambda t: (
        ["data", "collect", "--kind", "structured", "--seeds", "0", "--out", str(_collected(t / "ds")),
         "--image-size", "64", "--per-park", "2"],
        "image_size 96 there, 64 now; per_park 8 there, 2 now"),
    "collect other kind, other image size": lambda t: (
        ["data", "collect", "--kind", "unstructured", "--seeds", "0", "--out", str(_collected(t / "ds")),
         "--image-size", "64"], "image_size 96 there, 64 now"),
    # tracebacks
    "render resolution 0": lambda t: (["world", "render", "--kind", "structured", "--seed", "0", "--out",
                                       str(t / "w"), "--resolution", "0"], "--resolution must be a positive"),
    "render resolution -1": lambda t: (["world", "render", "--kind", "structured", "--seed", "0", "--out",
                                        str(t / "w"), "--resolution", "-1"], "--resolution must be a positive"),
    "render fpv size 0": lambda t: (["world", "render", "--kind", "structured", "--seed", "0", "--out",
                                     str(t / "w"), "--fpv-size", "0"], "--fpv-size must be within"),
    "predict threads 0": lambda t: (_predict(t, "--out", str(t / "p.tif"), "--threads", "0"),
                                    "--threads must be at least 1"),
    "eval threads 0": lambda t: (["gp", "eval", "--kind", "structured", "--seeds", "1000", "--threads", "0"],
                                 "--threads must be at least 1"),
    "predict out under missing folder": lambda t: (_predict(t, "--out", str(t / "no" / "p.tif")), "does not exist"),
    "predict out is a folder": lambda t: (_predict(t, "--out", str(t)), "is a folder"),
    "predict png is a folder": lambda t: (_predict(t, "--out", str(t / "p.tif"), "--png", str(t)), "is a folder"),
    "predict png under missing folder": lambda t: (_predict(t, "--out", str(t / "p.tif"), "--png",
                                                            str(t / "no" / "o.png")), "does not exist"),
    "checkpoint stats of wrong shape": lambda t: (
        _predict(t, "--out", str(t / "p.tif"), checkpoint=_gp_checkpoint(t / "ck", {"mean": [0.5], "std": [0.2]})),
        "'mean' must be 3 finite numbers"),
    "train resume, corrupt config.json": lambda t: (_train_resume(t, "{not json"), "config.json is corrupt"),
    # `data info` on a side file whose events is not a list: see test_data_info_reports_bad_side_files
    "graph build gps rows of two": lambda t: (
        ["graph", "build", "--data", str(_dataset(t / "ds", gps=[[48.1, 11.5]] * 3)), "--out", str(t / "g")],
        "rows of 3 numbers"),
    "route images deleted": lambda t: (_route(t, _delete_images(_graph(t / "g"))), "node images of the graph"),
    "route node of one coordinate": lambda t: (_route(t, _edit_graph(_graph(t / "g"), _set_node("utm", [1.0]))),
                                               "node 1 utm must be 2 numbers"),
    "route image outside the folder": lambda t: (
        _route(t, _edit_graph(_graph(t / "g"), _set_node("images", ["../../etc/passwd"]))), "outside the graph"),
    "route absolute image path": lambda t: (
        _route(t, _edit_graph(_graph(t / "g"), _set_node("images", ["/etc/passwd"]))), "outside the graph"),
    "route png under missing folder": lambda t: (_route(t, _graph(t / "g")) + ["--png", str(t / "no" / "r.png")],
                                                 "does not exist"),
    "graph draw png on a folder": lambda t: (["graph", "draw", str(_graph(t / "g")), "--png", str(t)], "is a folder"),
    "collect seeds 0-400000000": lambda t: (["data", "collect", "--kind", "structured", "--seeds", "0-400000000",
                                             "--out", str(t / "ds")], "at most 100000"),
    # garbage accepted
    "gp weights NaN": lambda t: (_predict(t, "--out", str(t / "p.tif"),
                                          checkpoint=_gp_checkpoint(t / "ck", poison=True)), "NaN or infinite weights"),
    "kite matcher weights NaN": lambda t: (_route(t, _graph(t / "g"), _kite_matcher(t / "m", poison=True)),
                                           "NaN or infinite weights"),
    "gp stats std 0": lambda t: (_predict(t, "--out", str(t / "p.tif"), checkpoint=_gp_checkpoint(
        t / "ck", {"mean": [0.5] * 3, "std": [0.2, 0.0, 0.2]})), "'std' must be > 0"),
    "all-NaN orthophoto": lambda t: (_predict(t, "--out", str(t / "p.tif"), ortho=_nan_ortho),
                                     "every pixel is no-data"),
    "route NaN node coordinate": lambda t: (
        _route(t, _edit_graph(_graph(t / "g"), _set_node("utm", [float("nan"), 1.0]))), "must be a finite number"),
    "raster much coarser than the model": lambda t: (
        _predict(t, "--out", str(t / "p.tif"), ortho=lambda p: _ortho(p, 2.0)), "too coarse"),
    "train on held-out parks": lambda t: (
        ["gp", "train", "--data", str(_dataset(t / "ds", map="maps/a/ortho.tif", park={"seed": 1000})), "--out",
         str(t / "run")], "held-out parks"),
    "seed range 5-2": lambda t: (["data", "collect", "--kind", "structured", "--seeds", "5-2", "--out", str(t / "ds")],
                                 "5 is greater than 2"),
    "eval seed range 5-2": lambda t: (["gp", "eval", "--kind", "structured", "--seeds", "5-2"], "5 is greater than 2"),
    "collect with an unknown expert field": lambda t: (
        ["data", "collect", "--kind", "structured", "--seeds", "0", "--out", str(t / "ds"), "--expert", "bumps=0"],
        "--expert has unknown keys ['bumps']"),
    "collect with an expert field out of range": lambda t: (
        ["data", "collect", "--kind", "structured", "--seeds", "0", "--out", str(t / "ds"), "--expert",
         "close_passes_per_drive=-1"], "must be within 0-50"),
    "collect with an expert override without a value": lambda t: (
        ["data", "collect", "--kind", "structured", "--seeds", "0", "--out", str(t / "ds"), "--expert",
         "close_passes_per_drive"], "--expert needs KEY=VALUE"),
    "gp train with an unknown config key": lambda t: (
        ["gp", "train", "--data", str(t), "--out", str(t / "run"), "--set", "depth=3"], "--set has unknown keys"),
    "lp eval on training parks": lambda t: (
        ["lp", "eval", "--data", str(_dataset(t / "ds", park={"kind": "structured", "seed": 3}))], "training parks"),
    "lp eval with a non-numeric park seed": lambda t: (
        ["lp", "eval", "--data", str(_dataset(t / "ds", park={"kind": "structured", "seed": "three"}))],
        "integer seed"),
    "lp train on held-out parks": lambda t: (
        ["lp", "train", "--data", str(_dataset(t / "ds", park={"kind": "structured", "seed": 1001})), "--out",
         str(t / "run"), "--steps", "1"], "held-out parks"),
    "lp eval with GPS rows of two values": lambda t: (
        ["lp", "eval", "--data", str(_dataset(t / "ds", park={"kind": "structured", "seed": 1000},
                                              geo_frame=GeoFrame(48.137, 11.575, 50.0, 50.0).to_dict(),
                                              gps=[[48.1, 11.5]] * 3)), "--on-error",
         "raise"], "rows of [lat, lon, valid]"),
    "lp viz negative goal steps": lambda t: (
        ["lp", "viz", "--data", str(_dataset(t / "ds")), "--trajectory", "drive_0", "--frame", "0",
         "--goal-steps", "-4", "--out", str(t / "v.png")], "--goal-steps must be a positive"),
}


def _snapshot(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
            for p in sorted(root.rglob("*"))}


def _check_refused(rc: int, err: str, words: str) -> None:
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("kiterunner: warning: ")]
    assert len(lines) == 1 and lines[0].startswith("kiterunner: error: "), err
    assert words in lines[0], err


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input_is_refused_in_one_line(name, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv, words = CASES[name](tmp_path)
    before = _snapshot(tmp_path)
    capsys.readouterr()
    rc = main(argv)
    _check_refused(rc, capsys.readouterr().err, words)
    assert _snapshot(tmp_path) == before  # nothing changed, nothing new (no empty marked folders either)


def test_output_geotiffs_are_ordinary_files(tmp_path):
    ck = _gp_checkpoint(tmp_path / "ck")
    ortho = _ortho(tmp_path / "ortho.tif")
    assert ortho.stat().st_mode & 0o777 == 0o644
    assert main(["gp", "predict", str(ortho), "--checkpoint", str(ck), "--out", str(tmp_path / "p.tif")]) == 0
    assert (tmp_path / "p.tif").stat().st_mode & 0o777 == 0o644
    assert main(["gp", "predict", str(ortho), "--checkpoint", str(ck), "--out", str(tmp_path / "p.tif"),
                 "--overwrite"]) == 0


def test_nan_pixels_of_a_float_orthophoto_are_no_data(tmp_path):
    import rasterio

    data = np.full((3, 40, 40), 0.4, np.float32)
    data[:, :, :20] = np.nan
    ortho = write_geotiff(tmp_path / "ortho.tif", data, FRAME.transform(0.2), FRAME.crs)
    ck = _gp_checkpoint(tmp_path / "ck")
    assert main(["gp", "predict", str(ortho), "--checkpoint", str(ck), "--out", str(tmp_path / "p.tif"), "--png",
                 str(tmp_path / "o.png")]) == 0
    with rasterio.open(tmp_path / "p.tif") as src:
        prob = src.read(1)
    assert np.isfinite(prob).all() and (prob[:, :20] == 0).all() and (prob[:, 20:] > 0).all()


@pytest.mark.parametrize("make, words", [
    (lambda root: _dataset(root, events=7), "'events' must be a list"),
    (_nan_pickle("position"), "positions must be finite"),
    (_nan_pickle("yaw"), "yaw must be finite"),
])
def test_data_info_reports_bad_side_files(tmp_path, capsys, make, words):
    root = make(tmp_path / "ds")
    before = _snapshot(tmp_path)
    with pytest.warns(UserWarning, match=words):
        assert main(["data", "info", str(root)]) == 0
    out = capsys.readouterr()
    assert "0 trajectories" in out.out and "skipped drive_0: " in out.out and words in out.out
    assert "Traceback" not in out.err
    assert _snapshot(tmp_path) == before


def test_invalid_mujoco_gl_is_named(tmp_path):
    env = {**os.environ, "MUJOCO_GL": "vulkan"}
    proc = subprocess.run([sys.executable, "-m", "kiterunner.cli", "world", "render", "--kind", "structured",
                           "--seed", "0", "--out", str(tmp_path / "w")], env=env, capture_output=True, text=True,
                          timeout=120)
    _check_refused(proc.returncode, proc.stderr, "MUJOCO_GL='vulkan'")
    assert not (tmp_path / "w").exists()


def test_every_checkpoint_loader_refuses_non_finite_weights(tmp_path):
    from kiterunner.errors import CheckpointError
    from kiterunner.language.matching import MatcherError
    from kiterunner.language.matching_kite import KiteMatcher
    from kiterunner.local_planner.config import LocalPlannerConfig
    from kiterunner.local_planner.model import ActionNormaliser, LocalPlanner

    lp_config = LocalPlannerConfig(image_size=16, context_size=2, context_stride=1, horizon=8, waypoint_stride=1,
                                   max_goal_steps=6, max_distance=6, cnn_channels=(8, 16), encoding_dim=32,
                                   fusion_layers=1, fusion_heads=2, unet_dims=(16, 32), unet_groups=8,
                                   timestep_embedding_dim=16, diffusion_train_steps=10)
    LocalPlanner(lp_config, ActionNormaliser(0.2, (0.0, -0.3), (0.4, 0.3))).save_pretrained(tmp_path / "lp")
    gp, kite = _gp_checkpoint(tmp_path / "gp"), _kite_matcher(tmp_path / "kite")
    for folder, load, error in ((tmp_path / "lp", LocalPlanner.from_pretrained, CheckpointError),
                                (gp, TraversabilityUNet.from_pretrained, CheckpointError),
                                (kite, KiteMatcher.from_pretrained, MatcherError)):
        load(folder)  # loads while finite
        _poison(folder / "model.safetensors")
        with pytest.raises(error, match="NaN or infinite weights"):
            load(folder)


def test_warnings_print_as_one_line_without_source(capsys):
    import warnings

    with pytest.raises(SystemExit):
        main(["--help"])
    assert warnings.formatwarning(UserWarning("no splits"), UserWarning, "x.py", 3) == "kiterunner: warning: no splits\n"
