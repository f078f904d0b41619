"""Hostile files never run code: trajectory pickles and training resume states are read without executing
what they name (issue: hardening, code execution from untrusted files)."""

from __future__ import annotations

import collections
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

from kiterunner.data.visualnav import (
    Trajectory,
    UnsafePickleError,
    VisualNavDataset,
    load_trajectory_pickle,
    write_trajectory,
)
from kiterunner.errors import CheckpointError


class _Payload:
    """Unpickling this runs `touch <sentinel>` (the classic pickle exploit)."""

    def __init__(self, sentinel) -> None:
        self.sentinel = str(sentinel)

    def __reduce__(self):
        return os.system, (f"touch {self.sentinel}",)


def _trajectory(name: str, T: int = 3) -> Trajectory:
    rng = np.random.default_rng(0)
    return Trajectory(name=name, positions=np.cumsum(rng.normal(size=(T, 2)), axis=0), yaws=np.zeros(T),
                      images=[np.full((8, 8, 3), 120, np.uint8)] * T)


@pytest.mark.parametrize("protocol", [0, 2, 4, 5])
def test_trajectory_pickles_of_every_protocol_load(tmp_path, protocol):
    data = {"position": np.arange(6.0).reshape(3, 2), "yaw": np.zeros(3, np.float32), "scalar": np.float64(2.5),
            "count": np.int64(3), "nested": [1, (2, 3), {"a": b"bytes"}], "ordered": collections.OrderedDict(a=1)}
    path = tmp_path / "traj_data.pkl"
    path.write_bytes(pickle.dumps(data, protocol=protocol))
    out = load_trajectory_pickle(path)
    assert np.array_equal(out["position"], data["position"]) and out["position"].dtype == np.float64
    assert out["yaw"].dtype == np.float32 and out["scalar"] == 2.5 and out["count"] == 3
    assert out["nested"] == data["nested"] and out["ordered"] == data["ordered"]


def test_numpy_1_pickles_of_public_datasets_load(tmp_path):
    # RECON/SCAND pickles were written with numpy 1, whose arrays name numpy.core.multiarray.
    raw = pickle.dumps({"position": np.ones((2, 2)), "yaw": np.zeros(2)}, protocol=2)
    path = tmp_path / "traj_data.pkl"
    path.write_bytes(raw.replace(b"numpy._core", b"numpy.core"))
    assert np.array_equal(load_trajectory_pickle(path)["position"], np.ones((2, 2)))


def test_hostile_pickle_is_refused_by_name_and_runs_nothing(tmp_path):
    sentinel = tmp_path / "pwned"
    path = tmp_path / "traj_data.pkl"
    path.write_bytes(pickle.dumps({"position": _Payload(sentinel), "yaw": np.zeros(1)}))
    with pytest.raises(UnsafePickleError, match="system"):
        load_trajectory_pickle(path)
    assert not sentinel.exists()


def test_hostile_dataset_is_skipped_and_runs_nothing(tmp_path):
    root = tmp_path / "data"
    write_trajectory(root, _trajectory("good"))
    write_trajectory(root, _trajectory("evil"))
    sentinel = tmp_path / "pwned"
    (root / "evil" / "traj_data.pkl").write_bytes(
        pickle.dumps({"position": _Payload(sentinel), "yaw": np.zeros(3)}))
    ds = VisualNavDataset(root, on_error="skip")
    assert [r.name for r in ds] == ["good"]
    assert [n for n, _ in ds.skipped] == ["evil"] and "unsafe" in ds.skipped[0][1]
    assert not sentinel.exists()
    # The command line reads the same way: `data info` names the refused file and runs nothing.
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    res = subprocess.run([sys.executable, "-m", "kiterunner.cli", "data", "info", str(root)], capture_output=True,
                         text=True, env=env, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "skipped evil" in res.stdout and "system" in res.stdout
    assert not sentinel.exists()


def test_planted_local_planner_resume_state_runs_nothing(tmp_path):
    from kiterunner.local_planner.train import PURPOSE, STATE_FILE, train
    from kiterunner.outputs import prepare_output_dir

    out = prepare_output_dir(tmp_path / "run", PURPOSE)
    sentinel = tmp_path / "pwned"
    with open(out / STATE_FILE, "wb") as f:
        pickle.dump({"model_config": _Payload(sentinel)}, f)
    with pytest.raises(CheckpointError, match="corrupt"):
        train(tmp_path / "no-data-needed", out, progress=False)
    assert not sentinel.exists()


def test_planted_global_planner_resume_state_runs_nothing(tmp_path):
    from kiterunner.global_planner import GlobalPlannerConfig
    from kiterunner.global_planner.train import STATE_FILE, train
    from kiterunner.outputs import prepare_output_dir

    out = prepare_output_dir(tmp_path / "run", "gp train")
    sentinel = tmp_path / "pwned"
    with open(out / STATE_FILE, "wb") as f:
        pickle.dump({"model": _Payload(sentinel)}, f)
    # Refused before the data are read (the data folder does not even exist).
    with pytest.raises(CheckpointError, match="corrupt"):
        train(tmp_path / "no-data", out, GlobalPlannerConfig(), progress=False)
    assert not sentinel.exists()


def test_random_bytes_resume_state_is_a_clear_error(tmp_path):
    from kiterunner.outputs import read_resume_state

    path = tmp_path / "state.pt"
    path.write_bytes(os.urandom(256))
    with pytest.raises(CheckpointError, match="corrupt"):
        read_resume_state(path, "a test run")


# --- checkpoint folders: one writer and one reader for every part's weights -------------------------------------


def _save_checkpoint(kind: str, folder):
    """A tiny model of `kind`, saved to `folder`; returns (load function, error class)."""
    from kiterunner.local_planner.model import ActionNormaliser

    normaliser = ActionNormaliser(0.2, (0.0, -0.3), (0.4, 0.3))
    if kind == "local_planner":
        from kiterunner.local_planner.config import LocalPlannerConfig
        from kiterunner.local_planner.model import LocalPlanner

        LocalPlanner(LocalPlannerConfig(image_size=16, context_size=1), normaliser).save_pretrained(folder)
        return LocalPlanner.from_pretrained, CheckpointError
    if kind == "global_planner":
        from kiterunner.global_planner.config import GlobalPlannerConfig
        from kiterunner.global_planner.model import TraversabilityUNet

        TraversabilityUNet(GlobalPlannerConfig(base_channels=4, levels=3, path_hidden=8)).save_pretrained(
            folder, {"mean": [0.5, 0.5, 0.5], "std": [0.2, 0.2, 0.2]})
        return TraversabilityUNet.from_pretrained, CheckpointError
    if kind == "gnm":
        from kiterunner.baselines import model_class

        cls = model_class("gnm")
        cls(cls.config_class(image_size=16), normaliser).save_pretrained(folder)
        return cls.from_pretrained, CheckpointError
    from kiterunner.language.matching import MatcherError
    from kiterunner.language.matching_kite import KiteMatcher, KiteMatcherConfig

    KiteMatcher(KiteMatcherConfig(image_size=16, channels=(4, 8))).save_pretrained(folder)
    return KiteMatcher.from_pretrained, MatcherError


@pytest.mark.parametrize("kind", ["local_planner", "global_planner", "gnm", "kite_matcher"])
def test_every_checkpoint_folder_is_refused_by_the_file_at_fault(tmp_path, kind):
    import json

    load, error = _save_checkpoint(kind, tmp_path / "ck")
    load(tmp_path / "ck")
    side_files = sorted(p.name for p in (tmp_path / "ck").glob("*.json"))
    assert "config.json" in side_files
    for name in side_files:
        ok = (tmp_path / "ck" / name).read_bytes()
        (tmp_path / "ck" / name).write_text("{not json")
        with pytest.raises(error, match=f"{name} is unreadable json"):
            load(tmp_path / "ck")
        (tmp_path / "ck" / name).unlink()
        with pytest.raises(error, match=f"lacks {name}"):
            load(tmp_path / "ck")
        (tmp_path / "ck" / name).write_bytes(ok)
        json.loads(ok)
    (tmp_path / "ck" / "model.safetensors").unlink()
    with pytest.raises(error, match="lacks model.safetensors"):
        load(tmp_path / "ck")


@pytest.mark.parametrize("kind", ["local_planner", "global_planner", "gnm"])
def test_weights_labelled_for_another_part_are_refused_by_name(tmp_path, kind):
    """A model's folder whose weights file another part wrote (same layout, wrong label) is refused, naming both."""
    from safetensors.torch import load_file, save_file

    load, error = _save_checkpoint(kind, tmp_path / "ck")
    weights = tmp_path / "ck" / "model.safetensors"
    save_file(load_file(str(weights)), str(weights), metadata={"format": "pt", "kind": "kiterunner-baseline-vint"})
    with pytest.raises(error, match="holds kiterunner-baseline-vint weights, not"):
        load(tmp_path / "ck")
    save_file(load_file(str(weights)), str(weights))
    with pytest.raises(error, match="holds unlabelled weights"):
        load(tmp_path / "ck")


def test_a_checkpoint_save_that_fails_midway_leaves_the_old_files_whole(tmp_path, monkeypatch):
    import safetensors.torch
    import torch

    from kiterunner.outputs import read_checkpoint_json, write_checkpoint

    write_checkpoint(tmp_path, {"w": torch.ones(3)}, {"format": "pt"}, {"config.json": {"a": 1}})
    before = (tmp_path / "model.safetensors").read_bytes()

    def half_written(tensors, filename, metadata=None):
        with open(filename, "wb") as f:
            f.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(safetensors.torch, "save_file", half_written)
    with pytest.raises(OSError, match="disk full"):
        write_checkpoint(tmp_path, {"w": torch.zeros(3)}, {"format": "pt"}, {"config.json": {"a": 2}})
    assert (tmp_path / "model.safetensors").read_bytes() == before
    assert read_checkpoint_json(tmp_path, ("config.json",), "test checkpoint") == [{"a": 1}]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.json", "model.safetensors"]
