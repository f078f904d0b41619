"""Drive pictures from synthetic steps: a short drive of 96x96 frames over a 64x64 orthophoto."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from kiterunner.errors import ConfigError
from kiterunner.evaluation.drive_viz import (BANNER, BANNER_PX, CHOSEN, MAX_GIF_FRAMES, STRIP_PX, DriveFrame,
                                             candidates_sheet, drive_gif, gif_indices)

EXTENT_M = 40.0
SIDE = 96


def candidates() -> np.ndarray:
    """Five fans of robot-frame waypoints ahead, from hard left to hard right."""
    s = np.linspace(0.5, 4.0, 6)
    return np.stack([np.stack([s, a * s], axis=1) for a in np.linspace(-0.6, 0.6, 5)])


def drive(n: int = 20, intervention_at: int | None = None, plan_every: int = 3) -> list[DriveFrame]:
    rows = np.linspace(0, 255, 96, dtype=np.uint8)
    frames = []
    for t in range(n):
        rgb = np.zeros((96, 96, 3), np.uint8)
        rgb[:48] = (150, 190, 230)  # sky
        rgb[48:, :, 1] = rows[48:, None]  # grass getting brighter towards the robot
        rgb[48:, :, 0] = (7 * t) % 80
        planned = t % plan_every == 0
        frames.append(DriveFrame(rgb, (5.0 + t, 5.0 + 0.5 * t, 0.4), candidates() if planned else None,
                                 2 if planned else None, "collision" if t == intervention_at else None,
                                 f"leg {t // 10}"))
    return frames


def ortho() -> np.ndarray:
    img = np.zeros((64, 64, 3), np.uint8)
    img[..., 1] = 120
    img[20:30, :, :] = 90  # a road
    return img


def gif_frames(path) -> list[np.ndarray]:
    with Image.open(path) as g:
        out = []
        for k in range(g.n_frames):
            g.seek(k)
            out.append(np.asarray(g.convert("RGB")))
    return out


def has_colour(pixels: np.ndarray, colour, tol: int = 12) -> bool:
    """Whether a pixel is near `colour` (the GIF's shared palette maps colours to close entries)."""
    return bool((np.abs(pixels.astype(int) - colour) <= tol).all(axis=-1).any())


def test_gif_frame_count_size_and_candidates(tmp_path):
    frames = drive(20)
    path = drive_gif(frames, ortho(), EXTENT_M, tmp_path / "drive.gif", route=np.array([[2.0, 2.0], [30.0, 20.0]]),
                     landmarks=[(30.0, 20.0, "fountain")], every=3, side=SIDE)
    shown = gif_indices(20, 3)
    assert shown == [0, 3, 6, 9, 12, 15, 18, 19]
    pics = gif_frames(path)
    assert len(pics) == len(shown)
    assert pics[0].shape == (SIDE + STRIP_PX, 2 * SIDE, 3)
    camera = [p[:SIDE, :SIDE] for p in pics]
    assert has_colour(camera[0], CHOSEN)  # step 0 planned: the chosen candidate is drawn in green
    assert not has_colour(camera[-1], CHOSEN)  # step 19 has no plan
    assert not any(has_colour(p[:BANNER_PX], BANNER) for p in pics)  # no intervention, no banner


def test_long_drive_is_subsampled():
    for n in (1, 2, 299, 900, 901, 5000):
        idx = gif_indices(n, 3)
        assert len(idx) <= MAX_GIF_FRAMES and idx[0] == 0 and idx[-1] == n - 1
        assert len(set(np.diff(idx[:-1]))) <= 1  # one stride, but for the last step
    assert len(gif_indices(600, 3)) == 201  # 0, 3, ..., 597 and 599


def test_intervention_banner(tmp_path):
    plain = gif_frames(drive_gif(drive(24), ortho(), EXTENT_M, tmp_path / "a.gif", every=3, side=SIDE))
    marked = gif_frames(drive_gif(drive(24, intervention_at=6), ortho(), EXTENT_M, tmp_path / "b.gif", every=3,
                                  side=SIDE))
    shown = gif_indices(24, 3)
    for k, step in enumerate(shown):
        banner = has_colour(marked[k][:BANNER_PX], BANNER)
        assert banner == (6 <= step < 16), step  # the step itself and the next second (10 steps of 0.1 s)
        diff = np.abs(plain[k].astype(int) - marked[k]).max(axis=-1)
        if step < 6:
            assert (diff > 60).sum() == 0  # the same picture, up to the palette (text edges shift a little)
        else:
            assert (diff > 60).sum() > 20  # the banner, or the intervention's cross on the map
    assert not has_colour(plain[shown.index(6)][:BANNER_PX], BANNER)


def test_banner_shown_even_when_the_stride_skips_the_step(tmp_path):
    pics = gif_frames(drive_gif(drive(40, intervention_at=5), ortho(), EXTENT_M, tmp_path / "c.gif", every=20,
                                side=SIDE))
    assert [has_colour(p[:BANNER_PX], BANNER) for p in pics] == [False, True, False]  # steps 0, 20, 39


def test_candidates_sheet(tmp_path):
    path = candidates_sheet(drive(20), tmp_path / "sheet.png", count=4)
    with Image.open(path) as im:
        sheet = np.asarray(im.convert("RGB"))
    tile = 96 * 4 + STRIP_PX
    assert sheet.shape == (4 * tile + 3 * 6, 96 * 4, 3)
    for k in range(4):
        assert has_colour(sheet[k * (tile + 6) + STRIP_PX:k * (tile + 6) + tile], CHOSEN)


def test_refusals(tmp_path):
    rgb = np.zeros((96, 96, 3), np.uint8)
    with pytest.raises(ConfigError, match="chosen"):
        DriveFrame(rgb, (0.0, 0.0, 0.0), candidates(), 5)
    with pytest.raises(ConfigError, match="candidates"):
        DriveFrame(rgb, (0.0, 0.0, 0.0), np.zeros((3, 2)))
    with pytest.raises(ConfigError, match="rgb"):
        DriveFrame(np.zeros((96, 64, 3), np.uint8), (0.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match="pose"):
        DriveFrame(rgb, (0.0, float("nan"), 0.0))
    with pytest.raises(ConfigError, match="at least one frame"):
        drive_gif([], ortho(), EXTENT_M, tmp_path / "x.gif")
    with pytest.raises(ConfigError, match="every"):
        drive_gif(drive(3), ortho(), EXTENT_M, tmp_path / "x.gif", every=0)
    with pytest.raises(ConfigError, match="with candidates"):
        candidates_sheet([DriveFrame(rgb, (0.0, 0.0, 0.0))], tmp_path / "x.png")
    assert not list(tmp_path.iterdir())
