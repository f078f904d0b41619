"""Figures of the navigation evaluation: box plots of IC, PE and ET per method and park kind, and driven paths drawn
on a park's orthophoto. Drawn with matplotlib's Agg canvas directly (no pyplot, so no global backend state) and
written through kiterunner.outputs.save_png."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib import patheffects
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from kiterunner.errors import ConfigError
from kiterunner.evaluation.tables import METRICS, display_name, kind_name
from kiterunner.outputs import save_png

DPI = 150
MAX_BACKGROUND_PX = 1200
_OUTLINE = [patheffects.withStroke(linewidth=2.5, foreground="black")]


def _save(fig: Figure, out_png: str | Path) -> Path:
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return save_png(out_png, np.asarray(canvas.buffer_rgba())[..., :3].copy())


def box_plots(records: Sequence[dict], out_png: str | Path, methods_order: Sequence[str]) -> Path:
    """One figure: a row per park kind, columns IC / PE / ET, a box per method (in methods_order; methods without
    trials in a kind are left out of its row). Crashed trials count with their recorded values, PE where not null."""
    kinds = sorted({r["kind"] for r in records})
    if not kinds:
        raise ConfigError("box_plots needs at least one trial record")
    fig = Figure(figsize=(4.2 * len(METRICS), 3.3 * len(kinds)), dpi=DPI, layout="constrained")
    axes = fig.subplots(len(kinds), len(METRICS), squeeze=False)
    for row, kind in enumerate(kinds):
        for col, (field, label, unit, _) in enumerate(METRICS.values()):
            ax = axes[row, col]
            data, names = [], []
            for m in methods_order:
                values = [r[field] for r in records if r["kind"] == kind and r["method"] == m
                          and r[field] is not None]
                if values:
                    data.append(values)
                    names.append(display_name(m))
            if data:
                ax.boxplot(data, tick_labels=names, widths=0.6, medianprops={"color": "tab:red"})
                ax.tick_params(axis="x", labelrotation=30, labelsize=9)
            ax.set_title(f"{kind_name(kind)}: {label}", fontsize=11)
            ax.set_ylabel(f"{label} ({unit})" if unit else label)
            ax.grid(axis="y", alpha=0.3)
    return _save(fig, out_png)


def _background(rgb: np.ndarray) -> np.ndarray:
    """The orthophoto shrunk (area averaging) so that its larger side is at most MAX_BACKGROUND_PX."""
    img = np.asarray(rgb)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8 or min(img.shape[:2]) < 1:
        raise ConfigError(f"background_rgb must be an HxWx3 uint8 array, got {img.dtype} {img.shape}")
    h, w = img.shape[:2]
    scale = MAX_BACKGROUND_PX / max(h, w)
    if scale >= 1.0:
        return img
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    return np.asarray(Image.fromarray(img).resize(size, Image.BOX))


def paths_on_map(background_rgb: np.ndarray, extent_m: float, out_png: str | Path, *,
                 reference: np.ndarray | None = None, paths: dict[str, list[np.ndarray]],
                 landmarks: Sequence[tuple[float, float, str]] = (),
                 interventions: Sequence[tuple[float, float]] = (), start: Sequence[float] | None = None) -> Path:
    """The orthophoto (covering park-local [0, extent_m]^2, north up, row 0 = north) with the reference route dashed
    white, each method's driven paths ([N, 2], park-local metres) in its own colour, landmarks as numbered stars
    (number = position in the list, then the label), intervention points as red crosses and the start as a green
    dot."""
    if isinstance(extent_m, bool) or not isinstance(extent_m, (int, float)) or not 0 < extent_m < float("inf"):
        raise ConfigError(f"extent_m must be a positive number, got {extent_m!r}")
    fig = Figure(figsize=(8, 8), dpi=DPI, layout="constrained")
    ax = fig.add_subplot()
    ax.imshow(_background(background_rgb), extent=(0, extent_m, 0, extent_m), origin="upper",
              interpolation="bilinear")
    if reference is not None and len(reference) > 1:
        ref = np.asarray(reference, float)
        ax.plot(ref[:, 0], ref[:, 1], "--", color="white", lw=2, label="reference route",
                path_effects=[patheffects.withStroke(linewidth=3.5, foreground="black")])
    colours = [f"C{i}" for i in range(10)]
    for i, (method, method_paths) in enumerate(paths.items()):
        label = display_name(method)
        for p in method_paths:
            p = np.asarray(p, float).reshape(-1, 2)
            if len(p):
                ax.plot(p[:, 0], p[:, 1], color=colours[i % len(colours)], lw=1.6, alpha=0.9, label=label)
                label = None  # one legend entry per method
    for n, (x, y, name) in enumerate(landmarks, start=1):
        ax.plot(x, y, marker="*", ms=16, color="gold", mec="black", mew=1.0, ls="none")
        ax.annotate(f"{n} {name}".strip(), (x, y), xytext=(7, 5), textcoords="offset points", color="white",
                    fontsize=9, path_effects=_OUTLINE)
    if len(interventions):
        pts = np.asarray(interventions, float).reshape(-1, 2)
        ax.plot(pts[:, 0], pts[:, 1], "x", color="red", ms=9, mew=2.2, ls="none", label="intervention")
    if start is not None:
        ax.plot(start[0], start[1], "o", color="lime", mec="black", ms=10, ls="none", label="start")
    ax.set_xlim(0, extent_m)
    ax.set_ylim(0, extent_m)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize=9, framealpha=0.8)
    return _save(fig, out_png)
