"""Tests for the visualnav (GNM / ViNT / NoMaD) dataset reader and writer."""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest
import yaml
from PIL import Image

from kiterunner.data.visualnav import (
    Trajectory,
    TrajectoryRecord,
    VisualNavDataset,
    is_complete,
    split_names,
    write_data_config,
    write_splits,
    write_trajectory,
)
from kiterunner.errors import DatasetError

H, W = 12, 16


def smooth_image(rng: np.random.Generator) -> np.ndarray:
    """A smooth HxWx3 uint8 image (gradients plus an offset) that JPEG keeps close."""
    yy, xx = np.mgrid[0:H, 0:W]
    chans = []
    for _ in range(3):
        a, b, c = rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(60, 190)
        chans.append(c + a * (yy - H / 2) + b * (xx - W / 2))
    return np.clip(np.stack(chans, axis=-1), 0, 255).astype(np.uint8)


def make_traj(name: str, T: int = 5, seed: int = 0, with_extras: bool = True) -> Trajectory:
    rng = np.random.default_rng(seed)
    positions = np.cumsum(rng.normal(size=(T, 2)), axis=0)
    yaws = rng.uniform(-np.pi, np.pi, size=T)
    images = [smooth_image(rng) for _ in range(T)]
    extras = None
    if with_extras:
        gps = [[37.0 + 1e-5 * t, -122.0 + 1e-5 * t, 1] for t in range(T)]
        gps[1] = [None, None, 0]  # dropout
        extras = {
            "timestamps": (np.arange(T) * 0.25).tolist(),
            "gps": gps,
            "heading": np.asarray(yaws + rng.normal(scale=0.1, size=T)),  # numpy -> list on write
            "park": {"kind": "meadow", "seed": seed},
            "record_hz": 4.0,
            "events": [{"type": "collision", "t": 0.5, "x": 1.0, "y": 2.0, "obstacle": "tree"}],
            "custom_key": {"nested": [1, 2, {"a": "b"}]},
        }
    return Trajectory(name=name, positions=positions, yaws=yaws, images=images, extras=extras)


def expected_extras(traj: Trajectory) -> dict:
    extras = dict(traj.extras)
    extras["heading"] = np.asarray(extras["heading"]).tolist()
    return extras


# ----------------------------------------------------------------------------- round trip


def test_round_trip(tmp_path):
    trajs = [make_traj(f"traj_{i}", T=4 + i, seed=i) for i in range(3)]
    for tr in trajs:
        path = write_trajectory(tmp_path, tr)
        assert path == tmp_path / tr.name
        assert is_complete(tmp_path, tr.name)

    ds = VisualNavDataset(tmp_path)
    assert ds.names == [t.name for t in trajs]
    assert len(ds) == 3
    assert ds.skipped == []
    for tr, rec in zip(trajs, ds):
        assert isinstance(rec, TrajectoryRecord)
        assert rec.name == tr.name and rec.path == tmp_path / tr.name
        assert rec.num_frames == len(tr.positions)
        np.testing.assert_array_equal(rec.positions, tr.positions)
        np.testing.assert_array_equal(rec.yaws, tr.yaws)
        assert rec.positions.dtype == np.float64 and rec.yaws.shape == (rec.num_frames,)
        assert rec.extras == expected_extras(tr)
        images = rec.load_images()
        assert len(images) == rec.num_frames
        for got, want in zip(images, tr.images):
            assert got.shape == (H, W, 3) and got.dtype == np.uint8
            assert np.abs(got.astype(float) - want.astype(float)).mean() < 3
        assert len(rec.load_images([0, 2])) == 2
    assert ds["traj_1"] is ds[1]
    assert ds[-1].name == "traj_2"


def test_layout_matches_upstream(tmp_path):
    tr = make_traj("run_000", T=3)
    write_trajectory(tmp_path, tr)
    folder = tmp_path / "run_000"
    assert sorted(os.listdir(tmp_path)) == ["run_000"]
    assert sorted(os.listdir(folder)) == ["0.jpg", "1.jpg", "2.jpg", "kiterunner.json", "traj_data.pkl"]
    with open(folder / "traj_data.pkl", "rb") as f:
        data = pickle.load(f)
    assert set(data) == {"position", "yaw"}
    assert data["position"].shape == (3, 2) and data["position"].dtype == np.float64
    assert data["yaw"].shape == (3,) and data["yaw"].dtype == np.float64
    with Image.open(folder / "0.jpg") as im:
        assert im.format == "JPEG" and im.mode == "RGB" and im.size == (W, H)

    # Without extras there is no side file.
    write_trajectory(tmp_path, make_traj("plain", T=2, with_extras=False))
    assert "kiterunner.json" not in os.listdir(tmp_path / "plain")
    assert VisualNavDataset(tmp_path)["plain"].extras is None


# ----------------------------------------------------------------------------- splits and config


def test_splits_round_trip(tmp_path):
    names = [f"t{i}" for i in range(5)]
    for i, n in enumerate(names):
        write_trajectory(tmp_path, make_traj(n, T=2, seed=i, with_extras=False))
    write_splits(tmp_path, "kr_park", train=["t3", "t0", "t1"], test=["t4"])
    split_file = tmp_path / "data_splits" / "kr_park" / "train" / "traj_names.txt"
    assert split_file.read_text().splitlines() == ["t3", "t0", "t1"]
    assert (tmp_path / "data_splits" / "kr_park" / "test" / "traj_names.txt").read_text() == "t4\n"

    assert VisualNavDataset(tmp_path, dataset_name="kr_park", split="train").names == ["t3", "t0", "t1"]
    # dataset_name may be omitted when exactly one dataset has splits
    assert VisualNavDataset(tmp_path, split="test").names == ["t4"]
    # split=None takes every trajectory folder and ignores data_splits/
    assert VisualNavDataset(tmp_path).names == names

    # explicit splits_dir (upstream keeps it outside the data folder)
    other = tmp_path.parent / (tmp_path.name + "_splits")
    (other / "kr_park" / "test").mkdir(parents=True)
    (other / "kr_park" / "test" / "traj_names.txt").write_text("t2\n\nt1\n")
    ds = VisualNavDataset(tmp_path, dataset_name="kr_park", split="test", splits_dir=other)
    assert ds.names == ["t2", "t1"]

    with pytest.raises(DatasetError, match="traj_names.txt"):
        VisualNavDataset(tmp_path, dataset_name="kr_park", split="train", splits_dir=other)
    write_splits(tmp_path, "second", train=["t0"], test=[])
    with pytest.raises(DatasetError, match="dataset_name"):
        VisualNavDataset(tmp_path, split="train")


def test_data_config_round_trip_and_merge(tmp_path):
    (tmp_path / "data_config.yaml").write_text(
        yaml.safe_dump({"recon": {"metric_waypoint_spacing": 0.25, "other": 1}, "action_stats": {"min": [-2.5, -4], "max": [5, 4]}})
    )
    write_data_config(tmp_path, "kr_park", 0.3, negative_mining=True)
    write_data_config(tmp_path, "recon", 0.26)  # updating keeps this entry's other keys
    config = yaml.safe_load((tmp_path / "data_config.yaml").read_text())
    assert config["recon"] == {"metric_waypoint_spacing": 0.26, "other": 1}
    assert config["kr_park"] == {"metric_waypoint_spacing": 0.3, "negative_mining": True}
    assert config["action_stats"] == {"min": [-2.5, -4], "max": [5, 4]}

    write_data_config(tmp_path, "kr_park", 0.3, action_stats={"min": np.array([-1.0, -2.0]), "max": [3, 4]})
    write_trajectory(tmp_path, make_traj("a", T=2, with_extras=False))
    ds = VisualNavDataset(tmp_path, dataset_name="kr_park")
    assert ds.data_config["action_stats"] == {"min": [-1.0, -2.0], "max": [3.0, 4.0]}
    assert ds.data_config["recon"]["metric_waypoint_spacing"] == 0.26
    assert ds.metric_waypoint_spacing == 0.3
    assert VisualNavDataset(tmp_path, dataset_name="recon").metric_waypoint_spacing == 0.26
    assert VisualNavDataset(tmp_path, dataset_name="scand").metric_waypoint_spacing is None


def test_no_data_config(tmp_path):
    write_trajectory(tmp_path, make_traj("a", T=2, with_extras=False))
    ds = VisualNavDataset(tmp_path)
    assert ds.data_config == {}
    assert ds.metric_waypoint_spacing is None


# ----------------------------------------------------------------------------- public-dataset shape


def test_reads_public_dataset_shape(tmp_path):
    rng = np.random.default_rng(7)
    T = 4
    folder = tmp_path / "jackal_2019-08-02-16-23-30_0_r00"
    folder.mkdir()
    positions = rng.normal(size=(T, 2)).astype(np.float32)
    yaws = rng.normal(size=(T, 1)).astype(np.float32)
    with open(folder / "traj_data.pkl", "wb") as f:
        pickle.dump({"position": positions, "yaw": yaws}, f)
    for t in range(T + 2):  # more jpgs than positions
        Image.fromarray(smooth_image(rng)).save(folder / f"{t}.jpg")
    # a grayscale frame gets converted to RGB
    Image.fromarray(np.full((H, W), 100, np.uint8), mode="L").save(folder / "3.jpg")
    (tmp_path / "data_splits" / "recon" / "train").mkdir(parents=True)
    (tmp_path / "data_splits" / "recon" / "train" / "traj_names.txt").write_text(folder.name + "\n")

    for ds in (VisualNavDataset(tmp_path), VisualNavDataset(tmp_path, split="train")):
        rec = ds[0]
        assert rec.name == folder.name
        assert rec.num_frames == T
        assert rec.extras is None
        assert rec.positions.dtype == np.float64 and rec.positions.shape == (T, 2)
        assert rec.yaws.dtype == np.float64 and rec.yaws.shape == (T,)
        np.testing.assert_allclose(rec.yaws, yaws[:, 0])
        img = rec.load_image(3)
        assert img.shape == (H, W, 3) and img.dtype == np.uint8
        assert np.abs(img.astype(int) - 100).max() <= 2


# ----------------------------------------------------------------------------- errors


def _broken_dataset(tmp_path):
    write_trajectory(tmp_path, make_traj("good", T=3, with_extras=False))
    write_trajectory(tmp_path, make_traj("nopkl", T=3, with_extras=False))
    os.remove(tmp_path / "nopkl" / "traj_data.pkl")
    write_trajectory(tmp_path, make_traj("noframe", T=3, with_extras=False))
    os.remove(tmp_path / "noframe" / "1.jpg")
    write_trajectory(tmp_path, make_traj("badpkl", T=3, with_extras=False))
    (tmp_path / "badpkl" / "traj_data.pkl").write_bytes(b"not a pickle")
    write_trajectory(tmp_path, make_traj("mismatch", T=3, with_extras=False))
    with open(tmp_path / "mismatch" / "traj_data.pkl", "wb") as f:
        pickle.dump({"position": np.zeros((3, 2)), "yaw": np.zeros(2)}, f)


@pytest.mark.parametrize(
    "name, pattern",
    [("nopkl", "traj_data.pkl missing"), ("noframe", "1.jpg"), ("badpkl", "unreadable"), ("mismatch", "mismatched")],
)
def test_bad_trajectory_raises(tmp_path, name, pattern):
    _broken_dataset(tmp_path)
    write_splits(tmp_path, "d", train=["good", name], test=[])
    with pytest.raises(DatasetError, match=f"'{name}'.*{pattern}"):
        VisualNavDataset(tmp_path, split="train")


def test_bad_trajectories_skipped_with_warning(tmp_path):
    _broken_dataset(tmp_path)
    with pytest.warns(UserWarning) as record:
        ds = VisualNavDataset(tmp_path, on_error="skip")
    assert ds.names == ["good"]
    assert sorted(n for n, _ in ds.skipped) == ["badpkl", "mismatch", "noframe", "nopkl"]
    messages = " ".join(str(w.message) for w in record)
    for name in ("badpkl", "mismatch", "noframe", "nopkl"):
        assert f"'{name}'" in messages
    with pytest.raises(DatasetError):
        VisualNavDataset(tmp_path)


def test_missing_frame_at_load_time(tmp_path):
    write_trajectory(tmp_path, make_traj("a", T=3, with_extras=False))
    rec = VisualNavDataset(tmp_path)["a"]
    os.remove(tmp_path / "a" / "2.jpg")
    with pytest.raises(DatasetError, match="'a'.*frame 2"):
        rec.load_image(2)


def test_missing_root_and_split_entry(tmp_path):
    with pytest.raises(DatasetError, match="does not exist"):
        VisualNavDataset(tmp_path / "nope")
    write_trajectory(tmp_path, make_traj("a", T=2, with_extras=False))
    write_splits(tmp_path, "d", train=["a", "ghost"], test=[])
    with pytest.raises(DatasetError, match="'ghost'"):
        VisualNavDataset(tmp_path, split="train")
    with pytest.warns(UserWarning, match="ghost"):
        assert VisualNavDataset(tmp_path, split="train", on_error="skip").names == ["a"]


def test_write_refuses_to_overwrite(tmp_path):
    write_trajectory(tmp_path, make_traj("a", T=2, seed=1))
    before = (tmp_path / "a" / "traj_data.pkl").read_bytes()
    with pytest.raises(DatasetError, match="'a'.*exists"):
        write_trajectory(tmp_path, make_traj("a", T=3, seed=2))
    assert (tmp_path / "a" / "traj_data.pkl").read_bytes() == before
    assert not (tmp_path / ".partial-a").exists()


def test_partial_folder_ignored_then_replaced(tmp_path):
    write_trajectory(tmp_path, make_traj("done", T=2, with_extras=False))
    partial = tmp_path / ".partial-b"
    partial.mkdir()
    (partial / "0.jpg").write_bytes(b"half a jpeg")
    (partial / "junk.txt").write_text("leftover")
    assert not is_complete(tmp_path, "b")
    assert VisualNavDataset(tmp_path).names == ["done"]

    tr = make_traj("b", T=3)
    write_trajectory(tmp_path, tr)
    assert not partial.exists()
    assert is_complete(tmp_path, "b")
    assert sorted(os.listdir(tmp_path / "b")) == ["0.jpg", "1.jpg", "2.jpg", "kiterunner.json", "traj_data.pkl"]
    ds = VisualNavDataset(tmp_path)
    assert ds.names == ["b", "done"]
    np.testing.assert_array_equal(ds["b"].positions, tr.positions)


def test_failed_write_leaves_nothing(tmp_path):
    tr = make_traj("a", T=2, with_extras=False)
    tr.images = [tr.images[0], np.zeros((H, W), np.uint8)]  # wrong shape, caught at write time
    with pytest.raises(DatasetError, match="image 1"):
        write_trajectory(tmp_path, tr)
    assert os.listdir(tmp_path) == []


# ----------------------------------------------------------------------------- validation


def test_invalid_trajectory():
    rng = np.random.default_rng(0)
    imgs = [smooth_image(rng) for _ in range(3)]
    with pytest.raises(DatasetError, match="'t'.*lengths"):
        Trajectory("t", np.zeros((3, 2)), np.zeros(2), imgs)
    with pytest.raises(DatasetError, match="'t'.*lengths"):
        Trajectory("t", np.zeros((3, 2)), np.zeros(3), imgs[:2])
    with pytest.raises(DatasetError, match="'t'.*at least 2"):
        Trajectory("t", np.zeros((1, 2)), np.zeros(1), imgs[:1])
    with pytest.raises(DatasetError, match="'t'.*timestamps"):
        Trajectory("t", np.zeros((3, 2)), np.zeros(3), imgs, extras={"timestamps": [0.0, 1.0]})
    for bad in ("", "a/b", ".hidden", "..", "data_splits"):
        with pytest.raises(DatasetError, match="invalid trajectory name"):
            Trajectory(bad, np.zeros((3, 2)), np.zeros(3), imgs)
    tr = Trajectory("ok", np.zeros((3, 2), np.float32), np.zeros((3, 1)), imgs)
    assert tr.positions.dtype == np.float64 and tr.yaws.shape == (3,)


# ----------------------------------------------------------------------------- split_names


def test_split_names_deterministic_and_stable():
    names = [f"traj_{i:04d}" for i in range(200)]
    train, test = split_names(names, test_fraction=0.2, seed=3)
    assert (train, test) == split_names(names, test_fraction=0.2, seed=3)
    assert sorted(train + test) == sorted(names) and not set(train) & set(test)
    assert 20 <= len(test) <= 60
    more = names + [f"extra_{i}" for i in range(100)]
    train2, test2 = split_names(more, test_fraction=0.2, seed=3)
    assert set(train) <= set(train2) and set(test) <= set(test2)
    assert [n for n in train2 if n in set(names)] == train  # order preserved
    assert split_names(names, test_fraction=0.2, seed=4) != (train, test)
    assert split_names(names, test_fraction=0.0)[1] == []
    assert split_names(names, test_fraction=1.0)[0] == []
