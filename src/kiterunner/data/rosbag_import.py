"""`kiterunner data import-bag`: robot recordings (ROS 1 bags, ROS 2 bags in sqlite3 or MCAP storage) to the
visualnav layout, read with the pure-Python `rosbags` library (no ROS install).

As the peer's bag processing does, frames are sampled at a fixed rate: the messages are read in time order keeping
the latest pose (and GPS fix), and a frame (an image, the latest pose) is taken at the first image at or after
each multiple of 1/rate seconds of bag time, so frames keep the rate on average whatever the camera's rate. (The
peer takes the latest image whenever any message passes that mark, which can pair a pose with an older image, or
take one image twice.) Stretches in which the robot stands still or reverses (a step moving less than
min_speed / rate along the heading) are dropped, which cuts a bag into trajectories `<bag>_<k>`, each written as
soon as it ends. Frames are cropped to the output's aspect and resized. kiterunner's side file holds the
timestamps, the GPS fixes [lat, lon, valid] of the latest NavSatFix (with --gps-topic) and the headings (the
odometry's yaw). A re-run resumes: finished bags are skipped, finished trajectories of an interrupted bag kept,
and other settings refused.
"""

from __future__ import annotations

import io
import json
import math
import re
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from PIL import Image
from tqdm import tqdm

from kiterunner.data.export import forward_runs, step_progress
from kiterunner.data.peer import PEER_IMAGE_SIZE, fit_frame
from kiterunner.data.visualnav import DatasetFiles, Trajectory, VisualNavDataset, check_dataset_name, is_complete, \
    write_dataset_files, write_trajectory
from kiterunner.errors import ConfigError, DatasetError
from kiterunner.outputs import atomic_write_bytes, check_output_dir, prepare_output_dir

PURPOSE = "rosbag import"
STATE_FILE = "import.json"
IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
POSE_TYPES = ("nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped")
GPS_TYPES = ("sensor_msgs/msg/NavSatFix",)
# Raw image encodings read: channel order, and how many channels a pixel has.
_ENCODINGS = {"rgb8": ("rgb", 3), "bgr8": ("bgr", 3), "rgba8": ("rgb", 4), "bgra8": ("bgr", 4), "mono8": ("mono", 1)}


@dataclass(frozen=True)
class BagImportConfig:
    image_topic: str
    odom_topic: str
    gps_topic: str | None = None
    rate_hz: float = 4.0  # the peer's bag processing samples at 4 Hz
    image_size: tuple[int, int] = PEER_IMAGE_SIZE
    min_speed_m_s: float = 0.05  # slower steps count as standing still
    min_frames: int = 12  # NoMaD draws a sample only with 3 context frames and 8 waypoints
    dataset_name: str = "rosbags"
    test_fraction: float = 0.1

    def __post_init__(self) -> None:
        if not self.image_topic or not self.odom_topic:
            raise ConfigError("--image-topic and --odom-topic are required")
        if not (math.isfinite(self.rate_hz) and 0 < self.rate_hz <= 100):
            raise ConfigError(f"--rate must be within (0, 100] Hz, got {self.rate_hz}")
        if not (math.isfinite(self.min_speed_m_s) and self.min_speed_m_s >= 0):
            raise ConfigError(f"--min-speed must be a non-negative number, got {self.min_speed_m_s}")
        if self.min_frames < 2:
            raise ConfigError(f"--min-frames must be at least 2, got {self.min_frames}")
        if not 0.0 < self.test_fraction < 1.0:
            raise ConfigError(f"test_fraction must be in (0, 1), got {self.test_fraction}")
        check_dataset_name(self.dataset_name)

    def settings(self) -> dict:
        """What shapes the imported trajectories, and so must not change when an import is resumed."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()
                if k not in ("dataset_name", "test_fraction")}


def bag_name(path: Path) -> str:
    """A trajectory-name prefix for a bag: its file or folder name without the extension, other characters as _."""
    stem = path.name[: -len(path.suffix)] if path.suffix in (".bag", ".mcap", ".db3") else path.name
    return re.sub(r"[^A-Za-z0-9_-]", "_", stem).lstrip("._-") or "bag"


def quaternion_yaw(x: float, y: float, z: float, w: float) -> float:
    """Rotation about z (rad, counter-clockwise) of a quaternion."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def decode_image(msg, msgtype: str) -> np.ndarray:
    """An HxWx3 uint8 RGB array from a sensor_msgs Image (rgb8, bgr8, rgba8, bgra8, mono8) or CompressedImage."""
    if msgtype.endswith("CompressedImage"):
        try:
            with Image.open(io.BytesIO(bytes(msg.data))) as im:
                return np.asarray(im.convert("RGB"), dtype=np.uint8)
        except (OSError, Image.DecompressionBombError) as exc:
            raise ValueError(f"undecodable {msg.format or 'compressed'} image: {exc}") from None
    encoding = str(msg.encoding).lower()
    if encoding not in _ENCODINGS:
        raise ValueError(f"image encoding {msg.encoding!r} is not read (only {', '.join(_ENCODINGS)})")
    order, channels = _ENCODINGS[encoding]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.asarray(msg.data, dtype=np.uint8)
    if h < 1 or w < 1 or step < w * channels or len(data) < h * step:
        raise ValueError(f"image of {w}x{h} {encoding} with row step {step} holds {len(data)} bytes")
    pixels = data[: h * step].reshape(h, step)[:, : w * channels].reshape(h, w, channels)
    if order == "mono":
        return np.repeat(pixels, 3, axis=2)
    rgb = pixels[..., :3]
    return np.ascontiguousarray(rgb[..., ::-1] if order == "bgr" else rgb)


def pose_xy_yaw(msg, msgtype: str) -> tuple[float, float, float]:
    """(x, y, yaw) of an Odometry, PoseStamped or PoseWithCovarianceStamped message."""
    pose = msg.pose if msgtype.endswith("PoseStamped") else msg.pose.pose
    q = pose.orientation
    values = (float(pose.position.x), float(pose.position.y), quaternion_yaw(q.x, q.y, q.z, q.w))
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"pose holds non-finite values {values}")
    return values


def gps_row(msg) -> list:
    """[lat, lon, valid] of a NavSatFix (valid: a fix, and finite coordinates)."""
    lat, lon = float(msg.latitude), float(msg.longitude)
    if int(msg.status.status) < 0 or not (math.isfinite(lat) and math.isfinite(lon)):
        return [None, None, 0]
    return [lat, lon, 1]


@dataclass
class _Piece:
    """Frames of the trajectory being sampled."""

    positions: list
    yaws: list
    frames: list
    times_ns: list
    gps: list


def _topics(reader, bag: Path, config: BagImportConfig) -> dict[str, tuple[str, list]]:
    """{role: (msgtype, connections)}; DatasetError naming the topics a bag lacks, or has with another type."""
    wanted = {"image": (config.image_topic, IMAGE_TYPES), "odom": (config.odom_topic, POSE_TYPES)}
    if config.gps_topic:
        wanted["gps"] = (config.gps_topic, GPS_TYPES)
    missing = [topic for topic, _ in wanted.values() if topic not in reader.topics]
    if missing:
        available = ", ".join(f"{t} ({info.msgtype})" for t, info in sorted(reader.topics.items())) or "none"
        raise DatasetError(f"bag {bag} has no topic {', '.join(missing)}; its topics: {available}")
    out = {}
    for role, (topic, types) in wanted.items():
        msgtype = reader.topics[topic].msgtype
        if msgtype not in types:
            raise DatasetError(f"bag {bag}: topic {topic} carries {msgtype}, not {' or '.join(types)}")
        out[role] = (msgtype, [c for c in reader.connections if c.topic == topic])
    return out


def _open(bag: Path):
    """An open rosbags AnyReader of one bag; DatasetError if it is not a readable bag."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    # Bags that do not carry their message definitions (ROS 2 before Iron) are read with ROS 2 Humble's types.
    try:
        reader = AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:  # rosbags raises its own error types for unreadable or unknown files
        raise DatasetError(f"cannot read bag {bag}: {type(exc).__name__}: {exc}") from None
    return reader


def check_bag(bag: Path, config: BagImportConfig) -> None:
    """Refuse a bag that cannot be read or lacks a topic (or has it with another type), before any work."""
    reader = _open(bag)
    try:
        _topics(reader, bag, config)
    finally:
        reader.close()


def import_bag(bag: Path, out: Path, config: BagImportConfig, *, progress: bool = True) -> dict:
    """Sample one bag and write its trajectories (those not yet on disk); returns {"trajectories", "frames",
    "dropped"} (frames sampled and frames left out as standing still, reversing or in too short stretches)."""
    prefix = bag_name(bag)
    reader = _open(bag)
    written: list[str] = []
    counts = {"frames": 0, "dropped": 0}
    min_step = config.min_speed_m_s / config.rate_hz
    period_ns = int(round(1e9 / config.rate_hz))

    def flush(piece: _Piece) -> None:
        """Write the forward-moving runs of the piece sampled so far."""
        counts["frames"] += len(piece.positions)
        if len(piece.positions) < 2:
            counts["dropped"] += len(piece.positions)
            return
        pos, yaw = np.asarray(piece.positions), np.asarray(piece.yaws)
        runs = forward_runs(pos, yaw, np.ones(len(pos), bool), min_step, config.min_frames)
        counts["dropped"] += len(pos) - sum(b - a for a, b in runs)
        for a, b in runs:
            name = f"{prefix}_{len(written)}"
            written.append(name)
            if is_complete(out, name):
                continue
            t0 = piece.times_ns[a]
            extras = {"timestamps": [(t - t0) / 1e9 for t in piece.times_ns[a:b]], "heading": yaw[a:b].tolist(),
                      "record_hz": config.rate_hz, "start_time_s": t0 / 1e9, "events": [], "manoeuvres": [],
                      "source": {"bag": bag.name, "image_topic": config.image_topic, "odom_topic": config.odom_topic,
                                 "gps_topic": config.gps_topic}}
            if config.gps_topic:
                extras["gps"] = piece.gps[a:b]
            write_trajectory(out, Trajectory(name, pos[a:b], yaw[a:b], piece.frames[a:b], extras))

    try:
        topics = _topics(reader, bag, config)
        by_connection = {c.id: (role, msgtype) for role, (msgtype, conns) in topics.items() for c in conns}
        total = sum(reader.topics[t].msgcount for t in (config.image_topic, config.odom_topic, config.gps_topic) if t)
        piece = _Piece([], [], [], [], [])
        latest: dict[str, tuple] = {}
        next_frame_ns = reader.start_time  # frames are due on a fixed grid of 1/rate s from the bag's start
        bar = tqdm(total=total, desc=f"import {prefix}", unit="msg", disable=not progress, leave=False)
        for connection, t_ns, raw in reader.messages(connections=[c for _, conns in topics.values() for c in conns]):
            bar.update(1)
            role, msgtype = by_connection[connection.id]
            latest[role] = (connection, raw, msgtype, t_ns)
            # A frame is a new image: only images advance the sampling clock (see the module docstring).
            if role != "image" or t_ns < next_frame_ns:
                continue
            next_frame_ns += period_ns * ((t_ns - next_frame_ns) // period_ns + 1)
            if "odom" not in latest:
                continue
            try:
                frame = _sample(reader, latest, config)
            except ValueError as exc:
                raise DatasetError(f"bag {bag} at {t_ns / 1e9:.3f} s: {exc}") from None
            (x, y, yaw), image, fix = frame
            piece.positions.append((x, y))
            piece.yaws.append(yaw)
            piece.frames.append(image)
            piece.times_ns.append(t_ns)
            piece.gps.append(fix)
            # A step that does not move forward ends the piece: write it, so memory holds one stretch at most.
            if len(piece.positions) >= 2 and step_progress(piece.positions[-2:], piece.yaws[-2:])[0] < min_step:
                last = _Piece(*(field[-1:] for field in (piece.positions, piece.yaws, piece.frames, piece.times_ns,
                                                           piece.gps)))
                for field in (piece.positions, piece.yaws, piece.frames, piece.times_ns, piece.gps):
                    del field[-1]
                flush(piece)
                piece = last
        bar.close()
        flush(piece)
    finally:
        reader.close()
    return {"trajectories": written, **counts}


def _sample(reader, latest: dict[str, tuple], config: BagImportConfig) -> tuple[tuple[float, float, float],
                                                                                   np.ndarray, list | None]:
    """The frame of the latest messages: pose, image (cropped and resized), GPS fix (None without a GPS topic)."""
    def message(role: str):
        connection, raw, msgtype, _ = latest[role]
        return reader.deserialize(raw, connection.msgtype), msgtype

    image = fit_frame(decode_image(*message("image")), config.image_size)
    pose = pose_xy_yaw(*message("odom"))
    fix = None
    if config.gps_topic:
        fix = gps_row(message("gps")[0]) if "gps" in latest else [None, None, 0]
    return pose, image, fix


def import_bags(bags: list[str | Path], out: str | Path, config: BagImportConfig, *,
                progress: bool = True) -> DatasetFiles:
    """Import every bag into `out` (resumable, see the module docstring) and write the splits and data_config."""
    paths = [Path(b) for b in bags]
    if not paths:
        raise ConfigError("no bags to import")
    missing = [str(p) for p in paths if not p.exists()]
    if missing:
        raise DatasetError(f"bag {', '.join(missing)} does not exist")
    names: dict[str, Path] = {}
    for p in paths:
        other = names.setdefault(bag_name(p), p)
        if other != p:
            raise DatasetError(f"bags {other} and {p} would both be named {bag_name(p)!r}; rename one")
    out = check_output_dir(out, PURPOSE)
    state_path = out / STATE_FILE
    state = {"settings": config.settings(), "bags": {}}
    if state_path.is_file():
        try:
            saved = json.loads(state_path.read_text())
            if not isinstance(saved, dict) or not isinstance(saved.get("bags"), dict):
                raise ValueError("not an import state")
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise DatasetError(f"{state_path} is unreadable ({exc}); import into a new folder") from None
        if saved.get("settings") != state["settings"]:
            raise DatasetError(f"{out} holds an import with other settings ({saved.get('settings')}); resume with "
                               "the same ones or import into a new folder")
        state = saved
    todo = {name: path for name, path in names.items() if name not in state["bags"]}
    for path in todo.values():
        check_bag(path, config)
    out = prepare_output_dir(out, PURPOSE)
    for name, path in tqdm(todo.items(), desc="import bags", unit="bag", disable=not progress):
        state["bags"][name] = import_bag(path, out, config, progress=progress)
        atomic_write_bytes(state_path, json.dumps(state, indent=2).encode())
    groups = {name: done["trajectories"] for name, done in state["bags"].items() if done["trajectories"]}
    if not groups:
        raise DatasetError(f"no bag held a stretch of {config.min_frames} frames moving forward at "
                           f"{config.min_speed_m_s} m/s or more")
    VisualNavDataset(out, on_error="raise")  # everything written reads back
    return write_dataset_files(out, config.dataset_name, groups, config.test_fraction)
