"""Mapping orthophotos of any size: overlapping tiles blended with a smooth weight, written block by block."""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import numpy as np
import rasterio
import torch
import torch.nn.functional as F
from rasterio.windows import Window

from kiterunner.errors import GeoTiffError
from kiterunner.global_planner.model import TraversabilityUNet
from kiterunner.global_planner.raster import model_grid_shape, ortho_info, read_ortho, to_model_input, to_uint8
from kiterunner.outputs import atomic_output


def _tile_starts(length: int, tile: int, overlap: int) -> list[int]:
    if length <= tile:
        return [0]
    step = tile - 2 * overlap
    starts = list(range(0, length - tile, step)) + [length - tile]
    return sorted(set(starts))


def _blend_window(tile_h: int, tile_w: int, overlap: int) -> torch.Tensor:
    """Weight that rises smoothly (raised cosine) over `overlap` pixels from each tile border and is 1 inside."""

    def ramp(n: int) -> torch.Tensor:
        w = torch.ones(n)
        if overlap > 0:
            t = (torch.arange(overlap, dtype=torch.float32) + 0.5) / overlap
            edge = 0.5 - 0.5 * torch.cos(math.pi * t)
            k = min(overlap, n // 2)
            w[:k] = edge[:k]
            w[n - k:] = torch.minimum(w[n - k:], edge[:k].flip(0))
        return w.clamp_min(1e-3)

    return ramp(tile_h)[:, None] * ramp(tile_w)[None, :]


@torch.no_grad()
def predict_tensor(model: TraversabilityUNet, x: torch.Tensor, tile_px: int | None = None,
                   overlap_px: int | None = None) -> torch.Tensor:
    """Traversability probabilities [h,w] of a network input [1,4,h,w] on the model grid, by blended tiles.
    A tile at least as large as the input gives the whole-image pass."""
    cfg = model.config
    tile = tile_px or cfg.tile_px
    overlap = cfg.tile_overlap_px if overlap_px is None else overlap_px
    mult = 2 ** (cfg.levels - 1)
    _, _, h, w = x.shape
    th = min(tile, math.ceil(h / mult) * mult)
    tw = min(tile, math.ceil(w / mult) * mult)
    pad_h, pad_w = max(th - h, 0), max(tw - w, 0)
    if pad_h or pad_w:  # padding is no-data (all channels 0, valid mask 0)
        x = F.pad(x, (0, pad_w, 0, pad_h))
    H, W = x.shape[-2:]
    acc = torch.zeros(H, W)
    wsum = torch.zeros(H, W)
    weight = _blend_window(th, tw, overlap if (H > th or W > tw) else 0)
    model = model.to(memory_format=torch.channels_last)  # about 1.5x faster convolutions on the CPU
    for r0 in _tile_starts(H, th, overlap):
        for c0 in _tile_starts(W, tw, overlap):
            logits, _ = model(x[:, :, r0:r0 + th, c0:c0 + tw].contiguous(memory_format=torch.channels_last))
            acc[r0:r0 + th, c0:c0 + tw] += torch.sigmoid(logits[0, 0]) * weight
            wsum[r0:r0 + th, c0:c0 + tw] += weight
    return (acc / wsum)[:h, :w]


def predict_array(model: TraversabilityUNet, stats: dict, rgb: np.ndarray, valid: np.ndarray, input_res_m: float,
                  tile_px: int | None = None, overlap_px: int | None = None) -> np.ndarray:
    """Probabilities float32 [h,w] on the input grid of an orthophoto array rgb uint8 [3,h,w] (0 where invalid)."""
    h, w = valid.shape
    shape = model_grid_shape(h, w, input_res_m, model.config.resolution_m)
    x = to_model_input(rgb, valid, shape, stats["mean"], stats["std"])
    prob = predict_tensor(model, x, tile_px, overlap_px)
    if prob.shape != (h, w):
        prob = F.interpolate(prob[None, None], size=(h, w), mode="bilinear", align_corners=False)[0, 0]
    out = prob.numpy().astype(np.float32)
    out[~valid] = 0.0
    return out


def predict_geotiff(model: TraversabilityUNet, stats: dict, ortho_path: str | os.PathLike,
                    out_path: str | os.PathLike, *, block_px: int | None = None, progress: bool = True) -> Path:
    """Write the traversability probability GeoTIFF (1 float32 band, same grid and CRS) of an orthophoto.

    Works block by block: each block of block_px x block_px input pixels is read with a halo of context (the tile
    overlap, in input pixels), mapped by blended tiles, cropped to the block and written, so memory stays bounded
    whatever the raster size. No-data pixels get probability 0 (unknown ground counts as untraversable)."""
    from tqdm import tqdm

    cfg = model.config
    info = ortho_info(ortho_path, cfg.resolution_m)
    block = block_px or cfg.block_px
    factor = cfg.resolution_m / info.resolution_m  # input pixels per model pixel
    halo = int(math.ceil(cfg.tile_overlap_px * factor))
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    profile = {"driver": "GTiff", "height": info.rows, "width": info.cols, "count": 1, "dtype": "float32",
               "crs": info.crs, "transform": info.transform, "compress": "deflate", "BIGTIFF": "IF_SAFER"}
    if info.rows >= 256 and info.cols >= 256:
        profile.update(tiled=True, blockxsize=256, blockysize=256)
    blocks = [(r, c) for r in range(0, info.rows, block) for c in range(0, info.cols, block)]
    any_valid = False
    with atomic_output(out_path, suffix=".tmp.tif") as tmp:
        with rasterio.open(tmp, "w", **profile) as dst:
            dst.set_band_description(1, "traversable_probability")
            for r, c in tqdm(blocks, desc="gp predict", unit="block", disable=not progress or len(blocks) < 2):
                h, w = min(block, info.rows - r), min(block, info.cols - c)
                r0, c0 = max(r - halo, 0), max(c - halo, 0)
                r1, c1 = min(r + h + halo, info.rows), min(c + w + halo, info.cols)
                rgb, valid, _ = read_ortho(ortho_path, Window(c0, r0, c1 - c0, r1 - r0))
                if not valid.any():
                    prob = np.zeros((h, w), np.float32)
                else:
                    any_valid = True
                    full = predict_array(model, stats, rgb, valid, info.resolution_m)
                    prob = full[r - r0:r - r0 + h, c - c0:c - c0 + w]
                dst.write(prob[None], window=Window(c, r, w, h))
        if not any_valid:
            raise GeoTiffError(f"{ortho_path}: every pixel is no-data; there is nothing to map")
    return out_path


def overlay_png(ortho_path: str | os.PathLike, prob_path: str | os.PathLike, png_path: str | os.PathLike,
                max_side: int = 2048, alpha: float = 0.5) -> Path:
    """PNG of the orthophoto with the probability as a red (0) to green (1) colour map, downsampled to max_side."""
    from matplotlib import colormaps
    from rasterio.enums import Resampling

    from kiterunner.outputs import save_png

    info = ortho_info(ortho_path)
    scale = min(1.0, max_side / max(info.rows, info.cols))
    out_h, out_w = max(1, round(info.rows * scale)), max(1, round(info.cols * scale))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        with rasterio.open(ortho_path) as src:
            rgb = src.read((1, 2, 3), out_shape=(3, out_h, out_w), resampling=Resampling.average)
        with rasterio.open(prob_path) as src:
            prob = src.read(1, out_shape=(out_h, out_w), resampling=Resampling.bilinear)
    rgb = to_uint8(rgb, ortho_path)
    colours = colormaps["RdYlGn"](np.clip(prob, 0, 1))[..., :3] * 255.0
    img = (1 - alpha) * np.moveaxis(rgb, 0, -1).astype(np.float32) + alpha * colours
    return save_png(png_path, np.clip(img, 0, 255).astype(np.uint8))
