"""`kiterunner data import-bag`: small ROS 1 and ROS 2 (sqlite3, MCAP) bags written with rosbags' own writers."""

from __future__ import annotations

import io
import json
import math
import shutil

import numpy as np
import pytest
from PIL import Image

from kiterunner.cli import main
from kiterunner.data.rosbag_import import BagImportConfig, import_bags
from kiterunner.data.visualnav import VisualNavDataset
from kiterunner.errors import DatasetError

rosbags = pytest.importorskip("rosbags")
from rosbags.typesys import Stores, get_typestore  # noqa: E402

START_NS = 1_700_000_000 * 10**9
YAW = 0.3
RED_RGB = (220, 30, 40)


def pose_at(t: float) -> tuple[float, float]:
    """Distance along the heading YAW at time t: forward 0-4 s, still 4-6 s, reversing 6-7 s, forward 7-12 s."""
    if t < 4:
        return 0.5 * t
    if t < 6:
        return 2.0
    if t < 7:
        return 2.0 - 0.3 * (t - 6)
    return 1.7 + 0.5 * (t - 7)


def _header(ts, t_ns: int):
    time = ts.types["builtin_interfaces/msg/Time"](sec=t_ns // 10**9, nanosec=t_ns % 10**9)
    header = ts.types["std_msgs/msg/Header"]
    extra = {"seq": 0} if "seq" in header.__dataclass_fields__ else {}
    return header(stamp=time, frame_id="base", **extra)


def _messages(ts, image_kind: str, duration_s: float = 12.0):
    """(topic, msgtype, t_ns, message) in time order: odometry at 20 Hz, images at 10 Hz, GPS at 2 Hz."""
    T = ts.types
    out = []
    for k in range(int(duration_s * 20)):
        t_ns = START_NS + k * 50_000_000
        t = k / 20
        odom_ns = t_ns + 10_000_000  # sensors are not synchronised: odometry 10 ms after each image
        d = pose_at(t + 0.01)
        quat = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(YAW / 2), w=math.cos(YAW / 2))
        point = T["geometry_msgs/msg/Point"](x=3.0 + d * math.cos(YAW), y=-1.0 + d * math.sin(YAW), z=0.0)
        pose = T["geometry_msgs/msg/PoseWithCovariance"](pose=T["geometry_msgs/msg/Pose"](position=point,
                                                                                          orientation=quat),
                                                         covariance=np.zeros(36))
        vec = T["geometry_msgs/msg/Vector3"]
        twist = T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=vec(x=0.0, y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=0.0)),
            covariance=np.zeros(36))
        odom = ("/odom", "nav_msgs/msg/Odometry", odom_ns,
                T["nav_msgs/msg/Odometry"](header=_header(ts, odom_ns), child_frame_id="base", pose=pose, twist=twist))
        if k % 2 == 0:
            rgb = np.zeros((48, 64, 3), np.uint8)
            rgb[:] = RED_RGB
            header = _header(ts, t_ns)
            if image_kind == "compressed":
                buf = io.BytesIO()
                Image.fromarray(rgb).save(buf, format="JPEG", quality=95)
                msg = T["sensor_msgs/msg/CompressedImage"](header=header, format="jpeg",
                                                           data=np.frombuffer(buf.getvalue(), np.uint8))
                out.append(("/camera/compressed", "sensor_msgs/msg/CompressedImage", t_ns, msg))
            else:
                bgr = np.ascontiguousarray(rgb[..., ::-1])
                msg = T["sensor_msgs/msg/Image"](header=header, height=48, width=64, encoding="bgr8", is_bigendian=0,
                                                 step=64 * 3, data=bgr.reshape(-1))
                out.append(("/camera/image_raw", "sensor_msgs/msg/Image", t_ns, msg))
        out.append(odom)
        if k % 10 == 0:
            status = T["sensor_msgs/msg/NavSatStatus"](status=-1 if k == 40 else 0, service=1)
            out.append(("/fix", "sensor_msgs/msg/NavSatFix", t_ns,
                        T["sensor_msgs/msg/NavSatFix"](header=_header(ts, t_ns), status=status,
                                                       latitude=37.0 + 1e-6 * k, longitude=-122.0, altitude=10.0,
                                                       position_covariance=np.zeros(9),
                                                       position_covariance_type=0)))
    return out


def write_bag(path, storage: str = "ros1", image_kind: str = "raw"):
    """A bag of the drive: ROS 1 (storage "ros1"), or ROS 2 in "sqlite3" or "mcap" storage."""
    from rosbags.rosbag1 import Writer as Ros1Writer
    from rosbags.rosbag2 import StoragePlugin, Writer as Ros2Writer

    if storage == "ros1":
        ts = get_typestore(Stores.ROS1_NOETIC)
        writer, serialise = Ros1Writer(path), ts.serialize_ros1
    else:
        ts = get_typestore(Stores.ROS2_HUMBLE)
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        writer, serialise = Ros2Writer(path, version=9, storage_plugin=plugin), ts.serialize_cdr
    with writer:
        connections = {}
        for topic, msgtype, t_ns, msg in _messages(ts, image_kind):
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, msgtype, typestore=ts)
            writer.write(connections[topic], t_ns, serialise(msg, msgtype))
    return path


def _config(image_topic: str, **kw) -> BagImportConfig:
    return BagImportConfig(image_topic=image_topic, odom_topic="/odom", gps_topic="/fix", image_size=(32, 24), **kw)


def _check_imported(out, prefix: str) -> VisualNavDataset:
    ds = VisualNavDataset(out)
    # Forward 0-4 s and 7-12 s at 4 Hz; standing still (4-6 s) and reversing (6-7 s) are dropped.
    assert ds.names == [f"{prefix}_0", f"{prefix}_1"]
    first, second = ds
    assert 15 <= first.num_frames <= 17 and 18 <= second.num_frames <= 21
    for rec in ds:
        steps = np.diff(rec.positions, axis=0) @ np.array([math.cos(YAW), math.sin(YAW)])
        assert np.all(steps >= 0.05 / 4)  # every step moves forward at --min-speed (0.05 m/s at 4 Hz) or more
        assert steps.mean() == pytest.approx(0.125, abs=0.01)  # 0.5 m/s at 4 Hz
        np.testing.assert_allclose(rec.yaws, YAW, atol=1e-9)
        t = np.asarray(rec.extras["timestamps"])
        # A frame at the first image (every 0.1 s) at or after each multiple of 1/rate = 0.25 s of bag time.
        assert np.all(np.abs(np.diff(t) - 0.25) < 0.06) and abs(np.diff(t).mean() - 0.25) < 0.02
        assert rec.extras["record_hz"] == 4.0 and len(rec.extras["gps"]) == rec.num_frames
        np.testing.assert_allclose(rec.extras["heading"], YAW)
        img = rec.load_image(0)
        assert img.shape == (24, 32, 3)
        assert np.abs(img.reshape(-1, 3).mean(axis=0) - RED_RGB).max() < 12  # colour order kept (bgr8 -> RGB)
    assert first.extras["gps"][0][2] == 1 and second.extras["start_time_s"] >= START_NS / 1e9 + 7
    # GPS fix invalid at k=40 (2.0 s): the frames while it is the latest fix say so.
    assert any(row[2] == 0 and row[0] is None for row in first.extras["gps"])
    return ds


def test_ros1_bag_raw_images(tmp_path):
    bag = write_bag(tmp_path / "drive_a.bag")
    files = import_bags([bag], tmp_path / "out", _config("/camera/image_raw"), progress=False)
    _check_imported(tmp_path / "out", "drive_a")
    assert len(files.train) == 1 and len(files.test) == 1  # two trajectories: one goes to the test split
    assert files.metric_waypoint_spacing == pytest.approx(0.125, abs=0.01)


@pytest.mark.parametrize("storage, image_kind", [("sqlite3", "compressed"), ("mcap", "raw")])
def test_ros2_bags(tmp_path, storage, image_kind):
    bag = write_bag(tmp_path / f"rec_{storage}", storage, image_kind)
    topic = "/camera/compressed" if image_kind == "compressed" else "/camera/image_raw"
    import_bags([bag], tmp_path / "out", _config(topic), progress=False)
    _check_imported(tmp_path / "out", f"rec_{storage}")


def test_missing_topic_is_named_with_the_bags_topics(tmp_path, capsys):
    bag = write_bag(tmp_path / "a.bag")
    args = ["data", "import-bag", str(bag), "--image-topic", "/front/image", "--odom-topic", "/odom",
            "--out", str(tmp_path / "out")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "no topic /front/image" in err and "/camera/image_raw (sensor_msgs/msg/Image)" in err
    with pytest.raises(DatasetError, match="carries nav_msgs/msg/Odometry, not sensor_msgs"):
        import_bags([bag], tmp_path / "out2", BagImportConfig(image_topic="/odom", odom_topic="/odom"),
                    progress=False)


def test_import_resumes_and_refuses_other_settings(tmp_path):
    bags = [write_bag(tmp_path / "a.bag"), write_bag(tmp_path / "b.bag")]
    out = tmp_path / "out"
    args = ["data", "import-bag", *map(str, bags), "--image-topic", "/camera/image_raw", "--odom-topic", "/odom",
            "--gps-topic", "/fix", "--image-size", "32x24", "--out", str(out)]
    assert main(args) == 0
    names = VisualNavDataset(out).names
    assert names == ["a_0", "a_1", "b_0", "b_1"]
    stamps = {n: (out / n / "traj_data.pkl").stat().st_mtime_ns for n in names}
    # An import interrupted inside bag b: its finished trajectory is kept, the rest written again.
    state = json.loads((out / "import.json").read_text())
    del state["bags"]["b"]
    (out / "import.json").write_text(json.dumps(state))
    shutil.rmtree(out / "b_1")
    assert main(args) == 0
    assert VisualNavDataset(out).names == names
    assert all((out / n / "traj_data.pkl").stat().st_mtime_ns == stamps[n] for n in names if n != "b_1")
    train = VisualNavDataset(out, split="train").names
    test = VisualNavDataset(out, split="test").names
    assert sorted(train + test) == names and test
    assert {n[0] for n in test}.isdisjoint({n[0] for n in train})  # a bag's trajectories share a split
    with pytest.raises(DatasetError, match="other settings"):
        import_bags(bags, out, _config("/camera/image_raw", rate_hz=5.0), progress=False)


def test_bags_with_one_name_and_missing_bags_are_refused(tmp_path):
    (tmp_path / "x").mkdir()
    a = write_bag(tmp_path / "a.bag")
    b = write_bag(tmp_path / "x" / "a.bag")
    with pytest.raises(DatasetError, match="would both be named 'a'"):
        import_bags([a, b], tmp_path / "out", _config("/camera/image_raw"), progress=False)
    with pytest.raises(DatasetError, match="does not exist"):
        import_bags([tmp_path / "nope.bag"], tmp_path / "out", _config("/camera/image_raw"), progress=False)
    (tmp_path / "junk.bag").write_bytes(b"not a bag at all")
    with pytest.raises(DatasetError, match="cannot read bag"):
        import_bags([tmp_path / "junk.bag"], tmp_path / "out", _config("/camera/image_raw"), progress=False)


def test_image_encodings_and_poses():
    from types import SimpleNamespace

    from kiterunner.data.rosbag_import import decode_image, pose_xy_yaw

    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    padded = np.zeros((2, 12), np.uint8)  # rows padded to 12 bytes, as cameras with aligned strides send them
    padded[:, :9] = rgb.reshape(2, 9)
    raw = lambda enc, data, step: SimpleNamespace(encoding=enc, height=2, width=3, step=step,  # noqa: E731
                                                  data=data.reshape(-1))
    np.testing.assert_array_equal(decode_image(raw("rgb8", padded, 12), "sensor_msgs/msg/Image"), rgb)
    bgra = np.concatenate([rgb[..., ::-1], np.full((2, 3, 1), 255, np.uint8)], axis=2)
    np.testing.assert_array_equal(decode_image(raw("bgra8", bgra, 12), "sensor_msgs/msg/Image"), rgb)
    mono = decode_image(raw("mono8", rgb[..., 0], 3), "sensor_msgs/msg/Image")
    assert mono.shape == (2, 3, 3) and np.all(mono[..., 1] == rgb[..., 0])
    with pytest.raises(ValueError, match="'16UC1' is not read"):
        decode_image(raw("16UC1", rgb, 6), "sensor_msgs/msg/Image")
    with pytest.raises(ValueError, match="holds 9 bytes"):
        decode_image(raw("rgb8", rgb[0], 9), "sensor_msgs/msg/Image")
    with pytest.raises(ValueError, match="undecodable"):
        decode_image(SimpleNamespace(format="jpeg", data=np.zeros(10, np.uint8)), "sensor_msgs/msg/CompressedImage")
    yaw = 1.2
    q = SimpleNamespace(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    stamped = SimpleNamespace(pose=SimpleNamespace(position=SimpleNamespace(x=1.0, y=2.0), orientation=q))
    assert pose_xy_yaw(stamped, "geometry_msgs/msg/PoseStamped") == pytest.approx((1.0, 2.0, yaw))
    nan = SimpleNamespace(pose=SimpleNamespace(pose=SimpleNamespace(position=SimpleNamespace(x=math.nan, y=0.0),
                                                                    orientation=q)))
    with pytest.raises(ValueError, match="non-finite"):
        pose_xy_yaw(nan, "nav_msgs/msg/Odometry")
