"""Pictures: top-down maps with routes and robots drawn on them, frame strips, GIFs."""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw

from kiterunner.outputs import atomic_write_bytes


def to_map_pixels(points: np.ndarray, size_m: float, image_px: int) -> np.ndarray:
    """Local metric points (x east, y north) -> pixel (col, row) of a north-up square map of the whole area."""
    s = image_px / size_m
    pts = np.asarray(points, float).reshape(-1, 2)
    return np.stack([pts[:, 0] * s, (size_m - pts[:, 1]) * s], axis=1)


def draw_route(image: Image.Image, points: np.ndarray, size_m: float, colour=(255, 40, 40), width: int = 3) -> None:
    px = to_map_pixels(points, size_m, image.width)
    if len(px) > 1:
        ImageDraw.Draw(image).line([tuple(p) for p in px], fill=colour, width=width, joint="curve")


def draw_robot(image: Image.Image, x: float, y: float, yaw: float, size_m: float, colour=(255, 230, 0),
               length_px: float = 9.0) -> None:
    (cx, cy), = to_map_pixels(np.array([[x, y]]), size_m, image.width)
    pts = []
    for ang, r in ((0.0, length_px), (2.5, length_px * 0.6), (-2.5, length_px * 0.6)):
        a = yaw + ang
        pts.append((cx + r * math.cos(a), cy - r * math.sin(a)))
    ImageDraw.Draw(image).polygon(pts, fill=colour, outline=(0, 0, 0))


def draw_marker(image: Image.Image, x: float, y: float, size_m: float, colour, radius_px: int = 5,
                label: str | None = None) -> None:
    (cx, cy), = to_map_pixels(np.array([[x, y]]), size_m, image.width)
    d = ImageDraw.Draw(image)
    d.ellipse([cx - radius_px, cy - radius_px, cx + radius_px, cy + radius_px], fill=colour, outline=(0, 0, 0))
    if label:
        d.text((cx + radius_px + 2, cy - radius_px), label, fill=(255, 255, 255), stroke_width=2, stroke_fill=(0, 0, 0))


def frame_strip(frames: Sequence[np.ndarray], count: int = 8, scale: int = 2) -> Image.Image:
    """`count` evenly spaced frames side by side, each enlarged `scale` times."""
    idx = np.linspace(0, len(frames) - 1, min(count, len(frames))).round().astype(int)
    tiles = [Image.fromarray(frames[i]).resize((frames[i].shape[1] * scale, frames[i].shape[0] * scale),
                                               Image.NEAREST) for i in idx]
    strip = Image.new("RGB", (sum(t.width for t in tiles) + 4 * (len(tiles) - 1), tiles[0].height), (255, 255, 255))
    x = 0
    for t in tiles:
        strip.paste(t, (x, 0))
        x += t.width + 4
    return strip


def save_gif(path: str | Path, frames: Sequence[Image.Image], fps: float = 8.0) -> Path:
    buf = io.BytesIO()
    frames = [f.convert("P", palette=Image.ADAPTIVE, colors=255) for f in frames]
    frames[0].save(buf, format="GIF", save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)
    return atomic_write_bytes(path, buf.getvalue())
