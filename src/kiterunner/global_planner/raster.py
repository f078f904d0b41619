"""Reading orthophotos for the network: band and CRS checks, the valid-data mask, resampling to the model grid."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from affine import Affine
from rasterio.crs import CRS
from rasterio.windows import Window

from kiterunner.errors import GeoTiffError
from kiterunner.geo import open_geotiff_info, read_geotiff

ORTHO_BANDS = (3, 4)  # RGB, or RGBA with alpha as the valid-data mask (OpenDroneMap writes RGBA)


@dataclass(frozen=True)
class OrthoInfo:
    """Geometry of an orthophoto GeoTIFF, validated for the Global Planner."""

    path: str
    bands: int
    rows: int
    cols: int
    transform: Affine
    crs: CRS

    @property
    def resolution_m(self) -> float:
        return abs(self.transform.a)


# An input this many times coarser than the model grid is upsampled to it: 10 m/px to 0.2 m/px would ask for
# 2500 model pixels per input pixel (19 GB for a modest raster) and see nothing the model was trained on.
MAX_UPSAMPLE = 8.0


def ortho_info(path: str | os.PathLike, model_res_m: float | None = None) -> OrthoInfo:
    """Validate an orthophoto: a GeoTIFF with a projected (metric) CRS, 3 or 4 bands, north-up square pixels;
    with `model_res_m`, also pixels at most MAX_UPSAMPLE times coarser than the model's."""
    bands, rows, cols, transform, crs = open_geotiff_info(path)
    if crs.is_geographic or not crs.is_projected:
        raise GeoTiffError(f"{path} is in a geographic CRS ({crs.to_string()}); the orthophoto needs a projected "
                           "metric CRS such as UTM")
    if bands not in ORTHO_BANDS:
        raise GeoTiffError(f"{path}: an orthophoto needs 3 (RGB) or 4 (RGBA) bands, found {bands}")
    if transform.b != 0 or transform.d != 0:
        raise GeoTiffError(f"{path}: rotated rasters are not supported (north-up only)")
    a, e = abs(transform.a), abs(transform.e)
    if not (math.isfinite(a) and a > 0) or abs(a - e) > 1e-6 * max(a, e):
        raise GeoTiffError(f"{path}: pixels are not square ({a} x {e})")
    if model_res_m is not None and a > MAX_UPSAMPLE * model_res_m:
        raise GeoTiffError(f"{path}: {a:g} m per pixel is too coarse for the Global Planner, whose model works at "
                           f"{model_res_m:g} m per pixel; give a map of at most {MAX_UPSAMPLE * model_res_m:g} m "
                           "per pixel")
    return OrthoInfo(str(path), bands, rows, cols, transform, crs)


def to_uint8(data: np.ndarray, path: str | os.PathLike) -> np.ndarray:
    """Orthophoto bands of any numeric type as uint8: 16-bit ones scaled from 0..65535, float ones from 0..their
    largest finite value; NaN and infinite values become 0."""
    if data.dtype == np.uint8:
        return data
    if data.dtype.kind not in "uif":
        raise GeoTiffError(f"{path}: unsupported pixel type {data.dtype}")
    finite = data[np.isfinite(data)]
    hi = 65535.0 if data.dtype == np.uint16 else max(float(finite.max()) if finite.size else 1.0, 1.0)
    scaled = np.nan_to_num(data.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0) / hi * 255.0
    return np.clip(scaled, 0, 255).astype(np.uint8)


def read_ortho(path: str | os.PathLike, window: Window | None = None) -> tuple[np.ndarray, np.ndarray, Affine]:
    """(rgb uint8 [3,h,w], valid bool [h,w], transform of the window) of an orthophoto (or a window of it).

    A pixel is invalid where the alpha band is 0 (RGBA) or all three bands equal the file's no-data value."""
    raster = read_geotiff(path, bands=ORTHO_BANDS, window=window)
    # A NaN or infinite colour (float orthophotos) is no-data.
    valid = np.isfinite(raster.data[:3]).all(axis=0)
    data = to_uint8(raster.data, path)
    rgb = data[:3]
    if raster.bands == 4:
        valid &= data[3] > 0
    if raster.nodata is not None and np.isfinite(raster.nodata):
        valid &= ~np.all(raster.data[:3] == raster.nodata, axis=0)
    return np.ascontiguousarray(rgb), valid, raster.transform


def model_grid_shape(rows: int, cols: int, input_res_m: float, model_res_m: float) -> tuple[int, int]:
    """Rows and columns of the model grid covering rows x cols input pixels."""
    f = input_res_m / model_res_m
    return max(1, round(rows * f)), max(1, round(cols * f))


def resample_rgb(rgb: np.ndarray, valid: np.ndarray, out_hw: tuple[int, int]) -> tuple[torch.Tensor, torch.Tensor]:
    """Resample to out_hw (area-weighted when shrinking): (colour [3,h,w] in 0..1, valid [h,w] float 0/1).
    No-data colours do not bleed into their valid neighbours."""
    x = torch.from_numpy(rgb).float().div_(255.0)[None]
    v = torch.from_numpy(valid.astype(np.float32))[None, None]
    x = x * v
    if tuple(x.shape[-2:]) != tuple(out_hw):
        x = F.interpolate(x, size=out_hw, mode="bilinear", antialias=True, align_corners=False)
        v = F.interpolate(v, size=out_hw, mode="bilinear", antialias=True, align_corners=False)
    colour = (x / v.clamp_min(1e-3)).clamp_(0.0, 1.0)
    v = (v > 0.5).float()
    return colour[0] * v[0], v[0, 0]


def normalise(colour: torch.Tensor, valid: torch.Tensor, mean, std) -> torch.Tensor:
    """[...,3,h,w] colours in 0..1 and [...,h,w] valid mask -> network input [...,4,h,w]: (colour-mean)/std
    (0 where invalid) and the valid mask as the 4th channel."""
    m = torch.as_tensor(np.asarray(mean, np.float32)).view(3, 1, 1)
    s = torch.as_tensor(np.asarray(std, np.float32)).view(3, 1, 1)
    v = valid.unsqueeze(-3)
    return torch.cat([(colour - m) / s * v, v], dim=-3)


def to_model_input(rgb: np.ndarray, valid: np.ndarray, out_hw: tuple[int, int], mean, std) -> torch.Tensor:
    """rgb uint8 [3,h,w] and valid [h,w] -> network input [1,4,out_h,out_w]."""
    colour, v = resample_rgb(rgb, valid, out_hw)
    return normalise(colour, v, mean, std)[None]
