"""Local Planner: shapes, determinism, schedulers, checkpoints, normalisation, training, goal masking, bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from kiterunner.data.visualnav import Trajectory, write_data_config, write_splits, write_trajectory
from kiterunner.errors import ConfigError, DatasetError
from kiterunner.local_planner.config import LocalPlannerConfig
from kiterunner.geo import to_robot_frame, to_world_frame
from kiterunner.local_planner.data import FrameStore, SampleBuilder, load_dataset
from kiterunner.local_planner.localise import Localiser
from kiterunner.local_planner.model import (ActionNormaliser, CheckpointError, LocalPlanner, make_scheduler,
                                            prepare_images)
from kiterunner.local_planner.train import LOSSES_FILE, TrainConfig, train
from kiterunner.local_planner.viz import project_ground_points

TINY = dict(image_size=16, context_size=2, context_stride=1, horizon=8, waypoint_stride=1, max_goal_steps=6,
            max_distance=6, cnn_channels=(8, 16), encoding_dim=32, fusion_layers=1, fusion_heads=2,
            unet_dims=(16, 32), unet_groups=8, timestep_embedding_dim=16, diffusion_train_steps=10)


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)


def tiny_config(**kw) -> LocalPlannerConfig:
    return LocalPlannerConfig(**{**TINY, **kw})


def tiny_model(seed: int = 0, **kw) -> LocalPlanner:
    torch.manual_seed(seed)
    return LocalPlanner(tiny_config(**kw), ActionNormaliser(0.2, (0.0, -0.3), (0.4, 0.3))).eval()


def _drive(name: str, turn: float, n: int = 48) -> Trajectory:
    yaw = np.cumsum(np.full(n, turn))
    pos = np.cumsum(np.stack([0.2 * np.cos(yaw), 0.2 * np.sin(yaw)], 1), axis=0)
    images = []
    for t in range(n):  # a texture that scrolls with the drive, tinted by the turn direction
        u = (np.arange(24)[None, :] + 3 * t) % 24 / 24.0
        v = np.arange(24)[:, None] / 24.0
        img = np.stack([u + 0 * v, v + 0 * u, np.full((24, 24), 0.5 + 4 * turn)], -1)
        images.append((np.clip(img, 0, 1) * 255).astype(np.uint8))
    return Trajectory(name, pos, yaw, images)


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("lp_data")
    names = []
    for i, turn in enumerate((0.05, -0.05, 0.0)):
        write_trajectory(root, _drive(f"drive_{i}", turn))
        names.append(f"drive_{i}")
    write_splits(root, "tiny", names, [])
    write_data_config(root, "tiny", 0.2)
    return root


def test_config_validation():
    with pytest.raises(ConfigError, match="horizon"):
        tiny_config(horizon=6, unet_dims=(16, 32, 64))
    with pytest.raises(ConfigError, match="beta_schedule"):
        tiny_config(beta_schedule="cosine-ish")
    with pytest.raises(ConfigError, match="unknown keys"):
        LocalPlannerConfig.from_dict({**tiny_config().to_dict(), "extra": 1})
    assert LocalPlannerConfig.from_dict(tiny_config().to_dict()) == tiny_config()


def test_default_model_is_small_and_uses_50_steps():
    model = LocalPlanner(LocalPlannerConfig(), ActionNormaliser(0.2, (0.0, -0.3), (0.4, 0.3)))
    params = sum(p.numel() for p in model.parameters())
    assert 1e6 <= params <= 2.5e6
    assert model.train_scheduler.config.num_train_timesteps == 50
    assert model.train_scheduler.config.beta_schedule == "squaredcos_cap_v2"


def _inputs(b: int = 2, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    cfg = tiny_config()
    ctx = torch.rand((b, cfg.context_frames, 3, 16, 16), generator=g)
    goal = torch.rand((b, 3, 16, 16), generator=g)
    loc = torch.rand((b, 5), generator=g)
    return ctx, goal, loc


def test_localisation_input_is_the_same_in_training_and_at_inference():
    """The [5] feature of a subgoal (dx/scale, dy/scale, cos, sin, valid): the training samples' rows and the policy's
    batched tensor come from one formula; a missing fix is all zeros and a non-finite one is refused."""
    from kiterunner.local_planner.model import localisation_row, localisation_tensor

    cfg = LocalPlannerConfig()
    s = cfg.localisation_scale_m
    row = localisation_row(3.0, -1.5, math.pi / 3, cfg)
    assert np.allclose(row, [3.0 / s, -1.5 / s, 0.5, math.sqrt(3) / 2, 1.0])
    t = localisation_tensor([(3.0, -1.5, math.pi / 3), None], cfg)
    assert t.shape == (2, 5) and np.allclose(t[0].numpy(), row) and not t[1].any()
    with pytest.raises(ConfigError, match="finite"):
        localisation_tensor([(math.nan, 0.0, 0.0)], cfg)


def test_sample_shapes_and_determinism():
    model = tiny_model()
    ctx, goal, loc = _inputs()
    enc = model.encode(ctx, goal, loc)
    assert enc.shape == (2, 32)
    a = model.sample(enc, 5, generator=torch.Generator().manual_seed(3))
    b = model.sample(enc, 5, generator=torch.Generator().manual_seed(3))
    c = model.sample(enc, 5, generator=torch.Generator().manual_seed(4))
    assert a.shape == (2, 5, 8, 2)
    assert torch.equal(a, b)
    assert not torch.allclose(a, c)
    fast = model.sample(enc, 5, sampler="ddim", steps=4, generator=torch.Generator().manual_seed(3))
    assert fast.shape == (2, 5, 8, 2) and torch.isfinite(fast).all()
    with pytest.raises(ConfigError, match="denoising steps"):
        model.sample(enc, 2, steps=11)
    with pytest.raises(ConfigError, match="sampler"):
        model.sample(enc, 2, sampler="euler")


def test_per_encoding_generators_make_each_row_independent_of_the_batch():
    """Lockstep trials: with one generator per encoding (DDPM draws noise at every step), a robot's candidates are
    the same whether it is sampled alone or beside another robot."""
    model = tiny_model()
    ctx, goal, loc = _inputs()
    enc = model.encode(ctx, goal, loc)
    both = model.sample(enc, 3, generator=[torch.Generator().manual_seed(7), torch.Generator().manual_seed(8)])
    alone = model.sample(enc[1:], 3, generator=[torch.Generator().manual_seed(8)])
    assert torch.allclose(both[1], alone[0], atol=1e-5) and not torch.allclose(both[0], both[1])
    with pytest.raises(ConfigError, match="generators"):
        model.sample(enc, 3, generator=[torch.Generator()])


def test_plan_from_raw_images_resizes_and_refuses_non_rgb():
    model = tiny_model()
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (40, 30, 3), dtype=np.uint8) for _ in range(3)]
    out = model.plan(frames, frames[-1], (2.0, 0.5, 0.1), num_candidates=4, seed=1)
    assert out.shape == (4, 8, 2)
    np.testing.assert_array_equal(out, model.plan(frames, frames[-1], (2.0, 0.5, 0.1), num_candidates=4, seed=1))
    assert prepare_images(frames, 16).shape == (3, 3, 16, 16)
    # A 16:9 frame is cropped to its central 4:3 view, as training crops it: the side bands never reach the model.
    wide = np.zeros((90, 160, 3), np.uint8)
    wide[:, 20:140] = 200
    np.testing.assert_allclose(prepare_images([wide], 16).numpy(), 200 / 255, atol=1e-6)
    with pytest.raises(ConfigError, match="RGB"):
        prepare_images([np.zeros((16, 16), np.uint8)], 16)
    with pytest.raises(ConfigError, match="RGB"):
        prepare_images([np.zeros((16, 16, 4), np.uint8)], 16)
    with pytest.raises(ConfigError, match="context images"):
        model.plan(frames[:2])


def test_scheduler_round_trip_recovers_trajectory():
    cfg = tiny_config()
    g = torch.Generator().manual_seed(0)
    x0 = torch.rand((4, 8, 2), generator=g) * 1.8 - 0.9
    noise = torch.randn((4, 8, 2), generator=g)
    ddpm = make_scheduler(cfg, "ddpm")
    for t in (0, 4, 9):
        xt = ddpm.add_noise(x0, noise, torch.tensor([t]))
        ddpm.set_timesteps(cfg.diffusion_train_steps)
        recovered = ddpm.step(noise, torch.tensor(t), xt, generator=g).pred_original_sample
        torch.testing.assert_close(recovered, x0, atol=1e-4, rtol=0)
    ddim = make_scheduler(cfg, "ddim")
    ddim.set_timesteps(cfg.diffusion_train_steps)
    abar = ddim.alphas_cumprod
    x = ddim.add_noise(x0, noise, torch.tensor([ddim.timesteps[0]]))
    for t in ddim.timesteps:  # denoise with the true noise of each step
        true_noise = (x - abar[t].sqrt() * x0) / (1 - abar[t]).sqrt()
        x = ddim.step(true_noise, t, x).prev_sample
    torch.testing.assert_close(x, x0, atol=1e-4, rtol=0)


def test_normaliser_round_trip_and_fit():
    rng = np.random.default_rng(0)
    steps = np.stack([rng.uniform(0.1, 0.3, (50, 8)), rng.uniform(-0.1, 0.1, (50, 8))], -1)
    waypoints = np.cumsum(steps, axis=1)
    norm = ActionNormaliser.fit(waypoints, 0.2)
    w = torch.from_numpy(waypoints).float()
    a = norm.normalise(w)
    assert a.abs().max() <= 1.0
    torch.testing.assert_close(norm.unnormalise(a), w, atol=1e-5, rtol=0)
    # Stats are in units of the waypoint spacing: the same motion at another spacing gives the same actions.
    other = ActionNormaliser.fit(waypoints * 2, 0.4)
    torch.testing.assert_close(other.normalise(w * 2), a, atol=1e-5, rtol=0)
    assert ActionNormaliser.from_dict(norm.to_dict()) == norm
    with pytest.raises(ConfigError, match="empty range"):
        ActionNormaliser(0.2, (0.0, 0.0), (0.0, 1.0))


def test_save_load_round_trip_and_refusals(tmp_path):
    model = tiny_model()
    ctx, goal, loc = _inputs()
    model.save_pretrained(tmp_path / "ckpt")
    loaded = LocalPlanner.from_pretrained(tmp_path / "ckpt", expected_config=tiny_config())
    assert loaded.normaliser == model.normaliser
    for m in (model, loaded):
        m.eval()
    a = model.sample(model.encode(ctx, goal, loc), 4, generator=torch.Generator().manual_seed(1))
    b = loaded.sample(loaded.encode(ctx, goal, loc), 4, generator=torch.Generator().manual_seed(1))
    assert torch.equal(a, b)
    with pytest.raises(CheckpointError, match="another configuration"):
        LocalPlanner.from_pretrained(tmp_path / "ckpt", expected_config=tiny_config(horizon=16))
    # A config.json that disagrees with the weights is refused, naming the problem.
    cfg = json.loads((tmp_path / "ckpt" / "config.json").read_text())
    (tmp_path / "ckpt" / "config.json").write_text(json.dumps({**cfg, "encoding_dim": 64}))
    with pytest.raises(CheckpointError, match="does not match"):
        LocalPlanner.from_pretrained(tmp_path / "ckpt")
    (tmp_path / "ckpt" / "config.json").write_text(json.dumps(cfg))
    (tmp_path / "ckpt" / "model.safetensors").write_bytes(b"not a safetensors file")
    with pytest.raises(CheckpointError, match="corrupt"):
        LocalPlanner.from_pretrained(tmp_path / "ckpt")
    with pytest.raises(CheckpointError, match="lacks"):
        LocalPlanner.from_pretrained(tmp_path / "nowhere")


def test_fp16_checkpoint_loads_close(tmp_path):
    model = tiny_model()
    model.save_pretrained(tmp_path / "half", dtype=torch.float16)
    loaded = LocalPlanner.from_pretrained(tmp_path / "half")
    for (k, v), w in zip(model.state_dict().items(), loaded.state_dict().values()):
        torch.testing.assert_close(w, v.half().float(), atol=0, rtol=0, msg=k)


def test_goal_masking_changes_conditioning_as_intended():
    model = tiny_model()
    ctx, goal, loc = _inputs()
    _, goal2, loc2 = _inputs(seed=5)
    masked = torch.ones(2, dtype=torch.bool)
    unmasked = torch.zeros(2, dtype=torch.bool)
    e_masked = model.encode(ctx, goal, loc, masked)
    # Masked: the goal and localisation do not matter, and it equals having no goal at all.
    torch.testing.assert_close(e_masked, model.encode(ctx, goal2, loc2, masked))
    torch.testing.assert_close(e_masked, model.encode(ctx))
    # Unmasked: the goal image and the localisation features both change the conditioning.
    e_goal = model.encode(ctx, goal, loc, unmasked)
    assert not torch.allclose(e_goal, e_masked)
    assert not torch.allclose(e_goal, model.encode(ctx, goal2, loc, unmasked))
    assert not torch.allclose(e_goal, model.encode(ctx, goal, loc2, unmasked))
    # A per-sample mask only affects its own row.
    mixed = model.encode(ctx, goal, loc, torch.tensor([True, False]))
    torch.testing.assert_close(mixed[0], e_masked[0])
    torch.testing.assert_close(mixed[1], e_goal[1])


def test_batches_follow_the_expert_and_flip_consistently(tiny_dataset):
    cfg = tiny_config()
    records, skipped = load_dataset(tiny_dataset)
    assert len(records) == 3 and not skipped
    store = FrameStore.load(records, cfg.image_size, progress=False)
    builder = SampleBuilder(store, cfg, flip_prob=0.0, localisation_dropout=0.0)
    batch = builder.batch(32, np.random.default_rng(0))
    assert batch["context"].shape == (32, 3, 3, 16, 16)
    assert batch["waypoints"].shape == (32, 8, 2)
    # The drives move 0.2 m per frame forwards: waypoint i is about 0.2 * i metres ahead.
    np.testing.assert_allclose(batch["waypoints"][:, :, 0].numpy().mean(0), 0.2 * np.arange(1, 9), atol=0.05)
    assert batch["localisation"][:, 4].all() and (batch["distance"] <= 2 * cfg.max_distance).all()
    assert abs(batch["goal_mask"].float().mean() - 0.5) < 0.35
    flipped = SampleBuilder(store, cfg, flip_prob=1.0, localisation_dropout=0.0).batch(32, np.random.default_rng(0))
    torch.testing.assert_close(flipped["waypoints"][..., 1], -batch["waypoints"][..., 1])
    torch.testing.assert_close(flipped["context"], batch["context"].flip(-1))


def test_frames_transform_round_trip():
    pts = np.array([[1.0, 2.0], [-3.0, 0.5]])
    local = to_robot_frame(pts, np.array([0.5, -1.0]), 0.7)
    np.testing.assert_allclose(to_world_frame(local, np.array([0.5, -1.0]), 0.7), pts)
    ahead = to_robot_frame(np.array([[0.0, 1.0]]), np.zeros(2), math.pi / 2)
    np.testing.assert_allclose(ahead, [[1.0, 0.0]], atol=1e-12)


def test_training_lowers_loss_and_resumes(tiny_dataset, tmp_path):
    cfg = tiny_config()
    tc = TrainConfig(steps=40, batch_size=16, log_every=8, checkpoint_every=40, warmup_steps=5, learning_rate=2e-3)
    summary = train(tiny_dataset, tmp_path / "run", cfg, tc, progress=False)
    losses = json.loads((tmp_path / "run" / LOSSES_FILE).read_text())
    assert summary["steps"] == 40 and len(losses) == 5
    assert losses[-1]["diffusion"] < 0.7 * losses[0]["diffusion"]
    assert losses[-1]["distance"] < losses[0]["distance"]
    assert (tmp_path / "run" / "loss_curve.png").stat().st_size > 1000
    model = LocalPlanner.from_pretrained(tmp_path / "run", expected_config=cfg)
    assert model.normaliser.metric_waypoint_spacing == pytest.approx(0.2)
    more = train(tiny_dataset, tmp_path / "run", cfg, TrainConfig(**{**tc.__dict__, "steps": 48}), progress=False)
    assert more["steps"] == 48
    assert len(json.loads((tmp_path / "run" / LOSSES_FILE).read_text())) == 6
    with pytest.raises(CheckpointError, match="another model configuration"):
        train(tiny_dataset, tmp_path / "run", tiny_config(horizon=16), tc, progress=False)


def test_missing_files_are_named_and_skipped_or_raised(tiny_dataset, tmp_path):
    import shutil

    root = tmp_path / "broken"
    shutil.copytree(tiny_dataset, root)
    (root / "drive_1" / "traj_data.pkl").unlink()
    (root / "drive_2" / "5.jpg").unlink()
    with pytest.warns(UserWarning, match="drive_1"):
        records, skipped = load_dataset(root)
    assert [r.name for r in records] == ["drive_0"]
    assert {n for n, _ in skipped} == {"drive_1", "drive_2"}
    with pytest.raises(DatasetError, match="drive_1"):
        load_dataset(root, on_error="raise")


def test_localiser_moves_only_past_margin_and_patience():
    model = tiny_model()
    nodes = [np.full((16, 16, 3), i * 20, np.uint8) for i in range(8)]
    ctx = torch.zeros(3, 3, 16, 16)
    script: list[list[float]] = []

    def fake_distances(context, goals, localisation=None):  # scripted head outputs for the window's nodes
        return torch.tensor(script.pop(0)[: goals.shape[0]])

    model.predict_distance = fake_distances
    loc = Localiser(model, nodes, window=2, margin=1.0, patience=2, start=2)
    # Window around node 2 is nodes 0..4.
    script[:] = [[5, 4, 3, 2.5, 6]]  # node 3 better by 0.5 < margin: stay
    assert loc.update(ctx) == 2
    script[:] = [[5, 4, 3, 1.5, 6], [5, 4, 3, 1.5, 6]]  # better by 1.5 twice in a row: move on the second call
    assert loc.update(ctx) == 2
    assert loc.update(ctx) == 3
    assert set(loc.last_distances) == {0, 1, 2, 3, 4}  # the window of the call that moved
    script[:] = [[4, 3, 3.5, 0.0, 6], [4, 0.0, 3.5, 6, 6]]  # alternating best nodes never accumulate patience
    assert loc.update(ctx) == 3
    assert loc.update(ctx) == 3


def test_ground_projection_matches_camera_geometry():
    uv = project_ground_points(np.array([[2.0, 0.0], [6.0, 0.0], [2.0, 1.0], [-1.0, 0.0]]), 96)
    assert uv[0, 0] == pytest.approx(48.0) and uv[1, 0] == pytest.approx(48.0)
    assert uv[1, 1] < uv[0, 1]  # further ahead is higher in the image
    assert uv[2, 0] < 48.0  # left of the robot is left in the image
    assert np.isnan(uv[3]).all()  # behind the camera
    # Below the horizon, the pixel row of a ground point 2 m ahead follows from height 0.55 m and pitch -6 deg.
    f = 48 / math.tan(math.radians(35))
    expected_v = 48 + f * math.tan(math.atan2(0.55, 2.0) - math.radians(6))
    assert uv[0, 1] == pytest.approx(expected_v, rel=1e-6)


def test_samples_through_bump_manoeuvres_are_left_out(tmp_path):
    cfg = tiny_config()
    reach = cfg.horizon * cfg.waypoint_stride
    drive = _drive("bumpy", 0.0, n=48)
    drive.extras = {"timestamps": (np.arange(48) * 0.2).tolist(), "manoeuvres": [[2.0, 3.0]]}  # frames 10-15
    write_trajectory(tmp_path, drive)
    records, _ = load_dataset(tmp_path, split=None)
    builder = SampleBuilder(FrameStore.load(records, cfg.image_size, progress=False), cfg)
    starts = set(builder.index[:, 1].tolist())
    assert starts == {t for t in range(48 - reach) if t + reach < 10 or t > 15}
    del drive.extras["timestamps"]
    write_trajectory(tmp_path / "bad", drive)
    records, _ = load_dataset(tmp_path / "bad", split=None)
    with pytest.raises(DatasetError, match="timestamps"):
        SampleBuilder(FrameStore.load(records, cfg.image_size, progress=False), cfg)


def _park_drive(name: str, n: int = 48, **extras) -> Trajectory:
    """A straight synthetic drive through the middle of held-out park 1000 (50 m), for the evaluation."""
    from kiterunner.world import ParkConfig

    drive = _drive(name, 0.0, n=n)
    drive.positions = drive.positions + 20.0
    drive.extras = {"park": {"kind": "structured", "seed": 1000},
                    "geo_frame": ParkConfig(kind="structured", seed=1000, size_m=50.0).frame.to_dict(), **extras}
    return drive


def test_eval_leaves_out_calls_through_manoeuvres_and_writes_no_nan(tmp_path):
    from kiterunner.evaluation.local_planner import EvalConfig, evaluate, format_table

    cfg = tiny_config()
    reach = cfg.horizon * cfg.waypoint_stride
    # Frames 10-15 are a deliberate bump; no GPS fix is valid, so the GPS baseline has no calls to score.
    write_trajectory(tmp_path, _park_drive("bumpy", timestamps=(np.arange(48) * 0.25).tolist(),
                                           manoeuvres=[[2.5, 3.75]], gps=[[0.0, 0.0, 0]] * 48))
    ecfg = EvalConfig(frame_stride=2, num_candidates=2, localise_stride=8)
    calls = range(0, 48 - reach, 2)
    overlapping = sum(t + reach >= 10 and t <= 15 for t in calls)
    assert overlapping == 7
    result = evaluate(tiny_model(), str(tmp_path), ecfg, progress=False)
    assert result["planning_calls"] == len(calls) - overlapping
    assert result["calls_in_manoeuvres"] == result["calls_in_manoeuvres_skipped"] == overlapping
    assert result["baseline_ade_m"] is None and result["ade_ratio_to_baseline"] is None
    json.dumps(result, allow_nan=False)
    table = format_table(result)
    assert f"{overlapping} left out" in table and "n/a" in table
    included = evaluate(tiny_model(), [tmp_path], EvalConfig(**{**ecfg.__dict__, "include_manoeuvres": True}),
                        progress=False)  # a list of folders works too
    assert included["planning_calls"] == len(calls) and included["calls_in_manoeuvres_skipped"] == 0
    assert f"{overlapping} scored" in format_table(included)


def test_localisation_against_separate_exploration_views(tmp_path):
    from kiterunner.data.collect import CollectConfig, collect
    from kiterunner.evaluation.local_planner import EvalConfig, evaluate, exploration_views, format_table
    from kiterunner.graph.build import subsample_by_travel
    from kiterunner.world import ParkConfig, ParkRenderer, generate_park, traversability_map

    collect(CollectConfig(kind="structured", seeds=(1000,), per_park=1, image_size=32, size_m=50.0), tmp_path,
            progress=False)
    (record,) = load_dataset(tmp_path, split=None)[0]
    ecfg = EvalConfig(frame_stride=40, num_candidates=2, localise_stride=6)
    travel = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(record.positions, axis=0), axis=1))])
    places = subsample_by_travel(travel, ecfg.view_spacing_m)
    park = generate_park(ParkConfig(kind="structured", seed=1000, size_m=50.0))
    with ParkRenderer(park, 32, 32) as renderer:
        xy, views = exploration_views(renderer, traversability_map(park), record.positions, record.yaws, ecfg,
                                      np.random.default_rng(0))
    # Rendered views near the drive's places, each a little off them, not the drive's own frames.
    assert len(views) == len(xy) == len(places) >= 3 and views[0].shape == (32, 32, 3)
    offsets = np.linalg.norm(xy - record.positions[places], axis=1)
    assert offsets.max() < 4 * ecfg.view_offset_m and offsets.mean() > 0.05
    assert not any(np.array_equal(v, record.load_image(i)) for v, i in zip(views, places))

    result = evaluate(tiny_model(), str(tmp_path), ecfg, progress=False)
    assert result["localisation_exploration_views_nodes"] == len(places)
    assert result["localisation_exploration_views_calls"] == len(range(0, record.num_frames, 6))
    assert result["localisation_own_frames_nodes"] == len(range(0, record.num_frames, ecfg.node_every))
    for key in ("exploration_views", "own_frames"):
        assert 0.0 <= result[f"localisation_{key}_accuracy"] <= 1.0
    table = format_table(result)
    assert "localisation against a separate exploration's views" in table
    assert "localisation against the drive's own frames (easier)" in table
    json.dumps(result, allow_nan=False)
