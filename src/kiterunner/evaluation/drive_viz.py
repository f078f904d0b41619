"""Pictures of one closed-loop drive from its recorded steps: a GIF of the camera view (with the last plan's
candidate trajectories on the ground) beside the map (route, driven trail, landmarks, robot, interventions), and a
sheet of the candidates at a few moments, for the navigation report."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from kiterunner.errors import ConfigError
from kiterunner.local_planner.viz import project_ground_points
from kiterunner.outputs import save_png
from kiterunner.viz import draw_marker, draw_robot, draw_route, save_gif, to_map_pixels

MAX_GIF_FRAMES = 300
BANNER_S = 1.0  # an intervention's banner stays up this long
STRIP_PX = 20  # the text line under the two panels
BANNER_PX = 22
CHOSEN, OTHER = (40, 230, 40), (240, 70, 60)
ROUTE, TRAIL, LANDMARK, INTERVENED = (80, 170, 255), (255, 60, 60), (60, 220, 60), (255, 0, 255)
BANNER, ROBOT = (200, 0, 0), (255, 230, 0)
_FIXED = (CHOSEN, OTHER, ROUTE, TRAIL, LANDMARK, INTERVENED, BANNER, ROBOT, (255, 255, 255), (0, 0, 0))


@dataclass
class DriveFrame:
    """One control step of a drive: the camera frame (square), the ground-truth pose (x, y, yaw; park-local metres), the
    last plan's candidates ([K, N, 2], robot frame) and the executed one, the kind of intervention that happened
    at this step and the policy's status line, where there are."""

    rgb: np.ndarray
    pose: tuple[float, float, float]
    candidates: np.ndarray | None = None
    chosen: int | None = None
    intervention: str | None = None
    status: str | None = None

    def __post_init__(self) -> None:
        rgb = np.asarray(self.rgb)
        if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[0] != rgb.shape[1]:
            raise ConfigError(f"DriveFrame rgb must be a square HxWx3 uint8 image (the simulator's camera, as "
                              f"project_ground_points assumes), got {rgb.dtype} {rgb.shape}")
        pose = tuple(float(v) for v in np.asarray(self.pose, float).reshape(-1))
        if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
            raise ConfigError(f"DriveFrame pose must be three finite numbers (x, y, yaw), got {self.pose!r}")
        self.rgb, self.pose = rgb, pose
        if self.candidates is not None:
            c = np.asarray(self.candidates, float)
            if c.ndim != 3 or c.shape[2] != 2 or not c.shape[0]:
                raise ConfigError(f"DriveFrame candidates must be [K, N, 2], got {c.shape}")
            self.candidates = c
        if self.chosen is not None:
            k = 0 if self.candidates is None else len(self.candidates)
            if isinstance(self.chosen, bool) or not isinstance(self.chosen, (int, np.integer)) \
                    or not 0 <= self.chosen < k:
                raise ConfigError(f"DriveFrame chosen must index one of its {k} candidates, got {self.chosen!r}")
            self.chosen = int(self.chosen)


@lru_cache(maxsize=4)
def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    return ImageFont.load_default(size)


def _camera_view(frame: DriveFrame, side: int, resample: int = Image.BILINEAR) -> Image.Image:
    """The camera frame enlarged to side x side with the candidates projected on the ground (the chosen one
    green and thick, drawn last)."""
    size = frame.rgb.shape[0]
    view = Image.fromarray(frame.rgb).resize((side, side), resample)
    if frame.candidates is None:
        return view
    d = ImageDraw.Draw(view)
    width = max(1, side // 128)
    order = [k for k in range(len(frame.candidates)) if k != frame.chosen]
    order += [] if frame.chosen is None else [frame.chosen]
    for k in order:
        uv = project_ground_points(np.vstack([np.zeros((1, 2)), frame.candidates[k]]), size) * (side / size)
        pts = [tuple(map(float, p)) for p in uv if np.isfinite(p).all()]
        if len(pts) > 1:
            d.line(pts, fill=CHOSEN if k == frame.chosen else OTHER, width=3 * width if k == frame.chosen else width,
                   joint="curve")
    return view


def _shared_palette(pictures: Sequence[Image.Image], samples: int = 8) -> list[Image.Image]:
    """The pictures in one palette: the drawing colours exactly, the rest fitted to a few frames spread over the
    drive, with one index left free. With one palette the pixels that did not change between frames keep their
    index, so the GIF writer stores them as transparent: several times smaller than a palette per frame."""
    idx = np.linspace(0, len(pictures) - 1, min(samples, len(pictures))).round().astype(int)
    w, h = pictures[0].size
    montage = Image.new("RGB", (w, h * len(idx)))
    for k, i in enumerate(idx):
        montage.paste(pictures[i], (0, k * h))
    fitted = montage.quantize(255 - len(_FIXED), method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    palette = Image.new("P", (1, 1))
    palette.putpalette([v for c in _FIXED for v in c] + fitted.getpalette()[: 3 * (255 - len(_FIXED))])
    return [p.quantize(palette=palette, dither=Image.Dither.NONE) for p in pictures]


def _check_positive(**values: float) -> None:
    for name, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0 or not math.isfinite(v):
            raise ConfigError(f"{name} must be a positive number, got {v!r}")


def gif_stride(n: int, every: int) -> int:
    """The stride between the steps a GIF of n steps shows: `every`, raised where that would give more than
    MAX_GIF_FRAMES frames."""
    return max(every, math.ceil((n - 1) / (MAX_GIF_FRAMES - 2)))


def gif_indices(n: int, every: int) -> list[int]:
    """The steps a GIF of n steps shows: every gif_stride-th from the first, and the last."""
    idx = list(range(0, n, gif_stride(n, every)))
    return idx if idx[-1] == n - 1 else idx + [n - 1]


def drive_gif(frames: Sequence[DriveFrame], ortho_rgb: np.ndarray, extent_m: float, out_gif: str | Path, *,
              route: np.ndarray | None = None, landmarks: Sequence[tuple[float, float, str]] = (), every: int = 3,
              fps: int = 6, side: int = 256, step_s: float = 0.1) -> Path:
    """Write a GIF of the drive, (2 side) x (side + STRIP_PX) px: the camera view with the candidates beside the
    north-up map of the whole park (the orthophoto spans extent_m) with the route (blue), the trail so far (red),
    landmarks (green), past interventions (magenta) and the robot; a red "INTERVENTION: <kind>" banner for
    BANNER_S after one (at least on the first shown step after it); the time and status line below. `step_s` is
    the control period between recorded steps; see gif_indices for which steps are shown."""
    if not frames:
        raise ConfigError("drive_gif needs at least one frame")
    ortho = np.asarray(ortho_rgb)
    if ortho.dtype != np.uint8 or ortho.ndim != 3 or ortho.shape[2] != 3:
        raise ConfigError(f"ortho_rgb must be an HxWx3 uint8 image, got {ortho.dtype} {ortho.shape}")
    _check_positive(extent_m=extent_m, step_s=step_s)
    for name, v in (("every", every), ("fps", fps), ("side", side)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"{name} must be a positive integer, got {v!r}")
    if side < 32:
        raise ConfigError(f"side must be at least 32 px, got {side}")

    base = Image.fromarray(ortho).resize((side, side), Image.BOX if ortho.shape[0] > side else Image.BILINEAR)
    if route is not None:
        draw_route(base, np.asarray(route, float).reshape(-1, 2), extent_m, colour=ROUTE, width=2)
    for x, y, label in landmarks:
        draw_marker(base, float(x), float(y), extent_m, LANDMARK, radius_px=max(2, side // 64), label=label)

    hold = max(round(BANNER_S / step_s), gif_stride(len(frames), every))
    xy = np.array([f.pose[:2] for f in frames])
    events = [(i, f.intervention) for i, f in enumerate(frames) if f.intervention]
    cross = max(3, side // 64)
    pictures = []
    for i in gif_indices(len(frames), every):
        m = base.copy()
        d = ImageDraw.Draw(m)
        draw_route(m, xy[: i + 1], extent_m, colour=TRAIL, width=2)
        for j, _ in events:
            if j <= i:
                (cx, cy), = to_map_pixels(xy[j], extent_m, side)
                d.line([(cx - cross, cy - cross), (cx + cross, cy + cross)], fill=INTERVENED, width=2)
                d.line([(cx - cross, cy + cross), (cx + cross, cy - cross)], fill=INTERVENED, width=2)
        x, y, yaw = frames[i].pose
        draw_robot(m, x, y, yaw, extent_m, colour=ROBOT, length_px=max(5.0, side / 28))
        canvas = Image.new("RGB", (2 * side, side + STRIP_PX), (255, 255, 255))
        canvas.paste(_camera_view(frames[i], side, Image.NEAREST), (0, 0))
        canvas.paste(m, (side, 0))
        dc = ImageDraw.Draw(canvas)
        recent = [kind for j, kind in events if j <= i < j + hold]
        if recent:
            dc.rectangle([0, 0, 2 * side - 1, BANNER_PX - 1], fill=BANNER)
            dc.text((6, 3), f"INTERVENTION: {recent[-1]}", fill=(255, 255, 255), font=_font(15))
        line = f"t {i * step_s:.1f} s" + (f" | {frames[i].status}" if frames[i].status else "")
        dc.text((6, side + 3), line, fill=(0, 0, 0), font=_font(13))
        pictures.append(canvas)
    out = Path(out_gif)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_gif(out, _shared_palette(pictures), fps=fps)


def candidates_sheet(frames: Sequence[DriveFrame], out_png: str | Path, count: int = 4, *, scale: int = 4,
                     step_s: float = 0.1) -> Path:
    """Write a PNG of `count` moments spread over the drive where a plan's candidates exist: the camera view
    (enlarged `scale` times) with the candidates, the chosen one green, stacked vertically and captioned."""
    for name, v in (("count", count), ("scale", scale)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"{name} must be a positive integer, got {v!r}")
    _check_positive(step_s=step_s)
    planned = [i for i, f in enumerate(frames) if f.candidates is not None]
    if not planned:
        raise ConfigError("candidates_sheet needs at least one frame with candidates")
    picks = [planned[k] for k in np.unique(np.linspace(0, len(planned) - 1, min(count, len(planned))).round()
                                           .astype(int))]
    tiles = []
    for i in picks:
        f = frames[i]
        view = _camera_view(f, f.rgb.shape[0] * scale)
        tile = Image.new("RGB", (view.width, view.height + STRIP_PX), (255, 255, 255))
        tile.paste(view, (0, STRIP_PX))
        chosen = "none chosen" if f.chosen is None else f"chosen #{f.chosen} (green)"
        ImageDraw.Draw(tile).text((4, 4), f"t {i * step_s:.1f} s: {len(f.candidates)} candidates, {chosen}",
                                  fill=(0, 0, 0), font=_font(13))
        tiles.append(tile)
    sheet = Image.new("RGB", (max(t.width for t in tiles), sum(t.height for t in tiles) + 6 * (len(tiles) - 1)),
                      (255, 255, 255))
    y = 0
    for t in tiles:
        sheet.paste(t, (0, y))
        y += t.height + 6
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_png(out, sheet)
