"""The camera clearance model: its config, arcs, the candidate -> arc mapping, labels from the map at recorded
poses, training, checkpoints and the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from test_global_planner import TINY, write_synthetic_dataset

from kiterunner.clearance import ClearanceConfig, ClearanceNet, ClearanceTrainConfig, candidate_blocked
from kiterunner.clearance.labels import blocked_by_moving, frame_labels, load_clearance_data, map_headings
from kiterunner.clearance.train import fit, split_maps
from kiterunner.data.visualnav import VisualNavDataset
from kiterunner.errors import CheckpointError, ConfigError, DatasetError

torch.set_num_threads(1)
SMALL = ClearanceConfig(image_size=16, channels=(8, 16))
QUICK = ClearanceTrainConfig(frame_every=4, epochs=2, batch_size=16, val_fraction=0.0)


def test_config_is_validated():
    for bad in (dict(image_size=8), dict(channels=(12,)), dict(blocked_below=1.0), dict(arc_curvatures=0),
                dict(image_size=16, channels=(8, 8, 8, 8, 8))):
        with pytest.raises(ConfigError):
            ClearanceConfig(**bad)
    for bad in (dict(epochs=0), dict(val_fraction=1.0), dict(lr=-1.0)):
        with pytest.raises(ConfigError):
            ClearanceTrainConfig(**bad)
    assert ClearanceConfig.from_dict(SMALL.to_dict()) == SMALL
    with pytest.raises(ConfigError, match="clearance config"):
        ClearanceConfig.from_dict({**SMALL.to_dict(), "colour": 1})


def test_arcs_are_mirror_images_from_right_to_left():
    arcs = ClearanceConfig().arcs()
    assert arcs.shape == (13, 8, 2)
    assert np.allclose(arcs[:, :, 1], -arcs[::-1, :, 1]) and np.allclose(arcs[:, :, 0], arcs[::-1, :, 0])
    assert arcs[0, -1, 1] < 0 < arcs[-1, -1, 1] and np.allclose(arcs[6, :, 1], 0.0)  # right first, straight middle


def test_each_candidate_takes_the_rating_of_its_nearest_arc():
    cfg = ClearanceConfig()
    arcs = cfg.arcs()
    p = np.linspace(0.0, 1.0, len(arcs))
    assert np.allclose(candidate_blocked(p, arcs, cfg.arc_step_m, arcs), p)
    straight_slow = np.stack([np.linspace(0.2, 1.6, 8), np.zeros(8)], axis=1)  # shorter than the arcs
    hard_left = arcs[-1] + [0.0, 0.1]
    assert np.allclose(candidate_blocked(p, arcs, cfg.arc_step_m, np.stack([straight_slow, hard_left])),
                       [p[6], p[-1]])


def test_validation_maps_are_whole_parks_chosen_by_the_seed():
    held = split_maps(10, 0.2, 0)
    assert held.sum() == 2 and (held == split_maps(10, 0.2, 0)).all()
    assert not split_maps(1, 0.5, 0).any() and not split_maps(5, 0.0, 0).any()


def test_labels_mark_the_arcs_the_map_rates_undrivable_at_the_recorded_pose(tmp_path):
    """On the synthetic orthophoto a map that is high on the path and low off it (a stand-in Global Planner that
    reads the grey path) blocks the arcs that leave the path and keeps the straight one along it."""
    write_synthetic_dataset(tmp_path)
    rec = next(r for r in VisualNavDataset(tmp_path) if r.name == "drive0")  # along the path, y = 15 m, east

    class PathMap:
        crs = None

        def covers(self, pts):
            return np.ones(len(pts), bool)

        def min_probability(self, arcs, pose):
            x, y, yaw = pose
            c, s = np.cos(yaw), np.sin(yaw)
            wy = y + s * arcs[..., 0] + c * arcs[..., 1]
            return np.where(np.abs(wy - np.round(y)) < 0.6, 0.9, 0.05).min(axis=1)

    from kiterunner.geo import GeoFrame

    gmap = PathMap()
    gmap.crs = GeoFrame.from_dict(rec.extras["geo_frame"]).crs
    idx, lab, _ = frame_labels(gmap, rec, ClearanceConfig(), frame_every=10)
    assert idx == list(range(0, rec.num_frames, 10)) and lab.shape == (len(idx), 13)
    middle = lab[2:-2]  # away from the drive's ends
    assert (middle[:, 6] == 0).all() and (middle[:, 0] == 1).all() and (middle[:, -1] == 1).all()
    assert np.allclose(map_headings(rec), rec.yaws)


def test_arcs_through_a_recorded_pedestrian_or_vehicle_are_blocked(tmp_path):
    """A pedestrian 1.5 m straight ahead blocks the middle arcs and not the hardest turns; a car's box beside the
    robot blocks the arcs that turn into it; nothing behind the robot blocks anything. In frame_labels they join the
    map's blocked arcs at the frames that record them, and bad records are refused by name."""
    arcs = ClearanceConfig().arcs()
    pose = (10.0, 5.0, np.pi / 2)  # facing +y
    ahead = blocked_by_moving(arcs, pose, np.array([[10.0, 6.5, 0.0, 0.3, 0.0]]), 0.3)
    assert ahead[6] and not ahead[0] and not ahead[-1]
    car_left = blocked_by_moving(arcs, pose, np.array([[8.0, 6.5, np.pi / 2, 0.9, 2.2]]), 0.3)  # box to the left
    assert car_left[-1] and not car_left[0] and not car_left[6]
    assert not blocked_by_moving(arcs, pose, np.array([[10.0, 3.0, 0.0, 0.3, 0.0]]), 0.3).any()
    assert not blocked_by_moving(arcs, pose, np.zeros((0, 5)), 0.3).any()

    write_synthetic_dataset(tmp_path)
    rec = next(r for r in VisualNavDataset(tmp_path) if r.name == "drive0")

    class FreeMap:
        crs = None

        def covers(self, pts):
            return np.ones(len(pts), bool)

        def min_probability(self, arcs, pose):
            return np.ones(len(arcs))

    from kiterunner.geo import GeoFrame

    gmap = FreeMap()
    gmap.crs = GeoFrame.from_dict(rec.extras["geo_frame"]).crs
    assert not frame_labels(gmap, rec, ClearanceConfig(), frame_every=10)[1].any()
    x, y = rec.positions[10]
    c, s = np.cos(rec.yaws[10]), np.sin(rec.yaws[10])
    rec.extras["moving_obstacles"] = [[] for _ in range(rec.num_frames)]
    rec.extras["moving_obstacles"][10] = [[x + 1.5 * c, y + 1.5 * s, 0.0, 0.3, 0.0]]  # someone just ahead
    idx, lab, by_moving = frame_labels(gmap, rec, ClearanceConfig(), frame_every=10)
    assert (lab == by_moving).all() and lab[1, 6] and lab[1].sum() < 13 and not np.delete(lab, 1, axis=0).any()
    rec.extras["moving_obstacles"][20] = [[1.0, 2.0, 0.0]]
    with pytest.raises(DatasetError, match=r"moving_obstacles\[20\]"):
        frame_labels(gmap, rec, ClearanceConfig(), frame_every=10)
    rec.extras["moving_obstacles"][20] = [[1.0, 2.0, 0.0, -0.3, 0.0]]
    with pytest.raises(DatasetError, match="negative size"):
        frame_labels(gmap, rec, ClearanceConfig(), frame_every=10)


def test_a_gps_placed_log_needs_compass_headings(tmp_path):
    write_synthetic_dataset(tmp_path, gps_only=True)
    rec = next(iter(VisualNavDataset(tmp_path)))
    with pytest.raises(DatasetError, match="compass 'heading'"):
        map_headings(rec)
    rec.extras["heading"] = [0.5] * rec.num_frames
    assert np.allclose(map_headings(rec), 0.5)


@pytest.fixture(scope="module")
def tiny_checkpoint_gp(tmp_path_factory):
    """A Global Planner checkpoint of the tests' tiny U-Net (labels only need some map)."""
    from test_global_planner import STATS, tiny_model

    out = tmp_path_factory.mktemp("gp")
    tiny_model().save_pretrained(out, STATS)
    return str(out)


def test_training_on_a_dataset_lowers_the_loss_and_is_deterministic(tmp_path, tiny_checkpoint_gp):
    write_synthetic_dataset(tmp_path)
    data = load_clearance_data(tmp_path, SMALL, QUICK.frame_every, global_planner=tiny_checkpoint_gp, progress=False)
    assert data.frames.shape[1:] == (16, 16, 3) and data.blocked.shape == (len(data.frames), 13)
    assert data.maps == ["maps/syn/ortho.tif"] and (data.map_index == 0).all()
    cfg = ClearanceTrainConfig(frame_every=4, epochs=6, batch_size=16, val_fraction=0.0, lr=5e-3)
    model, history, metrics, held = fit(data, SMALL, cfg, progress=False)
    first, last = np.mean([h["loss"] for h in history[:3]]), np.mean([h["loss"] for h in history[-3:]])
    assert last < first and metrics == {} and not held.any()
    again, history2, _, _ = fit(data, SMALL, cfg, progress=False)
    assert [h["loss"] for h in history2] == [h["loss"] for h in history]


def test_checkpoints_round_trip_and_bad_ones_are_refused(tmp_path):
    torch.manual_seed(0)
    model = ClearanceNet(SMALL).eval()
    model.save_pretrained(tmp_path / "ck")
    loaded = ClearanceNet.from_pretrained(tmp_path / "ck")
    frame = np.random.default_rng(0).integers(0, 255, (40, 30, 3), dtype=np.uint8)
    p = loaded.blocked_probability([frame])
    assert p.shape == (1, 13) and ((p >= 0) & (p <= 1)).all()
    assert np.array_equal(ClearanceNet.from_pretrained(tmp_path / "ck").blocked_probability([frame]), p)
    with pytest.raises(CheckpointError, match="lacks"):
        ClearanceNet.from_pretrained(tmp_path)
    from kiterunner.global_planner import TraversabilityUNet

    TraversabilityUNet(TINY).save_pretrained(tmp_path / "gp", {"mean": [0.5] * 3, "std": [0.2] * 3})
    (tmp_path / "gp" / "config.json").write_text(json.dumps(SMALL.to_dict()))
    with pytest.raises(CheckpointError, match="not kiterunner-clearance"):
        ClearanceNet.from_pretrained(tmp_path / "gp")
    (tmp_path / "ck" / "model.safetensors").write_bytes(b"garbage")
    with pytest.raises(CheckpointError, match="corrupt"):
        ClearanceNet.from_pretrained(tmp_path / "ck")


def test_shipped_checkpoint_loads_with_its_training_record():
    from kiterunner.clearance import default_weights, load_clearance

    model = load_clearance()
    assert model.config == ClearanceConfig()
    report = json.loads((default_weights() / "training.json").read_text())
    assert report["held_out"]["mean_arc_auc"] > 0.8 and report["held_out_maps"]


def test_cli_trains_a_checkpoint_and_names_bad_input(tmp_path, tiny_checkpoint_gp, capsys):
    from kiterunner.cli import main

    write_synthetic_dataset(tmp_path / "data")
    argv = ["clearance", "train", "--data", str(tmp_path / "data"), "--out", str(tmp_path / "ck"),
            "--global-planner", tiny_checkpoint_gp, "--threads", "1", "--set", "image_size=16",
            "--set", "channels=[8, 16]", "--train-set", "epochs=1", "--train-set", "frame_every=8",
            "--train-set", "val_fraction=0.0"]
    assert main(argv) == 0
    assert "checkpoint in" in capsys.readouterr().out
    assert ClearanceNet.from_pretrained(tmp_path / "ck").config.image_size == 16
    assert json.loads((tmp_path / "ck" / "training.json").read_text())["frames"] > 0
    assert (tmp_path / "ck" / "loss_curve.png").is_file()
    assert main(["clearance", "train", "--data", str(tmp_path / "nothing"), "--out", str(tmp_path / "x")]) == 2
    assert "error" in capsys.readouterr().err
