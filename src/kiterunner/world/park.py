"""A park: its configuration, terrain, ground surfaces, paths, objects and moving agents.

Frames: the local metric frame of `kiterunner.geo.GeoFrame` (x east, y north, origin at the south-west corner).
Two grids, with different conventions on purpose:
- `elevation[iy, ix]` is the terrain height at (ix, iy) * elevation_spacing, south row first (MuJoCo's hfield order);
- `surface[row, col]` is the ground class of the pixel whose centre is ((col + .5) * res, H - (row + .5) * res),
  north row first (image and GeoTIFF order).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from enum import IntEnum
from pathlib import Path

import numpy as np

from kiterunner.errors import ConfigError
from kiterunner.geo import GeoFrame
from kiterunner.catalogue import KINDS, describe
from kiterunner.world.objects import Footprint, Geom


def resample_polyline(points: np.ndarray, step: float, closed: bool = False) -> np.ndarray:
    """Evenly spaced points (about `step` metres apart, both ends kept) along a polyline."""
    pts = np.vstack([points, points[:1]]) if closed else np.asarray(points, float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(cum[-1] / step) + 1)
    s = np.linspace(0, cum[-1], n, endpoint=not closed)
    return np.stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])], axis=1)


class Surface(IntEnum):
    """Ground classes; values are stored in rasters."""

    LAWN = 0
    PAVED = 1
    ROAD = 2
    DIRT = 3
    MEADOW = 4
    WATER = 5
    WORKS = 6
    DITCH = 7


@dataclass(frozen=True)
class ParkConfig:
    """What defines a park. The same (kind, seed, and the other fields) always gives the same park."""

    kind: str = "structured"
    seed: int = 0
    size_m: float = 200.0
    origin_lat: float = 48.137
    origin_lon: float = 11.575
    ground_resolution_m: float = 0.1
    elevation_spacing_m: float = 1.25
    pedestrians_per_hectare: float = 3.0
    vehicles: int = 2

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ConfigError(f"unknown park kind {self.kind!r}: choose one of {', '.join(KINDS)}")
        if not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ConfigError(f"park seed must be a non-negative integer, got {self.seed!r}")
        if not 50.0 <= self.size_m <= 1000.0:
            raise ConfigError(f"park size must be within 50-1000 m, got {self.size_m}")
        if not 0.02 <= self.ground_resolution_m <= 1.0:
            raise ConfigError(f"ground resolution must be within 0.02-1 m, got {self.ground_resolution_m}")
        if not 0.25 <= self.elevation_spacing_m <= 10.0:
            raise ConfigError(f"elevation spacing must be within 0.25-10 m, got {self.elevation_spacing_m}")
        if self.pedestrians_per_hectare < 0 or self.vehicles < 0:
            raise ConfigError("pedestrian density and vehicle count must be non-negative")

    @property
    def frame(self) -> GeoFrame:
        return GeoFrame(self.origin_lat, self.origin_lon, self.size_m, self.size_m)


@dataclass
class ParkObject:
    """A static object: a landmark (named in instructions) or a prop (trees, benches, fences, ...)."""

    id: int
    type: str
    category: str  # "landmark" | "prop"
    x: float
    y: float
    yaw: float
    z: float
    colour: str
    size: str
    geoms: list[Geom]
    footprints: list[Footprint]
    # Placed after the satellite image was taken: absent from the satellite map.
    recent: bool = False

    @property
    def description(self) -> str:
        return describe(self.type, self.colour, self.size) if self.category == "landmark" else self.type

    def summary(self) -> dict:
        d = {"id": self.id, "type": self.type, "category": self.category, "x": round(self.x, 3),
             "y": round(self.y, 3), "z": round(self.z, 3), "yaw": round(self.yaw, 4), "colour": self.colour,
             "size": self.size, "recent": self.recent,
             "footprints": [{k: round(v, 3) if isinstance(v, float) else v for k, v in asdict(f).items()}
                            for f in self.footprints]}
        if self.category == "landmark":
            d["description"] = self.description
        return d


@dataclass
class PathLine:
    """A way drawn on the ground: a polyline of width `width` metres and surface class `surface`."""

    points: np.ndarray  # [N, 2]
    width: float
    surface: Surface
    closed: bool = False

    def length(self) -> float:
        pts = np.vstack([self.points, self.points[:1]]) if self.closed else self.points
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


@dataclass
class AgentRoute:
    """A moving obstacle walking or driving a closed route at constant speed, deterministic in time."""

    kind: str  # "pedestrian" | "vehicle"
    points: np.ndarray  # [N, 2], closed (the last point joins the first)
    speed: float
    phase_m: float  # arc-length position at t = 0
    radius: float  # collision radius
    half_length: float = 0.0  # vehicles: half length along the heading (footprint = box)
    rgb: tuple[float, float, float] = (0.3, 0.3, 0.6)

    def __post_init__(self) -> None:
        closed = np.vstack([self.points, self.points[:1]])
        seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
        self._closed = closed
        self._cum = np.concatenate([[0.0], np.cumsum(seg)])

    @property
    def loop_length(self) -> float:
        return float(self._cum[-1])

    def pose_at(self, t: float) -> tuple[float, float, float]:
        """(x, y, heading) at time t seconds."""
        s = (self.phase_m + self.speed * t) % self._cum[-1]
        i = int(np.searchsorted(self._cum, s, side="right") - 1)
        i = min(i, len(self._cum) - 2)
        a, b = self._closed[i], self._closed[i + 1]
        seg = self._cum[i + 1] - self._cum[i]
        f = (s - self._cum[i]) / seg if seg > 0 else 0.0
        p = a + f * (b - a)
        return float(p[0]), float(p[1]), math.atan2(b[1] - a[1], b[0] - a[0])


@dataclass
class Park:
    config: ParkConfig
    elevation: np.ndarray  # [ny, nx] metres, south row first
    surface: np.ndarray  # [rows, cols] uint8 Surface, north row first
    paths: list[PathLine]
    objects: list[ParkObject]
    agents: list[AgentRoute]
    works_area: tuple[float, float, float, float] | None  # xmin, ymin, xmax, ymax of the fenced-off works
    # The UAV orthophoto is taken at t = 0 s; the satellite image long before, so vehicles stood elsewhere.
    satellite_time_s: float = -5000.0
    extras: dict = field(default_factory=dict)

    @property
    def frame(self) -> GeoFrame:
        return self.config.frame

    @property
    def size_m(self) -> float:
        return self.config.size_m

    @property
    def landmarks(self) -> list[ParkObject]:
        return [o for o in self.objects if o.category == "landmark"]

    @property
    def elevation_spacing(self) -> float:
        return self.size_m / (self.elevation.shape[1] - 1)

    def height_at(self, x, y) -> np.ndarray | float:
        """Terrain height by bilinear interpolation (arrays or scalars)."""
        sp = self.elevation_spacing
        n_y, n_x = self.elevation.shape
        fx = np.clip(np.asarray(x, dtype=float) / sp, 0, n_x - 1.000001)
        fy = np.clip(np.asarray(y, dtype=float) / sp, 0, n_y - 1.000001)
        ix, iy = fx.astype(int), fy.astype(int)
        ax, ay = fx - ix, fy - iy
        e = self.elevation
        h = (e[iy, ix] * (1 - ax) * (1 - ay) + e[iy, ix + 1] * ax * (1 - ay)
             + e[iy + 1, ix] * (1 - ax) * ay + e[iy + 1, ix + 1] * ax * ay)
        return h if h.ndim else float(h)

    def surface_at(self, x, y) -> np.ndarray | int:
        res = self.config.ground_resolution_m
        rows, cols = self.surface.shape
        c = np.clip((np.asarray(x) / res).astype(int), 0, cols - 1)
        r = np.clip(((self.size_m - np.asarray(y)) / res).astype(int), 0, rows - 1)
        s = self.surface[r, c]
        return s if np.ndim(s) else int(s)

    def landmark(self, type_: str) -> ParkObject:
        for o in self.landmarks:
            if o.type == type_:
                return o
        raise KeyError(f"park has no landmark of type {type_!r}")

    def to_json(self) -> dict:
        """A description of the park: config, georeference and every object (landmarks first)."""
        fr = self.frame
        objs = sorted(self.objects, key=lambda o: (o.category != "landmark", o.id))
        return {
            "config": asdict(self.config),
            "georeference": {"crs": f"EPSG:{fr.utm_epsg}", "origin_utm": list(fr.origin_utm),
                             "origin_wgs84": [fr.origin_lat, fr.origin_lon], "frame": "local metres, x east, y north, origin south-west corner"},
            "landmarks": [o.summary() for o in objs if o.category == "landmark"],
            "props": [o.summary() for o in objs if o.category == "prop"],
            "paths": [{"surface": p.surface.name.lower(), "width": p.width, "closed": p.closed,
                       "points": np.round(p.points, 2).tolist()} for p in self.paths],
            "works_area": list(self.works_area) if self.works_area else None,
            "agents": [{"kind": a.kind, "speed": a.speed, "loop_length": round(a.loop_length, 2)} for a in self.agents],
        }

    def write_json(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.to_json(), indent=1))
        return path
