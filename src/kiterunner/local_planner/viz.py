"""Pictures of the candidates (the paper's Fig. 2): projected on the first-person image, and top-down."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from kiterunner.data.visualnav import VisualNavDataset
from kiterunner.errors import ConfigError, DatasetError
from kiterunner.geo import to_robot_frame, to_world_frame
from kiterunner.local_planner.data import gps_track
from kiterunner.local_planner.model import LocalPlanner
from kiterunner.outputs import save_png

# The robot's camera in kiterunner's simulator (kiterunner.world.robot defaults).
CAMERA_HEIGHT_M = 0.55
CAMERA_PITCH_DEG = -6.0
CAMERA_VFOV_DEG = 70.0
COLOURS = [(230, 25, 75), (60, 180, 75), (255, 225, 25), (0, 130, 200), (245, 130, 48), (145, 30, 180),
           (70, 240, 240), (240, 50, 230)]


def project_ground_points(points: np.ndarray, image_size: int, height_m: float = CAMERA_HEIGHT_M,
                          pitch_deg: float = CAMERA_PITCH_DEG, vfov_deg: float = CAMERA_VFOV_DEG) -> np.ndarray:
    """Ground points [N, 2] in the robot frame (x forward, y left) -> pixel (u, v) [N, 2] of a square pinhole
    image; points behind or too close to the camera are NaN."""
    p = np.asarray(points, float).reshape(-1, 2)
    rel = np.stack([p[:, 0], p[:, 1], np.full(len(p), -height_m)], axis=1)
    th = math.radians(pitch_deg)
    forward = np.array([math.cos(th), 0.0, math.sin(th)])
    up = np.array([-math.sin(th), 0.0, math.cos(th)])
    right = np.array([0.0, -1.0, 0.0])
    depth = rel @ forward
    f = (image_size / 2) / math.tan(math.radians(vfov_deg) / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.stack([image_size / 2 + f * (rel @ right) / depth, image_size / 2 - f * (rel @ up) / depth], axis=1)
    uv[depth < 0.05] = np.nan
    return uv


def _polyline(draw: ImageDraw.ImageDraw, pts: np.ndarray, colour, width: int) -> None:
    pts = [tuple(map(float, q)) for q in pts if np.isfinite(q).all()]
    if len(pts) > 1:
        draw.line(pts, fill=colour, width=width, joint="curve")
    for q in pts:
        draw.ellipse([q[0] - width, q[1] - width, q[0] + width, q[1] + width], fill=colour)


def draw_first_person(image: np.ndarray, candidates: np.ndarray, expert: np.ndarray | None, scale: int = 4
                      ) -> Image.Image:
    size = image.shape[0]
    big = Image.fromarray(image).resize((image.shape[1] * scale, size * scale), Image.BILINEAR)
    d = ImageDraw.Draw(big)
    start = np.zeros((1, 2))
    if expert is not None:
        _polyline(d, project_ground_points(np.vstack([start, expert]), size) * scale, (255, 255, 255), 3)
    for i, c in enumerate(candidates):
        _polyline(d, project_ground_points(np.vstack([start, c]), size) * scale, COLOURS[i % len(COLOURS)], 2)
    return big


def draw_top_down(background: np.ndarray | None, resolution_m: float, candidates: np.ndarray,
                  expert: np.ndarray | None, goal: np.ndarray | None, view_m: float = 12.0, px: int = 384
                  ) -> Image.Image:
    """Robot-frame top-down view (forward up), `view_m` across, on the orthophoto patch if one is given
    (already rotated into the robot frame)."""
    img = Image.fromarray(background).resize((px, px), Image.BILINEAR) if background is not None else \
        Image.new("RGB", (px, px), (40, 40, 40))
    d = ImageDraw.Draw(img)
    s = px / view_m

    def to_px(p: np.ndarray) -> np.ndarray:
        p = np.asarray(p, float).reshape(-1, 2)
        return np.stack([px / 2 - p[:, 1] * s, px * 0.75 - p[:, 0] * s], axis=1)

    start = np.zeros((1, 2))
    if expert is not None:
        _polyline(d, to_px(np.vstack([start, expert])), (255, 255, 255), 3)
    for i, c in enumerate(candidates):
        _polyline(d, to_px(np.vstack([start, c])), COLOURS[i % len(COLOURS)], 2)
    if goal is not None:
        (gx, gy), = to_px(goal)
        d.rectangle([gx - 6, gy - 6, gx + 6, gy + 6], outline=(255, 0, 255), width=3)
    cx, cy = px / 2, px * 0.75
    d.polygon([(cx, cy - 10), (cx - 7, cy + 7), (cx + 7, cy + 7)], fill=(255, 230, 0), outline=(0, 0, 0))
    return img


def _ortho_patch(root: Path, extras: dict, pose: np.ndarray, yaw: float, view_m: float, px: int
                 ) -> tuple[np.ndarray | None, float]:
    """The orthophoto around the robot, resampled into the robot-frame view of draw_top_down."""
    rel = extras.get("map")
    if not rel or not (root / rel).is_file():
        return None, 0.0
    from kiterunner.geo import GeoFrame, read_geotiff

    raster = read_geotiff(root / rel)
    frame = GeoFrame.from_dict(extras["geo_frame"])
    img = raster.image()
    res = frame.width_m / img.shape[1]
    s = view_m / px
    cols, rows = np.meshgrid(np.arange(px), np.arange(px))
    robot = np.stack([(px * 0.75 - rows) * s, (px / 2 - cols) * s], axis=-1)
    world = to_world_frame(robot, pose, yaw)
    c = np.clip((world[..., 0] / res).astype(int), 0, img.shape[1] - 1)
    r = np.clip(((frame.height_m - world[..., 1]) / res).astype(int), 0, img.shape[0] - 1)
    return img[r, c], res


def visualise_sample(model: LocalPlanner, data_dir: str | Path, trajectory: str, frame: int, goal_steps: int,
                     out: str | Path, *, sampler: str = "ddpm", steps: int | None = None, seed: int = 0,
                     explore: bool = False, num_candidates: int = 8) -> Path:
    """Plan at `frame` of `trajectory` towards the frame `goal_steps` ahead and write a PNG: the context, the
    subgoal, the candidates over the first-person image and top-down (expert future in white)."""
    if not isinstance(goal_steps, int) or goal_steps < 1:
        raise ConfigError(f"--goal-steps must be a positive number of frames, got {goal_steps!r}")
    root = Path(data_dir)
    ds = VisualNavDataset(root, on_error="skip")
    if trajectory not in ds.names:
        raise DatasetError(f"no usable trajectory {trajectory!r} in {root}")
    r = ds[trajectory]
    cfg = model.config
    reach = cfg.horizon * cfg.waypoint_stride
    if not 0 <= frame < r.num_frames:
        raise ConfigError(f"frame {frame} is outside trajectory {trajectory!r} (0..{r.num_frames - 1})")
    goal_t = min(frame + goal_steps, r.num_frames - 1)
    ctx_t = np.clip(frame + cfg.context_stride * np.arange(-cfg.context_size, 1), 0, None)
    context = r.load_images(ctx_t.tolist())
    gps_xy, compass, valid = gps_track(r.extras or {}, r.num_frames, r.positions, r.yaws)
    rel = to_robot_frame(gps_xy[goal_t], gps_xy[frame], float(compass[frame]))
    loc = (float(rel[0]), float(rel[1]), float(compass[goal_t] - compass[frame])) if valid[frame] and valid[goal_t] \
        else None
    goal_img = None if explore else r.load_image(goal_t)
    cands = model.plan(context, goal_img, loc, num_candidates, sampler, steps, seed)
    pose, yaw = r.positions[frame], float(r.yaws[frame])
    expert = None
    if frame + reach < r.num_frames:
        expert = to_robot_frame(r.positions[frame + cfg.waypoint_stride * np.arange(1, cfg.horizon + 1)], pose, yaw)
    goal_true = to_robot_frame(r.positions[goal_t], pose, yaw)

    fpv = draw_first_person(context[-1], cands, expert)
    view_m, px = 12.0, fpv.height
    patch, _ = _ortho_patch(root, r.extras or {}, pose, yaw, view_m, px)
    top = draw_top_down(patch, 0.0, cands, expert, None if explore else goal_true, view_m, px)
    thumb = fpv.height // 4
    strip = [Image.fromarray(im).resize((thumb, thumb)) for im in context]
    if goal_img is not None:
        strip.append(Image.fromarray(goal_img).resize((thumb, thumb)))
    canvas = Image.new("RGB", (fpv.width + top.width + 10, fpv.height + thumb + 30), (255, 255, 255))
    canvas.paste(fpv, (0, 0))
    canvas.paste(top, (fpv.width + 10, 0))
    for i, t in enumerate(strip):
        canvas.paste(t, (i * (thumb + 4), fpv.height + 24))
    d = ImageDraw.Draw(canvas)
    mode = "explore (goal masked)" if explore else f"subgoal {goal_steps} frames ahead (magenta)"
    d.text((4, fpv.height + 6), f"{trajectory} frame {frame}: context, subgoal | {sampler} | {mode} | "
                                f"expert in white", fill=(0, 0, 0))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_png(out, canvas)
