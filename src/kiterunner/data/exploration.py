"""A simulated exploration drive that records a topological graph of a park (the world side of graph building).

The tour drives every way of the park (its path polylines), then covers the open areas in a cross-hatch of
east-west and north-south lanes `lane_spacing_m` apart. Along each, a node is recorded every `node_spacing_m`
where the ground is free; a lane is cut into separate passes where an obstacle blocks it. At each node the
robot takes `views` first-person images at fixed compass headings (0, 90, 180, 270 degrees for four views) and
reads its GPS receiver (kiterunner.world.sensors.GpsSensor; it waits for a fix during a dropout). The graph is
built from what the robot has: GPS positions, headings and images (kiterunner.graph.build).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from kiterunner.errors import ConfigError
from kiterunner.geo import write_rgb_geotiff
from kiterunner.graph.build import GraphBuildConfig, GraphBuilder, Sample
from kiterunner.graph.graph import TopologicalGraph
from kiterunner.outputs import prepare_output_dir
from kiterunner.world import Park, ParkConfig, ParkRenderer, generate_park, traversability_map
from kiterunner.world.sensors import GpsConfig, GpsSensor


@dataclass(frozen=True)
class ExplorationConfig:
    node_spacing_m: float = 4.0
    lane_spacing_m: float = 8.0
    views: int = 4
    image_size: int = 96
    speed_m_s: float = 1.0
    ortho_resolution_m: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        if not 1.0 <= self.node_spacing_m <= 20.0:
            raise ConfigError(f"node_spacing_m must be within 1-20 m, got {self.node_spacing_m}")
        if not self.node_spacing_m <= self.lane_spacing_m <= 50.0:
            raise ConfigError("lane_spacing_m must be within node_spacing_m and 50 m")
        if not 1 <= self.views <= 16:
            raise ConfigError(f"views must be within 1-16, got {self.views}")
        if self.image_size < 16 or not self.speed_m_s > 0 or not self.ortho_resolution_m > 0:
            raise ConfigError("image_size must be >= 16, speed and ortho resolution > 0")


def _resample(points: np.ndarray, step: float, closed: bool) -> np.ndarray:
    pts = np.vstack([points, points[:1]]) if closed else points
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return pts[:1]
    at = np.arange(0.0, s[-1] + 1e-9, step)
    return np.stack([np.interp(at, s, pts[:, 0]), np.interp(at, s, pts[:, 1])], axis=1)


def _free_runs(points: np.ndarray, tmap) -> list[np.ndarray]:
    """Split a polyline's samples into runs of free points joined by free segments."""
    runs, cur = [], []
    for p in points:
        if not tmap.is_free(p[0], p[1]):
            if cur:
                runs.append(np.array(cur))
            cur = []
            continue
        if cur and not tmap.segment_free(cur[-1], p):
            runs.append(np.array(cur))
            cur = []
        cur.append(p)
    if cur:
        runs.append(np.array(cur))
    return [r for r in runs if len(r) >= 1]


def exploration_tour(park: Park, tmap, cfg: ExplorationConfig) -> list[np.ndarray]:
    """The passes of the tour: local positions [K, 2] each, in driving order."""
    passes: list[np.ndarray] = []
    for line in park.paths:
        passes += _free_runs(_resample(line.points, cfg.node_spacing_m, line.closed), tmap)
    size = park.size_m
    lanes = np.arange(cfg.lane_spacing_m / 2, size, cfg.lane_spacing_m)
    along = np.arange(cfg.node_spacing_m / 2, size, cfg.node_spacing_m)
    for k, c in enumerate(lanes):  # east-west lanes, alternating direction
        xs = along if k % 2 == 0 else along[::-1]
        passes += _free_runs(np.stack([xs, np.full_like(xs, c)], axis=1), tmap)
    for k, c in enumerate(lanes):  # north-south lanes
        ys = along if k % 2 == 0 else along[::-1]
        passes += _free_runs(np.stack([np.full_like(ys, c), ys], axis=1), tmap)
    return passes


def explore_park(park_config: ParkConfig, out: str | Path, config: ExplorationConfig | None = None,
                 build_config: GraphBuildConfig | None = None, *, progress: bool = True) -> TopologicalGraph:
    """Drive the exploration tour of a park and write its graph folder (with the park's orthophoto, ortho.tif)."""
    cfg = config or ExplorationConfig()
    build_cfg = build_config or GraphBuildConfig(node_spacing_m=cfg.node_spacing_m, images_per_node=cfg.views)
    folder = prepare_output_dir(out, "graph build")
    park = generate_park(park_config)
    tmap = traversability_map(park)
    passes = exploration_tour(park, tmap, cfg)
    frame = park.frame
    gps = GpsSensor(frame, GpsConfig(), np.random.default_rng([park_config.seed, cfg.seed, 77]))
    headings = [2 * math.pi * k / cfg.views for k in range(cfg.views)]
    with ParkRenderer(park, cfg.image_size, cfg.image_size) as renderer:
        img = renderer.orthophoto(cfg.ortho_resolution_m)
        write_rgb_geotiff(folder / "ortho.tif", img, frame, cfg.ortho_resolution_m)
        meta = {"source": {"kind": "simulated-exploration", "park": asdict(park_config), "exploration": asdict(cfg)},
                "orthophoto": "ortho.tif"}
        builder = GraphBuilder(frame.utm_epsg, folder, build_cfg, meta)
        t, last = 0.0, None
        total = sum(len(p) for p in passes)
        bar = tqdm(total=total, desc=f"explore {park_config.kind} {park_config.seed}", unit="node", disable=not progress)
        for pass_id, pts in enumerate(passes):
            samples = []
            for i, p in enumerate(pts):
                t += (np.linalg.norm(p - last) if last is not None else 0.0) / cfg.speed_m_s
                last = p
                fix = gps.read(p[0], p[1], t)
                while not fix.valid:  # wait for the receiver to come back
                    t += 1.0
                    fix = gps.read(p[0], p[1], t)
                e, n = frame.wgs84_to_local(fix.lat, fix.lon)
                e, n = frame.local_to_utm(e, n)
                d = pts[min(i + 1, len(pts) - 1)] - pts[max(i - 1, 0)]
                yaw = math.atan2(d[1], d[0]) if np.any(d) else 0.0
                samples.append(Sample(utm=(float(e), float(n)), gps=(fix.lat, fix.lon), yaw=yaw,
                                      images=lambda x=float(p[0]), y=float(p[1]): [renderer.fpv(x, y, h) for h in headings]))
            builder.add_pass(samples, pass_id)
            bar.update(len(pts))
        bar.close()
        return builder.finish()
