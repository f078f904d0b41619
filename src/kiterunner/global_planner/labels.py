"""Training labels from trajectory data: traversability pixels and candidate segments for the path head.

Pixel labels (model grid): 1 under the robot's footprint, 0 around bump contacts, -1 unlabelled, -2 no data.
Segment labels: 1 real future segments, 0 segments leading into a bump or straight into a contact. Synthetic
candidates (another real segment's shape proposed at a pose) are 0 where they reach a bump's negative disc or
leave the map, 1 where every waypoint lies on driven ground, and -1 (unlabelled, a weak negative) otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

from kiterunner.catalogue import HELD_OUT_MIN_SEED
from kiterunner.data.visualnav import TrajectoryRecord, VisualNavDataset
from kiterunner.errors import DatasetError
from kiterunner.geo import GeoFrame, to_robot_frame
from kiterunner.global_planner.config import GlobalPlannerConfig
from kiterunner.global_planner.raster import model_grid_shape, ortho_info, read_ortho, resample_rgb

POSITIVE, NEGATIVE, UNLABELLED, NO_DATA = 1, 0, -1, -2
MAX_STEP_M = 3.0  # larger jumps between frames are localisation glitches, not drives: not densified


@dataclass
class MapSample:
    """One orthophoto with its labels, on the model grid."""

    map_path: str
    kind: str
    seed: int | None
    colour: np.ndarray  # uint8 [3,H,W] resampled orthophoto
    valid: np.ndarray  # bool [H,W]
    label: np.ndarray  # int8 [H,W]
    centres: np.ndarray  # float [M,2] (col,row) of driven positions, where on-path crops are centred
    contacts: np.ndarray  # float [K,2] (col,row) of bump contacts, where on-contact crops are centred
    seg_px: np.ndarray  # float32 [S,N,2] waypoint (col,row) model pixels
    seg_robot: np.ndarray  # float32 [S,N,2] waypoints in the robot frame at the segment's start (m)
    seg_label: np.ndarray  # int8 [S]


class _PixelMapper:
    """Trajectory positions -> continuous model-grid (col,row) of one orthophoto."""

    def __init__(self, transform, in_shape: tuple[int, int], model_shape: tuple[int, int]) -> None:
        self.inv = ~transform
        self.sr = model_shape[0] / in_shape[0]
        self.sc = model_shape[1] / in_shape[1]

    def from_utm(self, e: np.ndarray, n: np.ndarray) -> np.ndarray:
        i = self.inv
        col = i.a * e + i.b * n + i.c
        row = i.d * e + i.e * n + i.f
        return np.stack([col * self.sc, row * self.sr], axis=-1)


def utm_positions(record: TrajectoryRecord, crs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(easting, northing, usable) of every frame: from the side file's geo_frame (local metres are exact), else
    from its GPS fixes through the raster's CRS (a real robot)."""
    extras = record.extras or {}
    if extras.get("geo_frame"):
        frame = GeoFrame.from_dict(extras["geo_frame"])
        if frame.crs != crs:
            raise DatasetError(f"trajectory {record.name!r}: its geo frame ({frame.crs}) is not in the map's CRS {crs}")
        e, n = frame.local_to_utm(record.positions[:, 0], record.positions[:, 1])
        return e, n, np.ones(len(e), bool)
    gps = extras.get("gps")
    if gps:
        from pyproj import Transformer

        arr = np.array([[np.nan if v is None else v for v in g] for g in gps], dtype=float)
        ok = (arr[:, 2] > 0) & np.isfinite(arr[:, :2]).all(axis=1)
        tr = Transformer.from_crs("EPSG:4326", crs.to_wkt(), always_xy=True)
        e, n = tr.transform(arr[:, 1], arr[:, 0])
        return np.asarray(e), np.asarray(n), ok
    raise DatasetError(f"trajectory {record.name!r}: no geo_frame or gps in its side file, so it cannot be placed "
                       "on the map")


def _densify(points: np.ndarray, ok: np.ndarray, step_px: float, max_step_px: float) -> np.ndarray:
    out = [points[ok]]
    a, b = points[:-1], points[1:]
    d = np.linalg.norm(b - a, axis=1)
    use = ok[:-1] & ok[1:] & (d > step_px) & (d <= max_step_px)
    for p, q, dist in zip(a[use], b[use], d[use]):
        t = np.linspace(0.0, 1.0, int(math.ceil(dist / step_px)) + 1)[1:-1, None]
        out.append(p + t * (q - p))
    return np.concatenate(out)


def _disc_mask(points: np.ndarray, shape: tuple[int, int], radius_px: float) -> np.ndarray:
    """Pixels whose centre lies within radius_px of a pixel holding one of the points."""
    seeds = np.zeros(shape, dtype=bool)
    if len(points):
        c = np.floor(points[:, 0]).astype(int)
        r = np.floor(points[:, 1]).astype(int)
        inside = (c >= 0) & (c < shape[1]) & (r >= 0) & (r < shape[0])
        seeds[r[inside], c[inside]] = True
    if not seeds.any():
        return seeds
    k = int(math.ceil(radius_px))
    yy, xx = np.mgrid[-k:k + 1, -k:k + 1]
    return ndimage.binary_dilation(seeds, structure=(xx**2 + yy**2) <= radius_px**2 + 1e-9)


def _event_frames(record: TrajectoryRecord) -> list[tuple[int, np.ndarray]]:
    """(frame index, contact point in local metres) of each bump event."""
    extras = record.extras or {}
    times = np.asarray(extras.get("timestamps") or np.arange(record.num_frames) / float(extras.get("record_hz", 5.0)))
    out = []
    for ev in extras.get("events") or []:
        try:
            cx, cy, t = float(ev["contact_x"]), float(ev["contact_y"]), float(ev["t"])
        except (KeyError, TypeError, ValueError):
            continue
        out.append((int(np.argmin(np.abs(times - t))), np.array([cx, cy])))
    return out


def build_map_sample(map_path: Path, records: list[TrajectoryRecord], config: GlobalPlannerConfig,
                     rng: np.random.Generator) -> MapSample:
    """Labels of one orthophoto from the trajectories driven on it."""
    info = ortho_info(map_path, config.resolution_m)
    rgb, valid_in, transform = read_ortho(map_path)
    shape = model_grid_shape(info.rows, info.cols, info.resolution_m, config.resolution_m)
    colour, valid = resample_rgb(rgb, valid_in, shape)
    colour_u8 = (colour.numpy() * 255.0 + 0.5).astype(np.uint8)
    valid = valid.numpy() > 0.5
    mapper = _PixelMapper(transform, (info.rows, info.cols), shape)
    px_per_m = 1.0 / config.resolution_m

    positives, negatives, centres = [], [], []
    seg_px, seg_robot, seg_label = [], [], []
    n, stride = config.num_waypoints, config.waypoint_stride
    for rec in records:
        e, nn_, ok = utm_positions(rec, info.crs)
        pts = mapper.from_utm(e, nn_)
        positives.append(_densify(pts, ok, 0.5, MAX_STEP_M * px_per_m))
        centres.append(pts[ok])
        # positions in metres of the map's CRS, for robot-frame coordinates
        metres = np.stack([e, nn_], axis=-1)
        events = _event_frames(rec)
        frame = GeoFrame.from_dict(rec.extras["geo_frame"]) if (rec.extras or {}).get("geo_frame") else None
        event_frames = np.array([k for k, _ in events], dtype=int)
        span = n * stride
        starts, shapes = [], []
        for t in range(0, rec.num_frames - span, 2):
            idx = t + stride * np.arange(1, n + 1)
            if not ok[t] or not ok[idx].all():
                continue
            if np.linalg.norm(metres[idx[-1]] - metres[t]) < 0.3:
                continue  # standing still: not a candidate a planner would propose
            leads_into_bump = bool(((event_frames > t) & (event_frames <= t + span + 2)).any())
            robot = to_robot_frame(metres[idx], metres[t], float(rec.yaws[t]))
            seg_px.append(pts[idx])
            seg_robot.append(robot)
            seg_label.append(NEGATIVE if leads_into_bump else POSITIVE)
            starts.append(t)
            shapes.append(robot)
        # synthetic candidates: the shape of another real segment, proposed at this pose, so that a candidate's
        # shape tells nothing about its label and the head must read the map
        for t in starts if len(shapes) > 1 else []:
            other = shapes[int(rng.integers(len(shapes)))]
            cy, sy = math.cos(rec.yaws[t]), math.sin(rec.yaws[t])
            world = metres[t] + np.stack([cy * other[:, 0] - sy * other[:, 1], sy * other[:, 0] + cy * other[:, 1]],
                                         axis=-1)
            seg_px.append(mapper.from_utm(world[:, 0], world[:, 1]))
            seg_robot.append(other)
            seg_label.append(UNLABELLED)  # relabelled below from the pixel labels it reaches
        for k, contact in events:
            if frame is None:
                continue
            ce, cn = frame.local_to_utm(contact[0], contact[1])
            cpt = mapper.from_utm(np.asarray(ce), np.asarray(cn))
            negatives.append(cpt[None])
            contact_m = np.array([float(ce), float(cn)])
            for t in range(max(0, k - 15), k + 1, 3):
                if not ok[t]:
                    continue
                start = metres[t]
                if np.linalg.norm(contact_m - start) < 0.3:
                    continue
                world = start + np.linspace(0.0, 1.0, n + 1)[1:, None] * (contact_m - start)
                seg_px.append(mapper.from_utm(world[:, 0], world[:, 1]))
                seg_robot.append(to_robot_frame(world, start, float(rec.yaws[t])))
                seg_label.append(NEGATIVE)

    label = np.full(shape, UNLABELLED, dtype=np.int8)
    pos = _disc_mask(np.concatenate(positives) if positives else np.zeros((0, 2)), shape,
                     config.positive_radius_m * px_per_m)
    neg = _disc_mask(np.concatenate(negatives) if negatives else np.zeros((0, 2)), shape,
                     config.negative_radius_m * px_per_m)
    label[pos] = POSITIVE
    label[neg] = NEGATIVE  # a contact wins over a footprint that brushed it
    label[~valid] = NO_DATA

    seg_px_a = np.asarray(seg_px, np.float32).reshape(-1, n, 2)
    seg_label_a = np.asarray(seg_label, np.int8)
    synth = seg_label_a == UNLABELLED
    if synth.any():
        c = np.floor(seg_px_a[synth, :, 0]).astype(int)
        r = np.floor(seg_px_a[synth, :, 1]).astype(int)
        inside = (c >= 0) & (c < shape[1]) & (r >= 0) & (r < shape[0])
        lab = np.full(c.shape, NO_DATA, np.int8)
        lab[inside] = label[r[inside], c[inside]]
        bad = ((lab == NEGATIVE) | (lab == NO_DATA)).any(axis=1)
        driven = (lab == POSITIVE).all(axis=1) & ~bad
        seg_label_a[np.flatnonzero(synth)[bad]] = NEGATIVE
        seg_label_a[np.flatnonzero(synth)[driven]] = POSITIVE  # it follows ground the robots drove

    first = records[0].extras or {}
    park = first.get("park") or {}
    return MapSample(
        map_path=str(map_path), kind=str(park.get("kind", "unknown")), seed=park.get("seed"),
        colour=colour_u8, valid=valid, label=label,
        centres=np.concatenate(centres) if centres else np.zeros((0, 2)),
        contacts=np.concatenate(negatives) if negatives else np.zeros((0, 2)),
        seg_px=seg_px_a, seg_robot=np.asarray(seg_robot, np.float32).reshape(-1, n, 2), seg_label=seg_label_a,
    )


def map_trajectories(data_dir: str | Path) -> dict[str, list[TrajectoryRecord]]:
    """The dataset's trajectories grouped by the orthophoto their side file names ('map'), without reading a map;
    a trajectory driven in a held-out park (seed >= HELD_OUT_MIN_SEED) is refused: those parks are for evaluation."""
    data_dir = Path(data_dir)
    ds = VisualNavDataset(data_dir, on_error="skip")
    by_map: dict[str, list[TrajectoryRecord]] = {}
    held_out = []
    for rec in ds:
        extras = rec.extras or {}
        seed = (extras.get("park") or {}).get("seed")
        if isinstance(seed, int) and seed >= HELD_OUT_MIN_SEED:
            held_out.append(rec.name)
        rel = extras.get("map")
        if rel:
            by_map.setdefault(rel, []).append(rec)
    if held_out:
        raise DatasetError(f"{data_dir}: {len(held_out)} trajectories (e.g. {held_out[0]}) were driven in held-out "
                           f"parks (seed >= {HELD_OUT_MIN_SEED}), which are kept for evaluation; train on parks "
                           f"with seeds below {HELD_OUT_MIN_SEED}")
    if not by_map:
        raise DatasetError(f"{data_dir}: no trajectory names an orthophoto ('map' in {'kiterunner.json'}); the "
                           "Global Planner learns from trajectories driven on a georeferenced map")
    return by_map


def load_training_maps(data_dir: str | Path, config: GlobalPlannerConfig, progress: bool = True, *,
                       by_map: dict[str, list[TrajectoryRecord]] | None = None) -> list[MapSample]:
    """Every orthophoto referenced by the trajectories' side files ('map'), labelled from those trajectories
    (`by_map`: the result of map_trajectories(data_dir), when the caller already has it)."""
    from tqdm import tqdm

    data_dir = Path(data_dir)
    by_map = map_trajectories(data_dir) if by_map is None else by_map
    rng = np.random.default_rng(config.seed)
    samples = []
    for rel in tqdm(sorted(by_map), desc="label maps", unit="map", disable=not progress):
        samples.append(build_map_sample(data_dir / rel, by_map[rel], config, rng))
    return samples
