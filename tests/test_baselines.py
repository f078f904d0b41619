"""The baselines GNM, ViNT and NoMaD through one parametrised contract: the default config builds, bad configs and
checkpoints are refused by name, a save/load round trip gives identical actions (model and policy), a short
training run lowers the loss and resumes, and a short closed-loop trial on a small park runs end to end."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from test_local_planner import tiny_dataset  # noqa: F401 - the module's fixture: three 48-frame drives
from test_navigation import FAST, env_and_task, small_config, small_park  # noqa: F401 - its park fixtures

from kiterunner.baselines import METHODS, PUBLISHED, model_class
from kiterunner.baselines.policy import EXECUTED_SAMPLE, BaselinePolicy
from kiterunner.baselines.train import train_baseline
from kiterunner.local_planner.train import LOSSES_FILE
from kiterunner.errors import CheckpointError, ConfigError
from kiterunner.local_planner.model import ActionNormaliser
from kiterunner.local_planner.train import TrainConfig
from kiterunner.navigation import Observation, make_policy, policy_names

# Small models of each method for fast tests (16x16 images, narrow encoders).
TINY = {
    "gnm": dict(image_size=16, context_size=2, encoder_widths=(8, 16), hidden_dim=32, encoding_dim=32),
    "vint": dict(image_size=16, context_size=2, encoder_widths=(8, 16), hidden_dim=32, encoding_dim=32,
                 transformer_layers=1, transformer_heads=2),
    "nomad": dict(image_size=16, context_size=2, encoder_widths=(8, 16), hidden_dim=32, encoding_dim=32,
                  transformer_layers=1, transformer_heads=2, unet_dims=(16, 32)),
}
NORMALISER = ActionNormaliser(0.2, (0.0, -0.3), (0.4, 0.3))


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)


def tiny_model(method: str, seed: int = 0):
    cls = model_class(method)
    torch.manual_seed(seed)
    return cls(cls.config_class(**TINY[method]), NORMALISER).eval()


def _inputs(model, b: int = 2, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    c = model.config
    return (torch.rand(b, c.context_frames, 3, c.image_size, c.image_size, generator=g),
            torch.rand(b, 3, c.image_size, c.image_size, generator=g))


@pytest.fixture(scope="module")
def observation_and_task(env_and_task):
    _, obs, task = env_and_task
    return Observation.from_env(obs), task


def test_every_baseline_is_registered_with_its_published_sizes():
    assert set(METHODS) <= set(policy_names()) and set(PUBLISHED) == set(METHODS)


@pytest.mark.parametrize("method", METHODS)
def test_default_config_builds_and_bad_configs_are_refused(method):
    cls = model_class(method)
    model = cls(cls.config_class(), NORMALISER).eval()
    c = model.config
    assert c.horizon == 8 and c.image_size == 64 and 0.05e6 < model.parameter_count() < PUBLISHED[method]["parameters"]
    assert c.context_frames == {"gnm": 6, "vint": 6, "nomad": 4}[method]  # published contexts 5, 5, 3 (+ current)
    context, goal = _inputs(model, 3)
    out = model.propose(context, goal, torch.Generator().manual_seed(0))
    assert out.shape == (3, 8 if cls.samples else 1, 8, 2) and torch.isfinite(out).all()
    dist = model.predict_distance(context[:1], goal)
    assert dist.shape == (3,) and torch.isfinite(dist).all()
    with pytest.raises(ConfigError, match="context_stride"):
        cls.config_class(context_stride=0)
    with pytest.raises(ConfigError, match="unknown keys.*'bogus'"):
        cls.config_class.from_dict({**c.to_dict(), "bogus": 1})
    assert cls.config_class.from_dict(c.to_dict()) == c


@pytest.mark.parametrize("method", METHODS)
def test_checkpoint_round_trip_gives_identical_actions_and_bad_files_are_refused(method, tmp_path):
    from safetensors.torch import load_file, save_file

    model = tiny_model(method, seed=1)
    model.save_pretrained(tmp_path / "a")
    loaded = model_class(method).from_pretrained(tmp_path / "a")
    context, goal = _inputs(model)
    a = model.propose(context, goal, torch.Generator().manual_seed(5))
    b = loaded.propose(context, goal, torch.Generator().manual_seed(5))
    assert torch.equal(a, b)
    assert torch.equal(model.predict_distance(context[:1], goal), loaded.predict_distance(context[:1], goal))

    weights = tmp_path / "a" / "model.safetensors"
    tensors = load_file(str(weights))
    name = next(k for k, v in tensors.items() if v.is_floating_point() and v.ndim == 2)
    for broken, match in ((dict(tensors, **{name: torch.zeros(3, 3)}), "wrong shapes"),
                          (dict(tensors, **{name: torch.full_like(tensors[name], math.nan)}), "NaN or infinite"),
                          ({k: v for k, v in tensors.items() if k != name}, "missing")):
        save_file(broken, str(weights), metadata={"kind": f"kiterunner-baseline-{method}"})
        with pytest.raises(CheckpointError, match=match):
            model_class(method).from_pretrained(tmp_path / "a")
    other = next(m for m in METHODS if m != method)
    tiny_model(other).save_pretrained(tmp_path / "other")
    with pytest.raises(CheckpointError):
        model_class(method).from_pretrained(tmp_path / "other")
    (tmp_path / "other" / "normaliser.json").unlink()
    with pytest.raises(CheckpointError, match="lacks normaliser.json"):
        model_class(other).from_pretrained(tmp_path / "other")


@pytest.mark.parametrize("method", METHODS)
def test_short_training_lowers_the_loss_and_resumes(method, tiny_dataset, tmp_path):  # noqa: F811
    cls = model_class(method)
    cfg = cls.config_class(**TINY[method])
    tc = TrainConfig(steps=40, batch_size=16, log_every=8, checkpoint_every=40, warmup_steps=5, learning_rate=2e-3,
                     noise_draws=2)
    summary = train_baseline(method, tiny_dataset, tmp_path / "run", cfg, tc, progress=False)
    losses = json.loads((tmp_path / "run" / LOSSES_FILE).read_text())
    assert summary["steps"] == 40 and len(losses) == 5
    assert losses[-1]["action"] < 0.8 * losses[0]["action"]
    assert losses[-1]["distance"] < losses[0]["distance"]
    assert (tmp_path / "run" / "loss_curve.png").stat().st_size > 1000
    model = cls.from_pretrained(tmp_path / "run")
    assert model.config == cfg and model.normaliser.metric_waypoint_spacing == pytest.approx(0.2)
    more = train_baseline(method, tiny_dataset, tmp_path / "run", cfg, TrainConfig(**{**tc.__dict__, "steps": 48}),
                          progress=False)
    assert more["steps"] == 48 and len(json.loads((tmp_path / "run" / LOSSES_FILE).read_text())) == 6
    with pytest.raises(CheckpointError, match="another model configuration"):
        train_baseline(method, tiny_dataset, tmp_path / "run", cls.config_class(**{**TINY[method], "context_size": 1}),
                       tc, progress=False)


@pytest.mark.parametrize("method", METHODS)
def test_policy_round_trips_its_checkpoint_and_drives_its_own_plan(method, observation_and_task, tmp_path):
    """The policy from a re-saved copy of the shipped weights acts exactly as the shipped one; the action follows
    the baseline's trajectory (NoMaD: the first of its 8 samples), and one batched call serves two trials."""
    from kiterunner.baselines.policy import load_baseline

    o, task = observation_and_task
    load_baseline(method, None).save_pretrained(tmp_path / "copy")
    a = make_policy(method, seed=3, **FAST)
    b = make_policy(method, seed=3, checkpoint=str(tmp_path / "copy"), **FAST)
    for p in (a, b):
        p.reset(task)
    act_a, act_b = a.act(o), b.act(o)
    assert np.allclose(act_a.waypoint, act_b.waypoint, atol=1e-4)
    cands = act_a.info["candidates"]
    assert cands.shape[0] == (8 if method == "nomad" else 1) and act_a.info["chosen"] == EXECUTED_SAMPLE
    assert np.allclose(act_a.trajectory, cands[EXECUTED_SAMPLE])
    assert a.follower.distance_fn is not None  # localised by its own distance head
    twins = [make_policy(method, seed=4, **FAST) for _ in range(2)]
    for p in twins:
        p.reset(task)
    both = BaselinePolicy.act_batch(twins, [o, o])
    assert len(both) == 2 and all(math.isfinite(v) for act in both for v in act.waypoint)
    with pytest.raises(ConfigError, match="no settings"):
        make_policy(method, lattice_curvatures=3)


def test_regression_baselines_take_no_sampler_and_nomad_checks_its_own():
    assert not hasattr(make_policy("gnm", sampler="ddim").config, "sampler")
    with pytest.raises(ConfigError, match="sampler"):
        make_policy("nomad", sampler="euler")


def test_nomad_goal_mask_makes_the_goal_irrelevant():
    model = tiny_model("nomad")
    context, goal = _inputs(model, 2)
    frames, current = model.encoder.frame_tokens(context), context[:, -1]
    masked = torch.ones(2, dtype=torch.bool)
    with torch.no_grad():
        explore_a = model.encode(frames, current, goal, masked)
        explore_b = model.encode(frames, current, torch.rand_like(goal), masked)
        towards = model.encode(frames, current, goal, ~masked)
    assert torch.allclose(explore_a, explore_b, atol=1e-6) and not torch.allclose(explore_a, towards, atol=1e-4)
    assert model.propose(context, None, torch.Generator().manual_seed(0), num_samples=3).shape == (2, 3, 8, 2)


@pytest.mark.parametrize("method", METHODS)
def test_a_short_closed_loop_trial_runs_end_to_end(method, small_park):
    from kiterunner.evaluation.navigation import run_trials

    _, _, assets = small_park
    (r,) = run_trials(small_config(methods=(method,), time_factor=0.3, time_margin_s=8.0), assets, method, [0],
                      progress=False)
    assert r["status"] == "ok", r.get("traceback")
    assert r["method"] == method and r["planning_cycles"] > 0 and len(r["path"]) >= 2 and r["path_length_m"] > 0
