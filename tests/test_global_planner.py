"""Tests of the Global Planner: focal loss, labels, training, tiled inference, GeoTIFF I/O, scoring, checkpoints."""

from __future__ import annotations

import dataclasses
import json
import math
import time
import warnings

import numpy as np
import pytest
import rasterio
import torch
from affine import Affine

from kiterunner.data.visualnav import Trajectory, write_trajectory
from kiterunner.errors import ConfigError, GeoTiffError
from kiterunner.classification import auroc
from kiterunner.evaluation.global_planner import iou_f1
from kiterunner.geo import GeoFrame, read_geotiff, write_geotiff
from kiterunner.global_planner import (
    CheckpointError,
    GlobalPlannerConfig,
    ProbabilityMap,
    ScoreConfig,
    TraversabilityUNet,
    focal_loss,
    predict_array,
    predict_geotiff,
    score_candidates,
)
from kiterunner.global_planner.inference import overlay_png, predict_tensor
from kiterunner.global_planner.labels import NEGATIVE, POSITIVE, UNLABELLED, load_training_maps
from kiterunner.global_planner.model import focal_loss_logits
from kiterunner.global_planner.raster import to_model_input
from kiterunner.global_planner.train import CropSampler, colour_stats, train, training_loss

torch.set_num_threads(1)

TINY = GlobalPlannerConfig(base_channels=4, levels=3, path_hidden=8, crop_px=64, batch_size=4, tile_px=64,
                           tile_overlap_px=16, block_px=256, steps=3, num_waypoints=4)
STATS = {"mean": [0.4, 0.5, 0.3], "std": [0.2, 0.2, 0.2]}
FRAME = GeoFrame(width_m=30.0, height_m=30.0)
RES = 0.1  # synthetic orthophotos at 0.1 m/px, the model at 0.2 m/px


def tiny_model(seed: int = 0, config: GlobalPlannerConfig = TINY) -> TraversabilityUNet:
    torch.manual_seed(seed)
    model = TraversabilityUNet(config)
    with torch.no_grad():  # non-trivial BatchNorm statistics
        for m in model.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.uniform_(-0.2, 0.2)
                m.running_var.uniform_(0.5, 1.5)
    return model.eval()


def synthetic_ortho(rng: np.random.Generator) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """A 30 m lawn (noisy green) with a grey path along y = 15 m and red discs (obstacles) off it."""
    rows, cols = FRAME.raster_shape(RES)
    img = np.empty((rows, cols, 3), np.float32)
    img[:] = (70, 140, 50)
    img += rng.normal(0, 8, img.shape)
    yy, xx = np.mgrid[0:rows, 0:cols]
    x = (xx + 0.5) * RES
    y = FRAME.height_m - (yy + 0.5) * RES
    img[np.abs(y - 15.0) < 1.0] = (150, 150, 150)
    discs = [(6.0, 6.0), (20.0, 24.0), (24.0, 8.0), (10.0, 22.0)]
    for cx, cy in discs:
        img[(x - cx) ** 2 + (y - cy) ** 2 < 1.0] = (200, 40, 40)
    return np.clip(img, 0, 255).astype(np.uint8), discs


def write_synthetic_dataset(root, seed: int = 0, gps_only: bool = False):
    """A visualnav dataset with one orthophoto and a few drives on it, one of which bumps into a red disc.
    gps_only: the side files carry GPS fixes instead of the park's geo frame (as a real robot's log)."""
    rng = np.random.default_rng(seed)
    img, discs = synthetic_ortho(rng)
    write_geotiff(root / "maps" / "syn" / "ortho.tif", img.transpose(2, 0, 1), FRAME.transform(RES), FRAME.crs)
    drives = [np.stack([np.linspace(1.5, 28.5, 140), np.full(140, 15.0)], 1),
              np.stack([np.linspace(3.0, 27.0, 120), np.linspace(2.0, 27.0, 120)], 1) + [0.0, 0.0],
              np.stack([np.full(100, 15.0), np.linspace(2.0, 28.0, 100)], 1)]
    drives[1] = drives[1][np.linalg.norm(drives[1] - [14.5, 14.5], axis=1) > 0]  # a diagonal across the lawn
    for k, pos in enumerate(drives):
        t = len(pos)
        yaw = np.arctan2(*np.diff(pos, axis=0, append=pos[-1:] + (pos[-1:] - pos[-2:-1]))[:, ::-1].T)
        events = []
        if k == 0:  # a bump into the disc at (6, 6), recorded with its contact point
            events = [{"type": "collision", "t": 1.0, "x": 6.0, "y": 7.3, "yaw": -1.57,
                       "contact_x": discs[0][0], "contact_y": discs[0][1] + 1.0, "with": "static"}]
        extras = {"timestamps": (np.arange(t) * 0.2).tolist(), "park": {"kind": "synthetic", "seed": seed},
                  "events": events, "geo_frame": FRAME.to_dict(), "map": "maps/syn/ortho.tif"}
        if gps_only:
            lat, lon = FRAME.local_to_wgs84(pos[:, 0], pos[:, 1])
            extras["gps"] = [[float(a), float(b), 1] for a, b in zip(lat, lon)]
            del extras["geo_frame"]
        images = [np.zeros((4, 4, 3), np.uint8)] * t
        write_trajectory(root, Trajectory(f"drive{k}", pos, yaw, images, extras))
    return img, discs


# --- focal loss -------------------------------------------------------------------------------------------------


def test_focal_loss_equals_the_formula_at_known_values():
    p = torch.tensor([0.2, 0.7, 0.9, 0.1])
    y = torch.tensor([1.0, 1.0, 0.0, 0.0])
    expected = [-3 * 0.8**2 * math.log(0.2), -3 * 0.3**2 * math.log(0.7), -3 * 0.9**2 * math.log(0.1),
                -3 * 0.1**2 * math.log(0.9)]
    got = focal_loss(p, y, lam=3.0, gamma=2.0)
    assert torch.allclose(got, torch.tensor(expected), rtol=1e-5)
    logits = torch.log(p / (1 - p))
    assert torch.allclose(focal_loss_logits(logits, y, 3.0, 2.0), torch.tensor(expected), rtol=1e-4)
    cfg = GlobalPlannerConfig()
    assert (cfg.focal_lambda, cfg.focal_gamma) == (3.0, 2.0)


def test_nnpu_map_loss_follows_its_formula():
    from kiterunner.global_planner.train import nnpu_focal_loss

    cfg = GlobalPlannerConfig()
    logits = torch.tensor([2.0, -1.0, 0.5, 0.0, 1.5, -3.0])
    label = torch.tensor([POSITIVE, POSITIVE, UNLABELLED, UNLABELLED, NEGATIVE, -2])
    p = torch.sigmoid(logits)
    ones, zeros = torch.ones(6), torch.zeros(6)
    lp, ln = focal_loss(p, ones), focal_loss(p, zeros)
    pi = cfg.class_prior
    expected = pi * lp[:2].mean() + torch.clamp(ln[:5].mean() - pi * ln[:2].mean(), min=0) + ln[4]
    assert float(nnpu_focal_loss(logits, label, cfg)) == pytest.approx(float(expected), rel=1e-4)
    # unlabelled that look safer than the positives would make the negative risk negative: it is clamped at 0
    clamped = nnpu_focal_loss(torch.tensor([0.0, 0.0, -5.0]), torch.tensor([POSITIVE, POSITIVE, UNLABELLED]), cfg)
    assert float(clamped) == pytest.approx(float(pi * focal_loss(torch.tensor(0.5), torch.tensor(1.0))), rel=1e-4)


def test_config_validation():

    with pytest.raises(ConfigError, match="crop_px"):
        GlobalPlannerConfig(crop_px=100)
    with pytest.raises(ConfigError, match="unlabelled_weight"):
        GlobalPlannerConfig(unlabelled_weight=2.0)
    with pytest.raises(ConfigError, match="unknown keys"):
        GlobalPlannerConfig.from_dict({"nope": 1})
    with pytest.raises(ConfigError, match="detour_scale_m"):
        ScoreConfig(detour_scale_m=0)


def test_auroc_matches_pairwise_count_and_iou():
    rng = np.random.default_rng(0)
    scores = np.round(rng.random(300), 1)  # many ties
    labels = rng.random(300) < 0.4
    pos, neg = scores[labels], scores[~labels]
    pairwise = ((pos[:, None] > neg[None]).sum() + 0.5 * (pos[:, None] == neg[None]).sum()) / (len(pos) * len(neg))
    assert auroc(scores, labels) == pytest.approx(pairwise)
    iou, f1 = iou_f1(np.array([1, 1, 0, 0], bool), np.array([1, 0, 1, 0], bool))
    assert iou == pytest.approx(1 / 3) and f1 == pytest.approx(0.5)


# --- labels and training ----------------------------------------------------------------------------------------


def test_labels_come_from_footprints_and_bumps(tmp_path):
    write_synthetic_dataset(tmp_path)
    (sample,) = load_training_maps(tmp_path, TINY, progress=False)
    assert sample.label.shape == (150, 150)  # 30 m at the model's 0.2 m
    row = int((FRAME.height_m - 15.0) / 0.2)
    assert (sample.label[row, 10:140] == POSITIVE).all()  # under the first drive
    c, r = int(6.0 / 0.2), int((FRAME.height_m - 7.0) / 0.2)
    assert sample.label[r, c] == NEGATIVE  # the bump's contact point
    assert (sample.label == UNLABELLED).mean() > 0.8
    assert set(np.unique(sample.seg_label)) <= {POSITIVE, NEGATIVE, UNLABELLED}
    assert (sample.seg_label == POSITIVE).sum() > 50 and (sample.seg_label == NEGATIVE).sum() >= 1
    assert sample.seg_px.shape[1:] == (TINY.num_waypoints, 2)


def test_gps_fixes_place_a_real_robot_log_like_the_geo_frame(tmp_path):
    write_synthetic_dataset(tmp_path / "a")
    write_synthetic_dataset(tmp_path / "b", gps_only=True)
    (a,) = load_training_maps(tmp_path / "a", TINY, progress=False)
    (b,) = load_training_maps(tmp_path / "b", TINY, progress=False)
    assert ((a.label == POSITIVE) == (b.label == POSITIVE)).mean() > 0.997  # only disc edges and the bump differ
    assert (b.label == POSITIVE).sum() > 1000


def test_crop_augmentation_moves_waypoints_with_the_pixels():
    from kiterunner.global_planner.train import _augment_points

    size = 8
    for k in range(4):
        for flip in (False, True):
            a = np.zeros((size, size))
            a[2, 5] = 1
            b = np.rot90(a, k)
            b = b[:, ::-1] if flip else b
            col, row = _augment_points(np.array([[5.5, 2.5]]), k, flip, size)[0]
            assert b[int(row), int(col)] == 1


def test_contact_crops_hold_the_bump_negatives(tmp_path):
    write_synthetic_dataset(tmp_path)
    samples = load_training_maps(tmp_path, TINY, progress=False)
    assert len(samples[0].contacts) == 1
    cfg = dataclasses.replace(TINY, on_path_crop_fraction=0.0, on_contact_crop_fraction=1.0, batch_size=16)
    batch = CropSampler(samples, cfg, STATS, seed=0).batch()
    assert ((batch["label"] == NEGATIVE).flatten(1).any(1)).all()  # every crop holds the contact disc
    with pytest.raises(ConfigError, match="must not exceed 1"):
        dataclasses.replace(TINY, on_path_crop_fraction=0.9, on_contact_crop_fraction=0.2)


def test_a_few_training_steps_lower_the_loss(tmp_path):
    write_synthetic_dataset(tmp_path)
    samples = load_training_maps(tmp_path, TINY, progress=False)
    stats = colour_stats(samples)
    batch = CropSampler(samples, TINY, stats, seed=0).batch()
    assert "seg_px" in batch
    torch.manual_seed(0)
    model = TraversabilityUNet(TINY)
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(25):
        loss, parts = training_loss(model, batch, TINY)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(parts["loss"])
    assert parts["path_loss"] > 0
    assert np.mean(losses[-5:]) < 0.7 * np.mean(losses[:3])


def test_train_writes_a_resumable_checkpoint(tmp_path):
    data = tmp_path / "data"
    write_synthetic_dataset(data)
    out = tmp_path / "ckpt"
    train(data, out, TINY, progress=False)
    for name in ("model.safetensors", "config.json", "stats.json", "training.json", "loss_curve.png",
                 "train_state.pt"):
        assert (out / name).is_file(), name
    info = json.loads((out / "training.json").read_text())
    assert info["steps_done"] == 3 and info["weights"] == "fp16"
    train(data, out, dataclasses.replace(TINY, steps=5), progress=False)  # resumes at step 3
    assert json.loads((out / "training.json").read_text())["steps_done"] == 5
    assert len(json.loads((out / "history.json").read_text())) == 5
    with pytest.raises(CheckpointError, match="another configuration"):
        train(data, out, dataclasses.replace(TINY, unlabelled_weight=0.2), progress=False)
    model, stats = TraversabilityUNet.from_pretrained(out)
    assert model.config == dataclasses.replace(TINY, steps=5) and len(stats["mean"]) == 3


# --- inference --------------------------------------------------------------------------------------------------


def test_tiled_inference_equals_whole_image_inference():
    model = tiny_model()
    img, _ = synthetic_ortho(np.random.default_rng(1))
    rgb = np.ascontiguousarray(img.transpose(2, 0, 1))
    x = to_model_input(rgb, np.ones(rgb.shape[1:], bool), (150, 150), STATS["mean"], STATS["std"])
    whole = predict_tensor(model, x, tile_px=256, overlap_px=0)
    tiled = predict_tensor(model, x, tile_px=64, overlap_px=16)
    assert tiled.shape == whole.shape == (150, 150)
    diff = (tiled - whole).abs()
    assert float(diff.mean()) < 0.005 and float(diff.max()) < 0.05
    naive = predict_tensor(model, x, tile_px=48, overlap_px=0)  # seams without overlap differ visibly more
    assert float((naive - whole).abs().max()) > float(diff.max())


def test_predict_keeps_the_georeference_and_blocks_match_the_whole_map(tmp_path):
    model = tiny_model()
    img, _ = synthetic_ortho(np.random.default_rng(2))
    src = tmp_path / "ortho.tif"
    transform = FRAME.transform(RES)
    write_geotiff(src, img.transpose(2, 0, 1), transform, FRAME.crs)
    out = predict_geotiff(model, STATS, src, tmp_path / "prob.tif", block_px=128, progress=False)
    prob = read_geotiff(out, bands=1)
    assert prob.crs == FRAME.crs and prob.transform == transform and prob.data.shape == (1, 300, 300)
    assert prob.data.dtype == np.float32 and 0.0 <= prob.data.min() and prob.data.max() <= 1.0
    whole = predict_array(model, STATS, img.transpose(2, 0, 1).copy(), np.ones((300, 300), bool), RES,
                          tile_px=256, overlap_px=0)
    assert np.abs(prob.data[0] - whole).mean() < 0.01
    png = overlay_png(src, out, tmp_path / "overlay.png")
    from PIL import Image

    assert Image.open(png).size == (300, 300)


def test_no_data_pixels_get_zero_and_an_all_no_data_map_is_refused(tmp_path):
    model = tiny_model()
    img, _ = synthetic_ortho(np.random.default_rng(3))
    rgba = np.concatenate([img.transpose(2, 0, 1), np.full((1, 300, 300), 255, np.uint8)])
    rgba[3, :, :100] = 0
    write_geotiff(tmp_path / "rgba.tif", rgba, FRAME.transform(RES), FRAME.crs)
    prob = read_geotiff(predict_geotiff(model, STATS, tmp_path / "rgba.tif", tmp_path / "p.tif", progress=False))
    assert (prob.data[0, :, :100] == 0).all() and prob.data[0, :, 120:].max() > 0
    rgba[3] = 0
    write_geotiff(tmp_path / "empty.tif", rgba, FRAME.transform(RES), FRAME.crs)
    with pytest.raises(GeoTiffError, match="no-data"):
        predict_geotiff(model, STATS, tmp_path / "empty.tif", tmp_path / "p2.tif", progress=False)
    assert not (tmp_path / "p2.tif").exists()


def test_bad_geotiffs_give_clear_errors(tmp_path):
    model = tiny_model()
    data = np.zeros((3, 64, 64), np.uint8)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with rasterio.open(tmp_path / "nocrs.tif", "w", driver="GTiff", height=64, width=64, count=3,
                           dtype="uint8", transform=Affine(0.1, 0, 0, 0, -0.1, 6.4)) as dst:
            dst.write(data)
    with pytest.raises(GeoTiffError, match="no CRS"):
        predict_geotiff(model, STATS, tmp_path / "nocrs.tif", tmp_path / "o.tif", progress=False)
    write_geotiff(tmp_path / "two.tif", data[:2], FRAME.transform(RES), FRAME.crs)
    with pytest.raises(GeoTiffError, match="3 .RGB. or 4 .RGBA. bands, found 2"):
        predict_geotiff(model, STATS, tmp_path / "two.tif", tmp_path / "o.tif", progress=False)
    write_geotiff(tmp_path / "geo.tif", data, Affine(1e-6, 0, 11.5, 0, -1e-6, 48.1), "EPSG:4326")
    with pytest.raises(GeoTiffError, match="geographic CRS"):
        predict_geotiff(model, STATS, tmp_path / "geo.tif", tmp_path / "o.tif", progress=False)


def test_checkpoints_for_another_config_or_corrupt_are_refused(tmp_path):
    model = tiny_model()
    model.save_pretrained(tmp_path / "ck", STATS, fp16=True)
    loaded, stats = TraversabilityUNet.from_pretrained(tmp_path / "ck")
    x = torch.randn(1, 4, 32, 32)
    with torch.no_grad():
        assert torch.allclose(loaded(x)[0], model(x)[0], atol=0.05)
    with pytest.raises(CheckpointError, match="another configuration: base_channels"):
        TraversabilityUNet.from_pretrained(tmp_path / "ck", expected_config=dataclasses.replace(TINY, base_channels=8))
    cfg = json.loads((tmp_path / "ck" / "config.json").read_text())
    (tmp_path / "ck" / "config.json").write_text(json.dumps({**cfg, "base_channels": 8}))
    with pytest.raises(CheckpointError, match="does not match its config.json"):
        TraversabilityUNet.from_pretrained(tmp_path / "ck")
    (tmp_path / "ck" / "config.json").write_text(json.dumps(cfg))
    (tmp_path / "ck" / "model.safetensors").write_bytes(b"not a safetensors file at all")
    with pytest.raises(CheckpointError, match="corrupt"):
        TraversabilityUNet.from_pretrained(tmp_path / "ck")
    with pytest.raises(CheckpointError, match="nothing lacks model.safetensors"):
        TraversabilityUNet.from_pretrained(tmp_path / "nothing")


def test_path_head_gives_one_differentiable_logit_per_candidate():
    model = TraversabilityUNet(TINY)
    x = torch.randn(2, 4, 32, 32)
    logits, feats = model(x)
    px = torch.rand(5, TINY.num_waypoints, 2) * 32
    robot = torch.randn(5, TINY.num_waypoints, 2)
    out = model.path_logits(feats, logits, px, robot, torch.tensor([0, 0, 1, 1, 1]))
    assert out.shape == (5,)
    out.sum().backward()
    assert model.encoders[0][0].weight.grad.abs().sum() > 0
    # the score depends on where the candidate lies on the map
    out2 = model.path_logits(feats, logits, px.flip(1), robot, torch.tensor([0, 0, 1, 1, 1]))
    assert not torch.allclose(out, out2)


# --- scoring ----------------------------------------------------------------------------------------------------


def obstacle_map() -> ProbabilityMap:
    """20 m x 20 m at 0.1 m in local metres, free (0.95) except an obstacle disc of radius 1 m at (10, 13)."""
    probs = np.full((200, 200), 0.95, np.float32)
    yy, xx = np.mgrid[0:200, 0:200]
    probs[((xx + 0.5) * 0.1 - 10) ** 2 + ((200 - yy - 0.5) * 0.1 - 13) ** 2 < 1.0] = 0.02
    return ProbabilityMap(probs, Affine(0.1, 0, 0, 0, -0.1, 20.0))


def straight(length: float, n: int = 8, angle: float = 0.0) -> np.ndarray:
    d = np.linspace(length / n, length, n)
    return np.stack([d * math.cos(angle), d * math.sin(angle)], axis=-1)


def test_candidate_through_free_space_beats_one_through_an_obstacle():
    pmap = obstacle_map()
    pose = (10.0, 10.0, math.pi / 2)  # facing north, the obstacle 3 m ahead
    goal = (10.0, 19.0)
    through = straight(5.0)
    around = np.stack([np.linspace(0.6, 5.0, 8), np.concatenate([np.linspace(-0.4, -1.8, 4), np.full(4, -1.8)])], 1)
    scores = score_candidates(pmap, np.stack([through, around]), pose, goal)
    assert scores[1] > scores[0]


def test_candidate_towards_the_goal_beats_one_heading_away():
    pmap = ProbabilityMap(np.full((200, 200), 0.9, np.float32), Affine(0.1, 0, 0, 0, -0.1, 20.0))
    pose = (10.0, 10.0, 0.0)
    goal = (18.0, 10.0)
    cands = np.stack([straight(3.0, angle=0.0), straight(3.0, angle=math.pi), straight(3.0, angle=math.pi / 2)])
    scores = score_candidates(pmap, cands, pose, goal)
    assert scores[0] > scores[2] > scores[1]


def test_off_map_waypoints_count_as_untraversable_with_a_warning():
    pmap = ProbabilityMap(np.ones((100, 100), np.float32), Affine(0.1, 0, 0, 0, -0.1, 10.0))  # x, y in 0..10 m
    pose = (9.0, 5.0, 0.0)
    cands = np.stack([straight(3.0), straight(3.0, angle=math.pi)])
    with pytest.warns(UserWarning, match="off the probability map"):
        scores = score_candidates(pmap, cands, pose, (20.0, 5.0))
    # straight at the goal P_w = 1, so the score counts the waypoints on the map: x = 9.375 and 9.75 only
    assert scores[0] == pytest.approx(2.0)
    bigger = ProbabilityMap(np.ones((100, 200), np.float32), Affine(0.1, 0, 0, 0, -0.1, 10.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert score_candidates(bigger, cands, pose, (20.0, 5.0))[0] == pytest.approx(8.0)
    with pytest.warns(UserWarning):
        assert score_candidates(pmap, cands + 100.0, pose, (20.0, 5.0)).tolist() == [0.0, 0.0]


def test_local_frame_and_georeferenced_scoring_agree(tmp_path):
    pmap = obstacle_map()
    e0, n0 = FRAME.origin_utm
    geo = ProbabilityMap(pmap.probs, Affine(0.1, 0, e0, 0, -0.1, n0 + 20.0))
    local = geo.in_local_frame(FRAME)
    cands = np.stack([straight(5.0), straight(4.0, angle=0.5)])
    a = score_candidates(pmap, cands, (10.0, 10.0, math.pi / 2), (10.0, 19.0))
    b = score_candidates(local, cands, (10.0, 10.0, math.pi / 2), (10.0, 19.0))
    c = score_candidates(geo, cands, (e0 + 10.0, n0 + 10.0, math.pi / 2), (e0 + 10.0, n0 + 19.0))
    assert np.allclose(a, b) and np.allclose(a, c)


def test_scoring_eight_candidates_is_fast():
    pmap = obstacle_map()
    cands = np.random.default_rng(0).normal(size=(8, 8, 2)) + [3.0, 0.0]
    score_candidates(pmap, cands, (10.0, 10.0, 0.3), (15.0, 15.0))
    t0 = time.perf_counter()
    for _ in range(100):
        score_candidates(pmap, cands, (10.0, 10.0, 0.3), (15.0, 15.0))
    assert (time.perf_counter() - t0) / 100 < 0.005  # the benchmark measures the 1 ms target


# --- the shipped checkpoint -------------------------------------------------------------------------------------


def test_shipped_checkpoint_loads_and_maps_a_small_park():
    from kiterunner.global_planner import default_weights, load_planner

    import os

    if not os.path.isfile(os.path.join(default_weights(), "model.safetensors")):
        pytest.fail("the shipped Global Planner checkpoint is missing")
    from kiterunner.world import ParkConfig, generate_park, render_orthophoto, traversability_map

    model, stats = load_planner()
    info = json.loads(open(os.path.join(default_weights(), "training.json")).read())
    assert set(info["park_kinds"]) == {"structured", "unstructured"}
    park = generate_park(ParkConfig(kind="structured", seed=1000, size_m=60.0))
    ortho = render_orthophoto(park, 0.1)
    truth = traversability_map(park, 0.1).traversable
    prob = predict_array(model, stats, ortho.transpose(2, 0, 1).copy(), np.ones(truth.shape, bool), 0.1)
    assert prob.shape == truth.shape
    assert auroc(prob, truth) > 0.7  # well above chance (0.5); the benchmark measures the full-size parks
    assert iou_f1(prob >= 0.5, truth)[0] > 0.7


# --- the command line -------------------------------------------------------------------------------------------


def test_cli_predict_writes_probabilities_and_overlay_and_reports_bad_input(tmp_path, capsys):
    from kiterunner.cli import main

    tiny_model().save_pretrained(tmp_path / "ck", STATS)
    img, _ = synthetic_ortho(np.random.default_rng(4))
    write_geotiff(tmp_path / "o.tif", img.transpose(2, 0, 1), FRAME.transform(RES), FRAME.crs)
    rc = main(["gp", "predict", str(tmp_path / "o.tif"), "--out", str(tmp_path / "p.tif"), "--png",
               str(tmp_path / "p.png"), "--checkpoint", str(tmp_path / "ck"), "--threads", "1"])
    assert rc == 0 and (tmp_path / "p.tif").is_file() and (tmp_path / "p.png").is_file()
    write_geotiff(tmp_path / "bad.tif", img.transpose(2, 0, 1)[:1], FRAME.transform(RES), FRAME.crs)
    rc = main(["gp", "predict", str(tmp_path / "bad.tif"), "--out", str(tmp_path / "q.tif"), "--checkpoint",
               str(tmp_path / "ck")])
    assert rc == 2 and "found 1" in capsys.readouterr().err
    rc = main(["gp", "eval", "--kind", "structured", "--seeds", "3-4", "--checkpoint", str(tmp_path / "ck")])
    assert rc == 2 and "held out" in capsys.readouterr().err


def test_evaluate_compares_with_ground_truth_on_uav_and_satellite_maps(tmp_path):
    from kiterunner.evaluation.global_planner import evaluate

    tiny_model().save_pretrained(tmp_path / "ck", STATS)
    for map_kind in ("uav", "satellite"):
        s = evaluate("structured", [1000], map_kind, str(tmp_path / "ck"), size_m=60.0)
        assert 0.0 <= s["iou"] <= 1.0 and 0.0 <= s["f1"] <= 1.0 and 0.0 <= s["auroc"] <= 1.0
        assert 0.8 < s["traversable_fraction"] < 1.0 and s["per_park"][0]["seed"] == 1000
