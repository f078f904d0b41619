"""Coordinate frames (park-local metres, UTM, WGS84, raster pixels) and GeoTIFF I/O."""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, fields
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import rasterio
import rasterio.errors
from affine import Affine
from pyproj import Transformer
from rasterio.coords import BoundingBox
from rasterio.crs import CRS
from rasterio.windows import Window

from kiterunner.errors import ConfigError, GeoTiffError, checked_config_dict
from kiterunner.outputs import atomic_output

__all__ = [
    "GeoFrame",
    "GeoRaster",
    "write_geotiff",
    "write_rgb_geotiff",
    "read_geotiff",
    "open_geotiff_info",
    "utm_epsg_for",
    "to_robot_frame",
    "to_world_frame",
]

ArrayLike = Any  # scalars or array-likes of floats

_WGS84 = "EPSG:4326"


def utm_epsg_for(lat: float, lon: float) -> int:
    """EPSG code of the WGS84 UTM zone containing (lat, lon): 326xx north, 327xx south.

    Uses the regular 6-degree zones only; the Norway (32V) and Svalbard (31X-37X)
    exceptions are deliberately ignored, so a frame there is still exact, just in
    the "regular" zone rather than the officially widened one.
    """
    zone = int(math.floor((lon + 180.0) / 6.0)) + 1
    zone = min(max(zone, 1), 60)  # lon == 180 belongs to zone 60
    return (32600 if lat >= 0.0 else 32700) + zone


@lru_cache(maxsize=64)
def _transformer(src: str, dst: str) -> Transformer:
    # Building a Transformer costs milliseconds; cache by CRS strings so that
    # per-point calls in loops stay cheap.
    return Transformer.from_crs(src, dst, always_xy=True)


def _as_float(a: ArrayLike) -> np.ndarray:
    return np.asarray(a, dtype=np.float64)


def _positive_resolution(resolution_m: float) -> float:
    try:
        res = float(resolution_m)
    except (TypeError, ValueError):
        raise ConfigError(f"resolution_m must be a number, got {resolution_m!r}") from None
    if not math.isfinite(res) or res <= 0.0:
        raise ConfigError(f"resolution_m must be > 0, got {resolution_m!r}")
    return res


@dataclass(frozen=True)
class GeoFrame:
    """The local metric frame of a park: x east, y north, metres, origin at the park's south-west corner,
    axes aligned with the UTM grid of the zone containing (origin_lat, origin_lon)."""

    origin_lat: float = 48.137
    origin_lon: float = 11.575
    width_m: float = 200.0
    height_m: float = 200.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool):
                raise ConfigError(f"GeoFrame.{f.name} must be a number, got {value!r}")
            try:
                fv = float(value)
            except (TypeError, ValueError):
                raise ConfigError(f"GeoFrame.{f.name} must be a number, got {value!r}") from None
            if not math.isfinite(fv):
                raise ConfigError(f"GeoFrame.{f.name} must be finite, got {value!r}")
            object.__setattr__(self, f.name, fv)
        if not -80.0 <= self.origin_lat <= 84.0:
            raise ConfigError(
                f"GeoFrame.origin_lat must be within -80..84 (the UTM range), got {self.origin_lat}"
            )
        if not -180.0 <= self.origin_lon <= 180.0:
            raise ConfigError(f"GeoFrame.origin_lon must be within -180..180, got {self.origin_lon}")
        if self.width_m <= 0.0:
            raise ConfigError(f"GeoFrame.width_m must be > 0, got {self.width_m}")
        if self.height_m <= 0.0:
            raise ConfigError(f"GeoFrame.height_m must be > 0, got {self.height_m}")

    # --- CRS -------------------------------------------------------------------------

    @property
    def utm_epsg(self) -> int:
        """EPSG code of the UTM zone the frame is expressed in."""
        return utm_epsg_for(self.origin_lat, self.origin_lon)

    @property
    def crs(self) -> CRS:
        """The frame's UTM CRS, for writing GeoTIFFs."""
        return CRS.from_epsg(self.utm_epsg)

    @cached_property
    def origin_utm(self) -> tuple[float, float]:
        """(easting, northing) of local (0, 0)."""
        e, n = _transformer(_WGS84, f"EPSG:{self.utm_epsg}").transform(self.origin_lon, self.origin_lat)
        return float(e), float(n)

    # --- local <-> UTM <-> WGS84 -------------------------------------------------------

    def local_to_utm(self, x: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Local (x, y) metres -> UTM (easting, northing)."""
        e0, n0 = self.origin_utm
        return e0 + _as_float(x), n0 + _as_float(y)

    def utm_to_local(self, e: ArrayLike, n: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """UTM (easting, northing) -> local (x, y) metres."""
        e0, n0 = self.origin_utm
        return _as_float(e) - e0, _as_float(n) - n0

    def local_to_wgs84(self, x: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Local (x, y) metres -> (lat, lon) degrees. Note the order: lat first."""
        e, n = self.local_to_utm(x, y)
        lon, lat = _transformer(f"EPSG:{self.utm_epsg}", _WGS84).transform(e, n)
        return _as_float(lat), _as_float(lon)

    def wgs84_to_local(self, lat: ArrayLike, lon: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(lat, lon) degrees -> local (x, y) metres."""
        e, n = _transformer(_WGS84, f"EPSG:{self.utm_epsg}").transform(_as_float(lon), _as_float(lat))
        return self.utm_to_local(e, n)

    # --- raster geometry --------------------------------------------------------------

    def transform(self, resolution_m: float) -> Affine:
        """North-up geotransform of a raster covering the frame; top-left corner at (E0, N0 + height_m)."""
        res = _positive_resolution(resolution_m)
        e0, n0 = self.origin_utm
        return Affine(res, 0.0, e0, 0.0, -res, n0 + self.height_m)

    def raster_shape(self, resolution_m: float) -> tuple[int, int]:
        """(rows, cols) of a raster covering the frame at that resolution."""
        res = _positive_resolution(resolution_m)
        # The small slack stops 200 / 0.1 = 2000.0000000000002 from becoming 2001.
        rows = math.ceil(self.height_m / res - 1e-9)
        cols = math.ceil(self.width_m / res - 1e-9)
        return max(rows, 1), max(cols, 1)

    def local_to_pixel(
        self, x: ArrayLike, y: ArrayLike, resolution_m: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Local (x, y) -> continuous (col, row); (0, 0) is the top-left corner, pixel centres at +0.5."""
        res = _positive_resolution(resolution_m)
        return _as_float(x) / res, (self.height_m - _as_float(y)) / res

    def pixel_to_local(
        self, col: ArrayLike, row: ArrayLike, resolution_m: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Continuous (col, row) -> local (x, y)."""
        res = _positive_resolution(resolution_m)
        return _as_float(col) * res, self.height_m - _as_float(row) * res

    # --- serialisation ----------------------------------------------------------------

    def to_dict(self) -> dict[str, float]:
        """Plain dict of the constructor values (JSON/YAML friendly)."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GeoFrame:
        """Inverse of to_dict; missing keys take the defaults, unknown keys are refused."""
        return cls(**checked_config_dict(cls, d, "a GeoFrame"))


def _check_projected(crs: CRS, what: str) -> None:
    if crs.is_geographic or not crs.is_projected:
        raise GeoTiffError(
            f"{what} is in a geographic CRS ({crs.to_string()}); the orthophoto must be in a "
            "projected metric CRS such as UTM"
        )


@dataclass
class GeoRaster:
    """A raster read from (or to be written to) a GeoTIFF: data with shape (bands, rows, cols), its affine transform and CRS.
    Works for any north-up georeferenced raster (e.g. an OpenDroneMap orthophoto), not only our parks."""

    data: np.ndarray
    transform: Affine
    crs: CRS
    nodata: float | None = None
    band_names: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        self.data = np.asarray(self.data)
        if self.data.ndim == 2:
            self.data = self.data[np.newaxis]
        if self.data.ndim != 3:
            raise GeoTiffError(f"GeoRaster data must be (rows, cols) or (bands, rows, cols), got shape {self.data.shape}")
        if not isinstance(self.crs, CRS):
            self.crs = CRS.from_user_input(self.crs)
        if self.band_names is not None:
            self.band_names = tuple(self.band_names)
            if len(self.band_names) != self.bands:
                raise GeoTiffError(f"GeoRaster has {self.bands} bands but {len(self.band_names)} band names")

    @property
    def bands(self) -> int:
        """Number of bands."""
        return int(self.data.shape[0])

    @property
    def rows(self) -> int:
        """Number of pixel rows."""
        return int(self.data.shape[1])

    @property
    def cols(self) -> int:
        """Number of pixel columns."""
        return int(self.data.shape[2])

    @property
    def resolution_m(self) -> float:
        """Ground size of a (square, north-up) pixel in CRS units."""
        t = self.transform
        if t.b != 0.0 or t.d != 0.0:
            raise GeoTiffError(f"raster is rotated (transform b={t.b}, d={t.d}); only north-up rasters are supported")
        a, e = abs(t.a), abs(t.e)
        if a == 0.0 or abs(a - e) > 1e-6 * max(a, e):
            raise GeoTiffError(f"raster pixels are not square ({a} x {e})")
        return a

    @property
    def bounds(self) -> BoundingBox:
        """(left, bottom, right, top) in the raster's CRS."""
        t = self.transform
        xs = [t.c, t.c + t.a * self.cols + t.b * self.rows, t.c + t.a * self.cols, t.c + t.b * self.rows]
        ys = [t.f, t.f + t.d * self.cols + t.e * self.rows, t.f + t.d * self.cols, t.f + t.e * self.rows]
        return BoundingBox(min(xs), min(ys), max(xs), max(ys))

    def utm_to_pixel(self, e: ArrayLike, n: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """CRS (easting, northing) -> continuous (col, row)."""
        # Explicit coefficients: affine's `*` on tuples of arrays is deprecated.
        inv = ~self.transform
        e, n = _as_float(e), _as_float(n)
        return inv.a * e + inv.b * n + inv.c, inv.d * e + inv.e * n + inv.f

    def pixel_to_utm(self, col: ArrayLike, row: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Continuous (col, row) -> CRS (easting, northing)."""
        t = self.transform
        col, row = _as_float(col), _as_float(row)
        return t.a * col + t.b * row + t.c, t.d * col + t.e * row + t.f

    def wgs84_to_pixel(self, lat: ArrayLike, lon: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(lat, lon) degrees -> continuous (col, row), via the raster's own projected CRS."""
        _check_projected(self.crs, "raster")
        e, n = _transformer(_WGS84, self.crs.to_wkt()).transform(_as_float(lon), _as_float(lat))
        return self.utm_to_pixel(e, n)

    def pixel_to_wgs84(self, col: ArrayLike, row: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Continuous (col, row) -> (lat, lon) degrees."""
        _check_projected(self.crs, "raster")
        e, n = self.pixel_to_utm(col, row)
        lon, lat = _transformer(self.crs.to_wkt(), _WGS84).transform(e, n)
        return _as_float(lat), _as_float(lon)

    def image(self) -> np.ndarray:
        """(rows, cols, bands) view of the data, e.g. for RGB display."""
        return np.moveaxis(self.data, 0, -1)


# --- GeoTIFF I/O ------------------------------------------------------------------------


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def write_geotiff(
    path: str | os.PathLike[str],
    data: np.ndarray,
    transform: Affine,
    crs: CRS | str | int,
    *,
    nodata: float | None = None,
    band_names: tuple[str, ...] | list[str] | None = None,
    compress: str | None = "deflate",
) -> Path:
    """Write (rows, cols) or (bands, rows, cols) data as a GeoTIFF, atomically; returns the path."""
    path = Path(path)
    arr = np.asarray(data)
    if arr.ndim == 2:
        arr = arr[np.newaxis]
    if arr.ndim != 3 or 0 in arr.shape:
        raise GeoTiffError(f"{path}: data must be (rows, cols) or (bands, rows, cols), got shape {np.shape(data)}")
    if arr.dtype == np.bool_:
        arr = arr.astype(np.uint8)
    bands, rows, cols = arr.shape
    if band_names is not None and len(band_names) != bands:
        raise GeoTiffError(f"{path}: {bands} bands but {len(band_names)} band names")
    try:
        crs_obj = crs if isinstance(crs, CRS) else CRS.from_user_input(crs)
    except rasterio.errors.CRSError as exc:
        raise GeoTiffError(f"{path}: invalid CRS {crs!r} ({_one_line(exc)})") from None

    profile: dict[str, Any] = {
        "driver": "GTiff",
        "height": rows,
        "width": cols,
        "count": bands,
        "dtype": arr.dtype.name,
        "crs": crs_obj,
        "transform": transform,
    }
    if nodata is not None:
        profile["nodata"] = nodata
    if compress:
        profile["compress"] = compress
    if rows >= 256 and cols >= 256:
        profile.update(tiled=True, blockxsize=256, blockysize=256)
    if bands == 3 and arr.dtype == np.uint8:
        profile["photometric"] = "RGB"

    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_output(path, suffix=".tmp.tif") as tmp, rasterio.open(tmp, "w", **profile) as dst:
            dst.write(arr)
            if band_names is not None:
                for i, name in enumerate(band_names, start=1):
                    dst.set_band_description(i, str(name))
    except rasterio.errors.RasterioError as exc:
        raise GeoTiffError(f"{path}: could not write GeoTIFF ({_one_line(exc)})") from None
    return path


def _open_checked(path: Path) -> rasterio.io.DatasetReader:
    if not path.exists():
        raise GeoTiffError(f"{path}: no such file")
    try:
        with warnings.catch_warnings():
            # We report missing georeference ourselves, as a GeoTiffError.
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            src = rasterio.open(path)
    except rasterio.errors.RasterioError as exc:
        raise GeoTiffError(f"{path}: not a readable GeoTIFF ({_one_line(exc)})") from None
    try:
        if src.driver != "GTiff":
            raise GeoTiffError(f"{path}: not a GeoTIFF (GDAL driver {src.driver})")
        if src.crs is None:
            raise GeoTiffError(
                f"{path} has no CRS: it is not georeferenced; an orthophoto needs a projected CRS such as UTM"
            )
        if src.transform == Affine.identity():
            raise GeoTiffError(f"{path}: no georeference (identity or missing geotransform)")
    except BaseException:
        src.close()
        raise
    return src


def _check_band_count(path: Path, found: int, bands: int | tuple[int, ...] | None) -> None:
    if bands is None:
        return
    allowed = (bands,) if isinstance(bands, int) else tuple(bands)
    if found not in allowed:
        expected = str(allowed[0]) if len(allowed) == 1 else " or ".join(str(b) for b in allowed)
        raise GeoTiffError(f"{path}: expected {expected} band(s), found {found}")


def open_geotiff_info(path: str | os.PathLike[str]) -> tuple[int, int, int, Affine, CRS]:
    """(bands, rows, cols, transform, crs) of a GeoTIFF, validated like read_geotiff, without reading pixels."""
    path = Path(path)
    with _open_checked(path) as src:
        return src.count, src.height, src.width, src.transform, src.crs


def read_geotiff(
    path: str | os.PathLike[str],
    *,
    bands: int | tuple[int, ...] | None = None,
    window: Window | None = None,
) -> GeoRaster:
    """Read a georeferenced GeoTIFF (optionally a Window of it); `bands` is the allowed band count(s)."""
    path = Path(path)
    with _open_checked(path) as src:
        _check_band_count(path, src.count, bands)
        if window is not None:
            window = Window(*window) if not isinstance(window, Window) else window
            window = window.round_offsets().round_lengths()
            if (
                window.col_off < 0
                or window.row_off < 0
                or window.width <= 0
                or window.height <= 0
                or window.col_off + window.width > src.width
                or window.row_off + window.height > src.height
            ):
                raise GeoTiffError(
                    f"{path}: window {window} is outside the {src.height} x {src.width} raster"
                )
            # Same as src.window_transform, without its deprecated Affine `*` use.
            transform = src.transform @ Affine.translation(window.col_off, window.row_off)
        else:
            transform = src.transform
        try:
            data = src.read(window=window)
        except rasterio.errors.RasterioError as exc:
            raise GeoTiffError(f"{path}: could not read pixels ({_one_line(exc)})") from None
        descriptions = src.descriptions
        band_names = None
        if any(descriptions):
            band_names = tuple(d or "" for d in descriptions)
        return GeoRaster(data=data, transform=transform, crs=src.crs, nodata=src.nodata, band_names=band_names)


def write_rgb_geotiff(path: str | os.PathLike[str], image: np.ndarray, frame: GeoFrame, resolution_m: float) -> Path:
    """An RGB image (rows x cols x 3 uint8, north-up) covering `frame` at `resolution_m`, as a 3-band GeoTIFF."""
    return write_geotiff(path, np.asarray(image).transpose(2, 0, 1), frame.transform(resolution_m), frame.crs,
                         band_names=("red", "green", "blue"))


# --- the robot frame: x forward, y left, at a pose (origin, yaw) in any metric frame ---


def to_robot_frame(points: np.ndarray, origin: np.ndarray, yaw: float) -> np.ndarray:
    """World points [..., 2] -> the robot frame at (origin, yaw): x forward, y left."""
    d = np.asarray(points, float) - np.asarray(origin, float)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def to_world_frame(points: np.ndarray, origin: np.ndarray, yaw: float) -> np.ndarray:
    """Robot-frame points [..., 2] at (origin, yaw) -> world points."""
    p = np.asarray(points, float)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1]], axis=-1) + np.asarray(origin, float)


def path_check_points(paths: np.ndarray) -> np.ndarray:
    """[K, 2N, 2] the points where robot-frame paths [K, N, 2] are checked against obstacles: their waypoints and
    the midpoints between them, from the robot (the origin) on."""
    p = np.asarray(paths, dtype=np.float64)
    pts = np.concatenate([np.zeros((len(p), 1, 2)), p], axis=1)
    return np.concatenate([pts[:, 1:], 0.5 * (pts[:, 1:] + pts[:, :-1])], axis=1)


def arc_lattice(curvatures: int, max_curvature: float, step_m: float, waypoints: int) -> np.ndarray:
    """[K, N, 2] robot-frame arcs of evenly spread curvatures in [-max, max], N waypoints `step_m` apart."""
    s = step_m * np.arange(1, waypoints + 1)
    out = []
    for k in np.linspace(-max_curvature, max_curvature, curvatures):
        if abs(k) < 1e-9:
            out.append(np.stack([s, np.zeros_like(s)], axis=1))
        else:
            out.append(np.stack([np.sin(k * s) / k, (1 - np.cos(k * s)) / k], axis=1))
    return np.asarray(out)
