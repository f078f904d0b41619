"""Interoperability with the visualnav-transformer training code (GNM / ViNT / NoMaD): the format facts it relies
on, `data export --for visualnav`, and reading folders laid out the way its processing scripts write them."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
import yaml
from PIL import Image

from kiterunner.cli import main
from kiterunner.data.export import ExportConfig, clean_pieces, export_visualnav
from kiterunner.data.peer import PEER_SPACING, crop_to_aspect, fit_frame, known_spacing, normalise_deltas, \
    parse_image_size, peer_action_stats, waypoint_deltas
from kiterunner.data.visualnav import Trajectory, VisualNavDataset, load_trajectory_pickle, split_with_test, \
    write_dataset_files, write_trajectory
from kiterunner.errors import ConfigError, DatasetError
from kiterunner.local_planner.data import FrameStore, load_dataset, spacing_scales, trajectory_spacings

BLUE = (0, 0, 255)


def _frame(size: tuple[int, int] = (48, 48)) -> np.ndarray:
    """A grey frame whose top eighth is blue: a 4:3 centre crop of a square frame cuts the blue band away."""
    w, h = size
    img = np.full((h, w, 3), 128, np.uint8)
    img[: h // 8] = BLUE
    return img


def _drive(name: str, n: int = 60, *, manoeuvre: tuple[float, float] | None = None, event_t: float | None = None,
           reverse_at: int | None = None, hz: float = 5.0, speed: float = 1.0, turn: float = 0.02) -> Trajectory:
    """A drive at `speed` m/s turning gently, with an optional bump manoeuvre (whose second half reverses), a
    collision event and a single reversing step outside any manoeuvre."""
    t = np.arange(n) / hz
    yaw = 0.4 + turn * np.arange(n)
    step = np.full(n, speed / hz)
    if manoeuvre is not None:
        inside = (t >= manoeuvre[0]) & (t <= manoeuvre[1])
        idx = np.flatnonzero(inside)
        step[idx[len(idx) // 2:]] = -0.3 / hz
    if reverse_at is not None:
        step[reverse_at] = -0.05
    pos = np.zeros((n, 2))
    for i in range(1, n):
        pos[i] = pos[i - 1] + step[i] * np.array([math.cos(yaw[i - 1]), math.sin(yaw[i - 1])])
    extras = {"timestamps": t.tolist(), "heading": yaw.tolist(), "gps": [[37.0, -122.0, 1]] * n, "record_hz": hz,
              "park": {"kind": "structured", "seed": 3}, "map": "maps/structured_s0003/ortho.tif",
              "manoeuvres": [list(manoeuvre)] if manoeuvre else [],
              "events": [{"type": "collision", "t": event_t, "x": 0.0, "y": 0.0}] if event_t is not None else []}
    return Trajectory(name, pos, yaw, [_frame() for _ in range(n)], extras)


@pytest.fixture()
def collection(tmp_path):
    """A kiterunner-like collection: three drives, two with bump manoeuvres, one with a lone reversing step."""
    root = tmp_path / "collection"
    drives = [_drive("structured_s0003_t000", manoeuvre=(4.0, 6.0), event_t=5.0),
              _drive("structured_s0003_t001", reverse_at=30),
              _drive("structured_s0003_t002", n=40, manoeuvre=(0.0, 1.0), event_t=7.0)]
    for d in drives:
        write_trajectory(root, d)
    write_dataset_files(root, "kiterunner_structured", {d.name: [d.name] for d in drives})
    return root


# ----------------------------------------------------------------------------- format facts


def test_collected_dataset_holds_the_format_the_peer_reads(tmp_path, capsys):
    out = tmp_path / "ds"
    assert main(["data", "collect", "--kind", "structured", "--seeds", "0", "--per-park", "2", "--size", "60",
                 "--image-size", "40x30", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    ds = VisualNavDataset(out)
    assert len(ds) == 2
    for rec in ds:
        data = load_trajectory_pickle(rec.path / "traj_data.pkl")
        assert set(data) == {"position", "yaw"}
        assert data["position"].dtype == np.float64 and data["position"].shape == (rec.num_frames, 2)
        assert data["yaw"].dtype == np.float64 and data["yaw"].shape == (rec.num_frames,)
        jpgs = sorted(p.name for p in rec.path.glob("*.jpg"))
        assert jpgs == sorted(f"{t}.jpg" for t in range(rec.num_frames))
        with Image.open(rec.path / "0.jpg") as im:
            assert im.size == (40, 30)  # --image-size WxH: a 4:3 frame the peer's crop keeps whole
    splits = out / "data_splits" / "kiterunner_structured"
    train = (splits / "train" / "traj_names.txt").read_text().splitlines()
    test = (splits / "test" / "traj_names.txt").read_text().splitlines()
    assert sorted(train + test) == ds.names and len(test) == 1  # two drives: one is the test split
    config = yaml.safe_load((out / "data_config.yaml").read_text())
    entry = config["kiterunner_structured"]
    steps = np.concatenate([np.linalg.norm(np.diff(r.positions, axis=0), axis=1) for r in ds])
    assert entry["metric_waypoint_spacing"] == pytest.approx(steps[steps > 1e-3].mean())
    stats = entry["dataset_action_stats"]
    deltas = np.concatenate([waypoint_deltas(r.positions, r.yaws, entry["metric_waypoint_spacing"]) for r in ds])
    normalised = normalise_deltas(deltas, stats)
    assert normalised.min() >= -1 - 1e-3 and normalised.max() <= 1 + 1e-3
    # The printed entry is what a user pastes into the peer's package file.
    assert "only from their own package's data_config.yaml" in printed
    pasted = yaml.safe_load(printed[printed.index("kiterunner_structured:"):printed.index("and set its")])
    assert pasted == {"kiterunner_structured": {"metric_waypoint_spacing":
                                                round(entry["metric_waypoint_spacing"], 4)}}
    widened = yaml.safe_load(printed[printed.index("action_stats:"):printed.index("The collection keeps")])
    assert np.all(np.asarray(widened["action_stats"]["min"]) <= stats["min"])
    assert np.all(np.asarray(widened["action_stats"]["max"]) >= stats["max"])
    assert "data export --for visualnav" in printed


def test_action_stats_are_robot_frame_deltas_in_units_of_spacing():
    # Driving north (yaw pi/2) at 0.5 m a frame: each delta is one spacing straight ahead.
    n = 20
    north = np.stack([np.zeros(n), 0.5 * np.arange(n)], axis=1)
    d = waypoint_deltas(north, np.full(n, math.pi / 2), spacing=0.5)
    assert d.shape == (n - 8, 8, 2)
    np.testing.assert_allclose(d[..., 0], 1.0, atol=1e-9)
    np.testing.assert_allclose(d[..., 1], 0.0, atol=1e-9)
    # A left turn: y (left) grows along the horizon.
    yaw = 0.1 * np.arange(n)
    pos = np.cumsum(np.stack([np.cos(yaw), np.sin(yaw)], axis=1), axis=0)
    left = waypoint_deltas(pos, yaw, spacing=1.0)
    assert np.all(left[:, 1:, 1] > 0)
    from kiterunner.geo import to_robot_frame

    np.testing.assert_allclose(np.cumsum(left[5], axis=0), to_robot_frame(pos[6:14], pos[5], float(yaw[5])))
    # Bounds over samples: every normalised value in [-1, 1]; the raw world-frame per-frame deltas that collections
    # used to write as action_stats would push most of them outside.
    stats = peer_action_stats([(pos, yaw), (north, np.full(n, math.pi / 2))], spacing=0.8)
    all_deltas = np.concatenate([waypoint_deltas(pos, yaw, 0.8), waypoint_deltas(north, np.full(n, math.pi / 2), 0.8)])
    inside = normalise_deltas(all_deltas, stats)
    assert inside.min() >= -1 - 1e-3 and inside.max() <= 1 + 1e-3
    world = np.concatenate([np.diff(pos, axis=0), np.diff(north, axis=0)])
    raw = {"min": world.min(axis=0), "max": world.max(axis=0)}
    assert (np.abs(normalise_deltas(all_deltas, raw)) > 1).mean() > 0.25
    with pytest.raises(ConfigError, match="more than 8 frames"):
        peer_action_stats([(pos[:8], yaw[:8])], spacing=1.0)


def test_splits_keep_a_test_trajectory():
    # Two trajectories that both hash into train with a 10 % test fraction still give one test trajectory.
    train, test = split_with_test({"a": ["a"], "b": ["b"]}, 0.1)
    assert len(train) == 1 and len(test) == 1
    # Pieces of one drive stay together; a single drive's last piece is the test split.
    assert split_with_test({"d": ["d_0", "d_1", "d_2"]}) == (["d_0", "d_1"], ["d_2"])
    groups = {f"g{i}": [f"g{i}_0", f"g{i}_1"] for i in range(30)}
    train, test = split_with_test(groups, 0.2)
    assert test and train and {n[:-2] for n in test}.isdisjoint({n[:-2] for n in train})
    assert split_with_test({"a": ["a"]}) == (["a"], [])  # one trajectory: nothing to hold out
    assert split_with_test({"a": ["a"], "b": ["b"]}, 0.999)[0]  # and never an empty train split


def test_image_sizes_and_the_peer_crop():
    assert parse_image_size("160x120") == (160, 120) and parse_image_size("96") == (96, 96)
    for bad in ("160x", "axb", "8x8", "1x2x3"):
        with pytest.raises(ConfigError, match="image size"):
            parse_image_size(bad)
    # The peer's centre crop to 4:3 (sizes truncated): a square 96x96 frame loses a quarter of its rows.
    assert crop_to_aspect(np.zeros((96, 96, 3), np.uint8)).shape == (72, 96, 3)
    assert crop_to_aspect(np.zeros((720, 1280, 3), np.uint8)).shape == (720, 960, 3)
    out = fit_frame(_frame((48, 48)), (32, 24))
    assert out.shape == (24, 32, 3) and not np.any(np.all(out == BLUE, axis=-1))  # cropped, not squashed


# ----------------------------------------------------------------------------- export


def test_export_cuts_at_manoeuvres_events_and_reversing(collection, tmp_path):
    ds = VisualNavDataset(collection)
    # Drive 0: manoeuvre 4-6 s = frames 20-30 (the event at 5 s is inside it).
    assert clean_pieces(ds["structured_s0003_t000"], 12) == [(0, 20), (31, 60)]
    # Drive 1: the reversing step from frame 29 to 30 ends a piece.
    assert clean_pieces(ds["structured_s0003_t001"], 12) == [(0, 30), (30, 60)]
    # Drive 2: manoeuvre 0-1 s = frames 0-5; the collision event at 7 s (frame 35) cuts too; 36-39 is too short.
    assert clean_pieces(ds["structured_s0003_t002"], 12) == [(6, 35)]

    out = tmp_path / "export"
    files = export_visualnav(collection, out, ExportConfig(image_size=(32, 24)), progress=False)
    exported = VisualNavDataset(out)
    assert exported.names == sorted(["structured_s0003_t000_0", "structured_s0003_t000_1", "structured_s0003_t001_0",
                                     "structured_s0003_t001_1", "structured_s0003_t002_0"])
    piece = exported["structured_s0003_t000_1"]
    np.testing.assert_array_equal(piece.positions, ds["structured_s0003_t000"].positions[31:60])
    assert piece.extras["timestamps"] == ds["structured_s0003_t000"].extras["timestamps"][31:60]
    assert piece.extras["source"] == {"trajectory": "structured_s0003_t000", "frames": [31, 60]}
    assert "manoeuvres" not in piece.extras and "events" not in piece.extras and "map" not in piece.extras
    img = piece.load_image(0)
    assert img.shape == (24, 32, 3) and img[0].mean(axis=0)[2] < 200  # the blue band was cropped away
    for rec in exported:
        from kiterunner.data.export import step_progress

        assert np.all(step_progress(rec.positions, rec.yaws) > 0)  # nothing reverses in an export
    assert sorted(files.train + files.test) == exported.names and files.test
    by_drive = lambda names: {n.rsplit("_", 1)[0] for n in names}  # noqa: E731
    assert by_drive(files.train).isdisjoint(by_drive(files.test))  # a drive's pieces share a split
    assert yaml.safe_load((out / "data_config.yaml").read_text())["kiterunner"]["metric_waypoint_spacing"] == \
        pytest.approx(0.2, abs=1e-6)


def test_export_resumes_and_never_overwrites(collection, tmp_path, capsys):
    out = tmp_path / "export"
    args = ["data", "export", "--for", "visualnav", str(collection), "--out", str(out), "--image-size", "32x24"]
    assert main(args) == 0
    assert "train and" in capsys.readouterr().out
    names = VisualNavDataset(out).names
    stamps = {n: (out / n / "traj_data.pkl").stat().st_mtime_ns for n in names}
    victim = names[1]
    import shutil

    shutil.rmtree(out / victim)
    assert main(args) == 0
    assert VisualNavDataset(out).names == names
    assert all((out / n / "traj_data.pkl").stat().st_mtime_ns == stamps[n] for n in names if n != victim)
    assert main([*args[:-1], "40x30"]) == 2
    assert "other settings" in capsys.readouterr().err
    stranger = tmp_path / "stranger"
    stranger.mkdir()
    (stranger / "notes.txt").write_text("mine")
    assert main([*args[:6], str(stranger)]) == 2
    assert (stranger / "notes.txt").read_text() == "mine"
    assert main([*args[:6], str(collection / "inside")]) == 2  # never into the source


def test_export_refuses_a_collection_with_one_clean_stretch(tmp_path):
    root = tmp_path / "one"
    write_trajectory(root, _drive("structured_s0003_t000", n=30))
    with pytest.raises(DatasetError, match="needs two or more"):
        export_visualnav(root, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


# ----------------------------------------------------------------------------- reading the peer's layout


def _peer_processed(tmp_path, frame_size=(160, 120)):
    """A dataset folder as the peer's process_bags.py writes it (<bag>_<i>/0.jpg.., traj_data.pkl of numpy arrays),
    with its splits outside as data_split.py writes them (DIR/<dataset>/{train,test}/traj_names.txt)."""
    root = tmp_path / "datasets" / "recon"
    rng = np.random.default_rng(0)
    names = [f"jackal_2019-08-02-16-23-30_{i}" for i in range(4)]
    for i, name in enumerate(names):
        folder = root / name
        folder.mkdir(parents=True)
        n = 20 + i
        yaw = np.cumsum(rng.normal(0, 0.05, n))
        pos = np.cumsum(0.25 * np.stack([np.cos(yaw), np.sin(yaw)], axis=1), axis=0)
        with open(folder / "traj_data.pkl", "wb") as f:
            pickle.dump({"position": pos, "yaw": yaw}, f)
        w, h = frame_size
        for t in range(n):
            img = np.full((h, w, 3), 128, np.uint8)
            img[:, : w // 8] = (255, 0, 0)  # red side bands that a 4:3 crop of a wide frame removes
            img[:, -(w // 8):] = (255, 0, 0)
            Image.fromarray(img).save(folder / f"{t}.jpg")
    splits = tmp_path / "data_splits"
    for split, members in (("train", names[:3]), ("test", names[3:])):
        (splits / "recon" / split).mkdir(parents=True)
        (splits / "recon" / split / "traj_names.txt").write_text("".join(f"{n}\n" for n in members))
    return root, splits, names


def test_reads_a_folder_laid_out_by_the_peers_scripts(tmp_path):
    root, splits, names = _peer_processed(tmp_path)
    for where in (splits, splits / "recon"):  # the splits folder, or that dataset's folder in it
        records, skipped = load_dataset(root, "train", splits_dir=where)
        assert [r.name for r in records] == names[:3] and not skipped
        assert {r.dataset for r in records} == {"recon"}
    test_records, _ = load_dataset(root, "test", splits_dir=splits)
    assert [r.name for r in test_records] == names[3:]
    # The peer's spacing of RECON, with no data_config.yaml in the folder; an override wins.
    np.testing.assert_allclose(trajectory_spacings(root, records), 0.25)
    np.testing.assert_allclose(trajectory_spacings(root, records, {"recon": 0.3}), 0.3)
    with pytest.raises(ConfigError, match="not in the data"):
        trajectory_spacings(root, records, {"scand": 0.3})
    # Read without splits, the folder's name names the dataset.
    every, _ = load_dataset(root, split=None)
    assert len(every) == 4 and trajectory_spacings(root, every)[0] == 0.25
    with pytest.raises(DatasetError, match="does not exist"):
        load_dataset(root, "train", splits_dir=tmp_path / "nowhere")


def test_known_spacings_and_per_dataset_scales(tmp_path):
    assert PEER_SPACING == {"recon": 0.25, "scand": 0.38, "go_stanford": 0.12, "sacson": 0.255,
                            "tartan_drive": 0.72}
    assert known_spacing("GoStanford") == 0.12 and known_spacing("go_stanford2") == 0.12
    assert known_spacing("SCAND") == 0.38 and known_spacing("my_robot") is None
    from kiterunner.data.visualnav import write_data_config, write_splits

    # Two public datasets in one folder: each keeps its own spacing and is scaled to the model's.
    root = tmp_path / "mix"
    for i in range(2):
        for prefix in "rs":
            drive = _drive(f"{prefix}{i}", n=12)
            drive.extras = None  # public datasets have no side file
            write_trajectory(root, drive)
    write_splits(root, "recon", ["r0"], ["r1"])
    write_splits(root, "scand", ["s0"], ["s1"])
    records, _ = load_dataset(root, "train")
    reference, scales = spacing_scales(root, records)
    assert [r.dataset for r in records] == ["recon", "scand"]
    assert reference == pytest.approx((0.25 + 0.38) / 2)
    np.testing.assert_allclose(scales, [reference / 0.25, reference / 0.38])
    # kiterunner's two park kinds are one simulated robot: one spacing (their mean), no scaling between them.
    sim = tmp_path / "sim"
    for kind in ("structured", "unstructured"):
        write_trajectory(sim, _drive(f"{kind}_s0003_t000", n=12))
        write_splits(sim, f"kiterunner_{kind}", [f"{kind}_s0003_t000"], [])
    write_data_config(sim, "kiterunner_structured", 0.16)
    write_data_config(sim, "kiterunner_unstructured", 0.18)
    records, _ = load_dataset(sim, "train")
    reference, scales = spacing_scales(sim, records)
    assert reference == pytest.approx(0.17) and np.all(scales == 1.0)
    np.testing.assert_allclose(trajectory_spacings(sim, records), [0.16, 0.18])


def test_wide_frames_are_cropped_to_4_3_for_the_local_planner(tmp_path):
    root, splits, _ = _peer_processed(tmp_path, frame_size=(64, 36))  # 16:9
    records, _ = load_dataset(root, "train", splits_dir=splits)
    store = FrameStore.load(records[:1], 16, progress=False)
    frames = store.frames.numpy()
    assert frames.shape[1:] == (3, 16, 16)
    red = (frames[:, 0] > 200) & (frames[:, 1] < 60)
    assert not red.any()  # the side bands lie outside the 4:3 crop


def test_lp_and_gp_train_take_a_splits_folder_and_spacing(tmp_path, capsys):
    root, splits, names = _peer_processed(tmp_path, frame_size=(32, 24))
    run = tmp_path / "run"
    assert main(["lp", "train", "--data", str(root), "--splits", str(splits), "--spacing", "recon=0.3",
                 "--steps", "1", "--batch-size", "2", "--image-size", "16", "--out", str(run)]) == 0
    assert "on 3 trajectories" in capsys.readouterr().out  # the train split only
    from kiterunner.local_planner.model import LocalPlanner

    assert LocalPlanner.from_pretrained(run).normaliser.metric_waypoint_spacing == pytest.approx(0.3)
    assert main(["lp", "train", "--data", str(root), "--spacing", "recon", "--out", str(tmp_path / "r2")]) == 2
    assert "DATASET=METRES" in capsys.readouterr().err
    # gp train: only the train split labels the maps.
    from kiterunner.global_planner.train import train_split_only

    by_map = {"maps/a/ortho.tif": list(VisualNavDataset(root))}
    kept = train_split_only(by_map, root, splits)
    assert [r.name for r in kept["maps/a/ortho.tif"]] == names[:3]
    with pytest.raises(DatasetError, match="names an orthophoto"):
        train_split_only({"m": [VisualNavDataset(root)[names[3]]]}, root, splits)


def test_data_info_reports_what_a_trainer_of_every_frame_would_imitate(collection, capsys):
    assert main(["data", "info", str(collection)]) == 0
    # Frames 20-30 of drive 0 (4-6 s at 5 Hz) and 0-5 of drive 2 are in manoeuvres: 17 of 160 frames.
    assert "11 % of frames lie in bump manoeuvres" in capsys.readouterr().out
