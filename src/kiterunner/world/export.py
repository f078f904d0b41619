"""Write a park's products to a folder: orthophoto, satellite map, ground truth, first-person views, park.json."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kiterunner.errors import ConfigError
from kiterunner.geo import write_rgb_geotiff
from kiterunner.outputs import save_png
from kiterunner.world.park import Park, ParkObject
from kiterunner.world.render import ParkRenderer, degrade_to_satellite
from kiterunner.world.traversability import TraversabilityMap, traversability_map


def landmark_viewpoint(park: Park, tmap: TraversabilityMap, landmark: ParkObject, rng: np.random.Generator,
                       distance: tuple[float, float] = (5.0, 9.0)) -> tuple[float, float, float] | None:
    """A free robot pose that looks at `landmark` from a few metres with nothing in between, or None."""
    reach = max((f.bounding_radius() + math.hypot(f.x - landmark.x, f.y - landmark.y) for f in landmark.footprints),
                default=0.5)
    for _ in range(200):
        ang = float(rng.uniform(-math.pi, math.pi))
        d = reach + float(rng.uniform(*distance))
        x, y = landmark.x + d * math.cos(ang), landmark.y + d * math.sin(ang)
        near = (landmark.x + (reach + 0.6) * math.cos(ang), landmark.y + (reach + 0.6) * math.sin(ang))
        if tmap.is_free(x, y) and tmap.segment_free((x, y), near):
            return x, y, math.atan2(landmark.y - y, landmark.x - x)
    return None


MAX_RASTER_SIDE_PX = 20_000  # an orthophoto side beyond this (e.g. 200 m at 1 cm) would not fit in memory
FPV_SIZE_PX = (8, 2048)


def check_export_options(size_m: float, ortho_resolution_m: float, satellite_resolution_m: float,
                         fpv_size: tuple[int, int]) -> None:
    """Refuse export options that cannot give a park's products, naming the command-line option, before any
    rendering or output."""
    for option, res in (("--resolution", ortho_resolution_m), ("--satellite-resolution", satellite_resolution_m)):
        if not (math.isfinite(res) and res > 0):
            raise ConfigError(f"{option} must be a positive number of metres per pixel, got {res}")
        side = math.ceil(size_m / res)
        if side > MAX_RASTER_SIDE_PX:
            raise ConfigError(f"{option} {res:g} gives a {side} px wide raster of a {size_m:g} m park; at most "
                              f"{MAX_RASTER_SIDE_PX} px (choose at least {size_m / MAX_RASTER_SIDE_PX:g} m per pixel)")
    lo, hi = FPV_SIZE_PX
    if not all(lo <= v <= hi for v in fpv_size):
        raise ConfigError(f"--fpv-size must be within {lo}-{hi} px, got {fpv_size[0]}")


def export_world(park: Park, out: str | Path, *, ortho_resolution_m: float = 0.1,
                 satellite_resolution_m: float = 0.5, fpv_size: tuple[int, int] = (96, 96)) -> dict[str, Path]:
    """Render and write everything `kiterunner world render` promises; returns the written paths by name."""
    check_export_options(park.size_m, ortho_resolution_m, satellite_resolution_m, fpv_size)
    out = Path(out)
    fr = park.frame
    written: dict[str, Path] = {}
    with ParkRenderer(park, width=fpv_size[0], height=fpv_size[1]) as renderer:
        ortho = renderer.orthophoto(ortho_resolution_m)
        sat = degrade_to_satellite(renderer.orthophoto(satellite_resolution_m, satellite=True), park.config.seed)
        written["ortho.tif"] = write_rgb_geotiff(out / "ortho.tif", ortho, fr, ortho_resolution_m)
        written["ortho.png"] = save_png(out / "ortho.png", ortho)
        written["satellite.tif"] = write_rgb_geotiff(out / "satellite.tif", sat, fr, satellite_resolution_m)
        tmap = traversability_map(park, ortho_resolution_m)
        written["traversability.tif"] = tmap.to_geotiff(out / "traversability.tif")
        rng = np.random.default_rng(park.config.seed)
        for k, lm in enumerate(park.landmarks):
            pose = landmark_viewpoint(park, tmap, lm, rng)
            if pose is None:
                continue
            name = f"fpv_{k:02d}_{lm.type}.png"
            written[name] = save_png(out / name, renderer.fpv(*pose, t=0.0))
    written["park.json"] = park.write_json(out / "park.json")
    return written
