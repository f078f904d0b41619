"""Building a topological graph from recorded traversals.

A traversal is a sequence of passes; each pass is an ordered list of samples (a GPS-derived UTM position, the
GPS fix, a heading and a few images). Consecutive samples of a pass become nodes joined by "traversal" edges
(the robot drove between them). A sample within `merge_radius_m` of a node of an earlier pass is merged into it,
so passes that cross share nodes. Finally "proximity" edges join nodes closer than `proximity_radius_m`: kept
small (4 m by default) so that edges do not cut through obstacles that the traversal went around; a thin
obstacle between two close nodes can still be crossed by such an edge, which the local planner then handles.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Iterable

import numpy as np
from pyproj import Transformer
from scipy.spatial import cKDTree
from tqdm import tqdm

from kiterunner.errors import ConfigError, DatasetError
from kiterunner.geo import utm_epsg_for
from kiterunner.graph.graph import TopologicalGraph
from kiterunner.outputs import prepare_output_dir


@dataclass(frozen=True)
class GraphBuildConfig:
    node_spacing_m: float = 3.0
    merge_radius_m: float = 1.5
    proximity_radius_m: float = 4.0
    images_per_node: int = 4
    # Frames of a dataset pass taken as a node's images: spread over this many metres of travel around it.
    image_window_m: float = 2.0
    jpeg_quality: int = 90

    def __post_init__(self) -> None:
        if not self.node_spacing_m > 0:
            raise ConfigError(f"node_spacing_m must be > 0, got {self.node_spacing_m}")
        if not 0 <= self.merge_radius_m < self.node_spacing_m:
            raise ConfigError("merge_radius_m must be >= 0 and smaller than node_spacing_m")
        if not self.proximity_radius_m >= 0:
            raise ConfigError(f"proximity_radius_m must be >= 0, got {self.proximity_radius_m}")
        if not 1 <= self.images_per_node <= 16:
            raise ConfigError(f"images_per_node must be within 1-16, got {self.images_per_node}")
        if self.image_window_m < 0 or not 1 <= self.jpeg_quality <= 100:
            raise ConfigError("image_window_m must be >= 0 and jpeg_quality within 1-100")


@dataclass
class Sample:
    """One place of a pass. `images` is called only for samples that become nodes (images load lazily)."""

    utm: tuple[float, float]
    gps: tuple[float, float] | None
    yaw: float
    images: Callable[[], list[np.ndarray]]


class GraphBuilder:
    def __init__(self, crs_epsg: int, folder: Path, config: GraphBuildConfig, meta: dict | None = None) -> None:
        self.config = config
        self.graph = TopologicalGraph(crs_epsg, folder, {**(meta or {}), "build_config": asdict(config)})
        self._pass_of = np.zeros(0, dtype=np.int64)
        self._pos = np.zeros((0, 2))

    def add_pass(self, samples: Iterable[Sample], pass_id: int) -> None:
        """Add one pass; samples are taken as given (subsample them to node spacing first)."""
        g, cfg = self.graph, self.config
        prev: int | None = None
        for s in samples:
            node = None
            if len(g) and cfg.merge_radius_m > 0:
                d = np.hypot(*(self._pos - s.utm).T)
                d[self._pass_of == pass_id] = np.inf
                j = int(np.argmin(d))
                if d[j] <= cfg.merge_radius_m:
                    node = j
            if node is None:
                node = g.add_node(s.utm, s.gps, s.yaw)
                self._pass_of = np.append(self._pass_of, pass_id)
                self._pos = np.vstack([self._pos, s.utm])
                for im in s.images()[:cfg.images_per_node]:
                    g.add_image(node, im, cfg.jpeg_quality)
            if prev is not None:
                g.add_edge(prev, node, "traversal")
            prev = node

    def finish(self) -> TopologicalGraph:
        g = self.graph
        if len(g) and self.config.proximity_radius_m > 0:
            for u, v in sorted(cKDTree(g.positions()).query_pairs(self.config.proximity_radius_m)):
                g.add_edge(int(u), int(v), "proximity")
        g.save()
        return g


def subsample_by_travel(travel_m: np.ndarray, spacing_m: float) -> list[int]:
    """Indices of a pass at every `spacing_m` of cumulative travel (the first index always)."""
    keep, last = [], -np.inf
    for i, s in enumerate(travel_m):
        if s - last >= spacing_m:
            keep.append(i)
            last = s
    return keep


def build_from_visualnav(data: str | Path, out: str | Path, config: GraphBuildConfig | None = None, *,
                         progress: bool = True) -> TopologicalGraph:
    """A graph from a visualnav dataset whose side files carry GPS fixes (kiterunner.json "gps": [[lat, lon, valid]]).

    Nodes every `node_spacing_m` of odometry travel; a node's position is the valid GPS fix closest in time within
    the image window around it (nodes without a fix there are left out); its images are frames spread over that
    window. All trajectories of the dataset must lie in one UTM zone."""
    from kiterunner.data.visualnav import VisualNavDataset

    config = config or GraphBuildConfig()
    ds = VisualNavDataset(data, split=None, on_error="skip")
    records = [r for r in ds if (r.extras or {}).get("gps")]
    if not records:
        raise DatasetError(f"{data}: no trajectory has GPS fixes in its side file; the graph needs GPS positions")
    fixes = [_gps_fixes(r) for r in records]  # every trajectory's fixes are checked before the folder is made
    epsg = utm_epsg_for(*_first_fix(fixes[0]))
    to_utm = Transformer.from_crs("EPSG:4326", f"EPSG:{epsg}", always_xy=True)
    folder = prepare_output_dir(out, "graph build")
    maps = sorted({r.extras["map"] for r in records if r.extras.get("map")})
    meta = {"source": {"kind": "visualnav", "data": str(Path(data).resolve()), "trajectories": len(records)}}
    if len(maps) == 1:
        meta["orthophoto"] = str((Path(data) / maps[0]).resolve())
    builder = GraphBuilder(epsg, folder, config, meta)
    for pass_id, (rec, gps) in enumerate(tqdm(list(zip(records, fixes)), desc="graph build", unit="traj",
                                              disable=not progress)):
        builder.add_pass(_dataset_samples(rec, gps, to_utm, config), pass_id)
    return builder.finish()


def _gps_fixes(rec) -> np.ndarray:
    """[T, 3] (lat, lon, valid) of a trajectory's side file, refused by name unless rows of 3 numbers with the
    valid fixes finite and on the globe."""
    what = f"trajectory {rec.name!r}: 'gps' in {rec.path / 'kiterunner.json'}"
    try:
        gps = np.asarray(rec.extras["gps"], dtype=float)
    except (TypeError, ValueError):
        raise DatasetError(f"{what} must be rows of numbers [lat, lon, valid]") from None
    if gps.ndim != 2 or gps.shape[1] != 3:
        raise DatasetError(f"{what} must be rows of 3 numbers [lat, lon, valid], got shape {list(gps.shape)}")
    fix = gps[gps[:, 2] > 0]
    if not np.isfinite(fix).all() or (np.abs(fix[:, 0]) > 90).any() or (np.abs(fix[:, 1]) > 180).any():
        raise DatasetError(f"{what} has valid fixes that are not finite latitudes and longitudes")
    return gps


def _first_fix(gps: np.ndarray) -> tuple[float, float]:
    for lat, lon, valid in gps:
        if valid:
            return float(lat), float(lon)
    raise DatasetError("a trajectory's side file has no valid GPS fix")


def _dataset_samples(rec, gps: np.ndarray, to_utm: Transformer, cfg: GraphBuildConfig) -> list[Sample]:
    n = min(len(gps), rec.num_frames)
    if n == 0:
        return []
    travel = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(rec.positions[:n], axis=0), axis=1))])
    valid = gps[:n, 2] > 0
    e, north = to_utm.transform(gps[:n, 1], gps[:n, 0])
    samples = []
    for i in subsample_by_travel(travel, cfg.node_spacing_m):
        window = np.flatnonzero(np.abs(travel - travel[i]) <= cfg.image_window_m / 2)
        ok = window[valid[window]]
        if len(ok) == 0:
            continue
        k = int(ok[np.argmin(np.abs(ok - i))])  # the valid fix closest in time to the node's frame
        frames = window[np.linspace(0, len(window) - 1, min(cfg.images_per_node, len(window))).round().astype(int)]
        samples.append(Sample(utm=(float(e[k]), float(north[k])), gps=(float(gps[k, 0]), float(gps[k, 1])),
                              yaw=float(rec.yaws[i]),
                              images=lambda fr=tuple(sorted(set(frames.tolist()))): rec.load_images(list(fr))))
    return samples
