"""Drawing a graph, and a route over it, on the area's orthophoto GeoTIFF."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw

from kiterunner.geo import read_geotiff
from kiterunner.graph.graph import GraphError, TopologicalGraph
from kiterunner.outputs import save_png


def orthophoto_path(graph: TopologicalGraph, ortho: str | Path | None = None) -> Path:
    """The orthophoto to draw on: the one given, else the one recorded in the graph's meta."""
    if ortho is not None:
        return Path(ortho)
    recorded = graph.meta.get("orthophoto")
    if not recorded:
        raise GraphError("the graph records no orthophoto; pass --ortho ORTHO.tif")
    p = Path(recorded)
    return p if p.is_absolute() else graph.folder / p


def draw_graph(graph: TopologicalGraph, ortho: str | Path, png: str | Path, *, route: Sequence[int] | None = None,
               landmark_nodes: Sequence[int] = (), labels: Sequence[str] = (), max_side_px: int = 1600) -> Path:
    """The graph's edges and nodes over the orthophoto; a route in red with its landmark nodes numbered."""
    raster = read_geotiff(ortho, bands=(3, 4))
    epsg = raster.crs.to_epsg()
    if epsg != graph.crs_epsg:
        raise GraphError(f"orthophoto {ortho} is in EPSG:{epsg} but the graph is in EPSG:{graph.crs_epsg}")
    img = Image.fromarray(np.ascontiguousarray(raster.image()[..., :3]).astype(np.uint8))
    scale = min(1.0, max_side_px / max(img.size))
    if scale < 1.0:
        img = img.resize((round(img.width * scale), round(img.height * scale)), Image.BILINEAR)
    pos = graph.positions()
    col, row = raster.utm_to_pixel(pos[:, 0], pos[:, 1]) if len(pos) else (np.zeros(0), np.zeros(0))
    px = np.stack([col, row], axis=1) * scale
    d = ImageDraw.Draw(img)
    for u, v, data in graph.nx.edges(data=True):
        colour = (255, 255, 255) if data["kind"] == "traversal" else (150, 200, 255)
        d.line([tuple(px[u]), tuple(px[v])], fill=colour, width=1)
    r = 1.5
    for x, y in px:
        d.ellipse([x - r, y - r, x + r, y + r], fill=(255, 220, 0))
    if route:
        d.line([tuple(px[v]) for v in route], fill=(255, 30, 30), width=4, joint="curve")
        sx, sy = px[route[0]]
        d.rectangle([sx - 6, sy - 6, sx + 6, sy + 6], fill=(0, 200, 0), outline=(0, 0, 0))
    for k, v in enumerate(landmark_nodes):
        x, y = px[v]
        d.ellipse([x - 7, y - 7, x + 7, y + 7], fill=(255, 30, 30), outline=(0, 0, 0))
        text = f"{k + 1}" + (f" {labels[k]}" if k < len(labels) else "")
        d.text((x + 9, y - 8), text, fill=(255, 255, 255), stroke_width=2, stroke_fill=(0, 0, 0))
    return save_png(png, img)
