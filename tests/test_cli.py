"""The command line: world render, data collect (with resume), and clear errors on bad input."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest

import kiterunner.world.gl as gl
from kiterunner.cli import main
from kiterunner.data.visualnav import VisualNavDataset
from kiterunner.errors import RendererUnavailable


def test_world_render_writes_everything(tmp_path, capsys):
    out = tmp_path / "park"
    assert main(["world", "render", "--kind", "unstructured", "--seed", "4", "--out", str(out), "--size", "60",
                 "--resolution", "0.25", "--fpv-size", "48"]) == 0
    for name in ("ortho.tif", "ortho.png", "satellite.tif", "traversability.tif", "park.json"):
        assert (out / name).exists(), name
    assert list(out.glob("fpv_*.png"))
    park = json.loads((out / "park.json").read_text())
    assert park["config"]["kind"] == "unstructured" and park["georeference"]["crs"].startswith("EPSG:326")
    for lm in park["landmarks"]:
        assert {"type", "description", "colour", "size", "x", "y"} <= set(lm)
    # Re-rendering into its own folder is fine.
    assert main(["world", "render", "--kind", "unstructured", "--seed", "4", "--out", str(out), "--size", "60",
                 "--resolution", "0.25", "--fpv-size", "48"]) == 0
    assert "written to" in capsys.readouterr().out


def test_unknown_kind_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["world", "render", "--kind", "desert", "--seed", "1", "--out", str(tmp_path / "x")])
    assert e.value.code == 2
    assert "invalid choice: 'desert'" in capsys.readouterr().err


@pytest.mark.parametrize("seeds", ["5-3", "a-b", "-1", "1,x"])
def test_bad_seed_range(tmp_path, capsys, seeds):
    assert main(["data", "collect", "--kind", "structured", "--seeds", seeds, "--out", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err
    assert "bad seed range" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("command", [
    ["world", "render", "--kind", "structured", "--seed", "1", "--size", "60"],
    ["data", "collect", "--kind", "structured", "--seeds", "0", "--size", "60"],
])
def test_folder_with_other_content_is_refused(tmp_path, capsys, command):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.txt").write_text("precious")
    assert main(command + ["--out", str(out)]) == 2
    assert "already holds other content" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["thesis.txt"]
    assert (out / "thesis.txt").read_text() == "precious"


def test_folder_of_another_command_is_refused(tmp_path, capsys):
    out = tmp_path / "d"
    assert main(["world", "render", "--kind", "structured", "--seed", "1", "--size", "60", "--resolution", "0.5",
                 "--out", str(out)]) == 0
    assert main(["data", "collect", "--kind", "structured", "--seeds", "0", "--size", "60", "--out", str(out)]) == 2
    assert "world render" in capsys.readouterr().err


def test_missing_renderer_library_names_the_package(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    monkeypatch.setattr(gl, "_available", lambda backend: False)
    with pytest.raises(RendererUnavailable, match="apt-get install libegl1"):
        gl.require_backend()
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    with pytest.raises(RendererUnavailable, match="libosmesa6"):
        gl.require_backend()


def test_data_collect_writes_a_readable_dataset_and_resumes(tmp_path):
    out = tmp_path / "ds"
    args = ["data", "collect", "--kind", "structured", "--seeds", "0-1", "--per-park", "2", "--size", "60",
            "--image-size", "32", "--out", str(out)]
    assert main(args) == 0
    ds = VisualNavDataset(out)
    assert len(ds) >= 3
    rec = ds[0]
    assert rec.load_image(0).shape == (32, 32, 3)
    assert rec.extras["park"]["kind"] == "structured" and len(rec.extras["gps"]) == rec.num_frames
    steps = np.linalg.norm(np.diff(rec.positions, axis=0), axis=1)
    assert steps.max() < 1.0  # recorded at a fixed rate while driving at walking speed
    train = VisualNavDataset(out, split="train")
    test = VisualNavDataset(out, split="test")
    assert sorted(train.names + test.names) == ds.names
    assert ds.data_config["kiterunner_structured"]["metric_waypoint_spacing"] > 0
    # Each park's UAV orthophoto and satellite map come with the data; the side file georeferences the positions.
    from kiterunner.geo import GeoFrame, read_geotiff

    ortho = read_geotiff(out / rec.extras["map"], bands=3)
    frame = GeoFrame.from_dict(rec.extras["geo_frame"])
    assert ortho.crs.to_epsg() == frame.utm_epsg and (out / "maps" / "structured_s0000" / "satellite.tif").exists()
    col, row = ortho.utm_to_pixel(*frame.local_to_utm(*rec.positions[0]))
    assert 0 <= col < ortho.cols and 0 <= row < ortho.rows

    # Resume: finished trajectories are not redone; a lost one is redone identically.
    stamps = {n: (out / n / "traj_data.pkl").stat().st_mtime_ns for n in ds.names}
    victim = ds.names[0]
    before = ds[victim].positions.copy()
    shutil.rmtree(out / victim)
    assert main(args) == 0
    again = VisualNavDataset(out)
    assert again.names == ds.names
    for n in ds.names:
        if n != victim:
            assert (out / n / "traj_data.pkl").stat().st_mtime_ns == stamps[n]
    np.testing.assert_allclose(again[victim].positions, before)


def test_data_info(tmp_path, capsys):
    out = tmp_path / "ds"
    assert main(["data", "collect", "--kind", "unstructured", "--seeds", "2", "--per-park", "1", "--size", "60",
                 "--image-size", "24", "--out", str(out)]) == 0
    assert main(["data", "info", str(out)]) == 0
    assert "trajectories" in capsys.readouterr().out


def test_an_unexpected_error_is_one_line_and_the_traceback_only_under_debug(monkeypatch, capsys):
    import kiterunner.cli as cli

    def boom(args):
        raise ZeroDivisionError("division by zero in a place nobody checked")

    monkeypatch.setattr(cli, "_cmd_data_info", boom)  # the parser is built by main, after this
    assert cli.main(["data", "info", "nowhere"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "kiterunner data info" in err[0] and "ZeroDivisionError" in err[0]
    assert "--debug" in err[0] and "Traceback" not in err[0]
    with pytest.raises(ZeroDivisionError):
        cli.main(["--debug", "data", "info", "nowhere"])


def test_a_collection_folder_may_hold_both_kinds_with_the_same_sizes(tmp_path):
    from kiterunner.data.collect import SETTINGS_FILE, CollectConfig, check_settings

    (tmp_path / SETTINGS_FILE).write_text(json.dumps({"structured": {"size_m": 200.0, "image_size": 96,
                                                                      "per_park": 8}}))
    check_settings(CollectConfig(kind="unstructured", seeds=(0,), per_park=3), tmp_path)  # the other kind: fine
    with pytest.raises(Exception, match="per_park 8 there, 3 now"):
        check_settings(CollectConfig(kind="structured", seeds=(0,), per_park=3), tmp_path)


def test_expert_overrides_are_part_of_a_collections_settings(tmp_path):
    from kiterunner.data.collect import SETTINGS_FILE, CollectConfig, check_settings

    plain = CollectConfig(kind="structured", seeds=(0,))
    clear = CollectConfig(kind="structured", seeds=(0,), expert={"close_passes_per_drive": 0, "bumps_per_drive": 0})
    assert "expert" not in plain.settings()  # collections made before the option resume as they were
    assert clear.settings()["expert"] == {"bumps_per_drive": 0, "close_passes_per_drive": 0}
    assert clear.expert_config().close_passes_per_drive == 0 and clear.expert_config().bumps_per_drive == 0
    assert plain.expert_config().close_passes_per_drive == 2.0
    (tmp_path / SETTINGS_FILE).write_text(json.dumps({"structured": plain.settings()}))
    with pytest.raises(Exception, match="expert None there"):
        check_settings(clear, tmp_path)


def test_an_expert_without_bumps_or_close_passes_drives_none(tmp_path):
    from kiterunner.data.collect import CollectConfig, collect

    cfg = CollectConfig(kind="structured", seeds=(0,), per_park=2, image_size=16, size_m=60.0,
                        expert={"bumps_per_drive": 0, "close_passes_per_drive": 0, "max_distance_m": 30.0,
                                "min_distance_m": 10.0})
    def manoeuvres(config: CollectConfig, out) -> list:
        ds = collect(config, out, progress=False)
        assert len(ds) + len(ds.skipped) >= 1
        return [m for name in ds.names for m in (ds[name].extras or {}).get("manoeuvres", [])]

    assert manoeuvres(dataclasses.replace(cfg, expert={k: v for k, v in cfg.expert.items() if "distance" in k}),
                      tmp_path / "default")  # the default expert bumps into things deliberately
    assert not manoeuvres(cfg, tmp_path / "clear")


def test_drives_record_the_moving_obstacles_near_the_robot_and_an_older_collection_gets_them_back(tmp_path, capsys):
    """Each frame's side-file entry lists the agents within range at that frame's time, as the simulator has them;
    `data add-moving-obstacles` rebuilds exactly the same lists for a collection that lacks them."""
    from kiterunner.data.collect import CollectConfig, collect
    from kiterunner.data.moving import MOVING_OBSTACLES, MOVING_RANGE_M, moving_obstacles
    from kiterunner.world import ParkConfig, generate_park
    from kiterunner.world.sim import ParkSim

    out = tmp_path / "ds"
    collect(CollectConfig(kind="structured", seeds=(1,), per_park=2, image_size=16, size_m=80.0), out, progress=False)
    sim = ParkSim(generate_park(ParkConfig(kind="structured", seed=1, size_m=80.0)))
    recorded, seen = {}, 0
    for rec in VisualNavDataset(out):  # both splits
        frames = moving_obstacles(rec)
        assert len(frames) == rec.num_frames
        for t in range(rec.num_frames):
            now = rec.extras["start_time_s"] + rec.extras["timestamps"][t]
            poses = sim.agent_poses(now)
            near = np.hypot(*(poses[:, :2] - rec.positions[t]).T) <= MOVING_RANGE_M
            assert len(frames[t]) == near.sum()
            np.testing.assert_allclose(frames[t][:, :3], poses[near], atol=2e-3)
            seen += len(frames[t])
        recorded[rec.name] = rec.extras[MOVING_OBSTACLES]
        side = out / rec.name / "kiterunner.json"
        extras = json.loads(side.read_text())
        del extras[MOVING_OBSTACLES]
        side.write_text(json.dumps(extras))
    assert seen > 0  # the park's pedestrians and vehicles come near the drives
    assert main(["data", "add-moving-obstacles", str(out)]) == 0
    assert f"written for {len(recorded)} trajectories (0 had them already)" in capsys.readouterr().out
    for rec in VisualNavDataset(out):
        assert rec.extras[MOVING_OBSTACLES] == recorded[rec.name]
    assert main(["data", "add-moving-obstacles", str(out)]) == 0
    assert f"written for 0 trajectories ({len(recorded)} had them already)" in capsys.readouterr().out
