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
