"""The topological graph of a traversal: nodes with a UTM position, a GPS fix, a heading and first-person images;
edges from traversal order and spatial proximity, weighted by distance in metres.

On disk (no pickle), a graph folder holds:
  graph.json    {"format": "kiterunner-topological-graph", "version": 1, "crs": "EPSG:<utm zone>",
                 "nodes": [{"id", "utm": [e, n], "gps": [lat, lon] | null, "yaw", "images": [relative paths]}],
                 "edges": [{"u", "v", "length_m", "kind": "traversal" | "proximity"}],
                 "meta": {...free-form: source, builder config, "orthophoto": path of the area's GeoTIFF}}
  images/       the node images as JPEG (<node>_<k>.jpg)
  embeddings/   per matcher, the image embeddings (<matcher id>.npz), made on first use
Node ids are 0..N-1 in order.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import networkx as nx
import numpy as np
from PIL import Image
from scipy import sparse

from kiterunner.errors import KiterunnerError
from kiterunner.outputs import atomic_write_bytes

FORMAT = "kiterunner-topological-graph"
VERSION = 1
EDGE_KINDS = ("traversal", "proximity")


class GraphError(KiterunnerError):
    """A graph folder is missing, malformed, or inconsistent with what it is used with."""


@dataclass
class Node:
    utm: tuple[float, float]
    gps: tuple[float, float] | None
    yaw: float
    images: list[str] = field(default_factory=list)


class TopologicalGraph:
    """A networkx.Graph with node positions in one UTM CRS and images stored in a graph folder."""

    def __init__(self, crs_epsg: int, folder: str | Path | None = None, meta: dict | None = None) -> None:
        self.crs_epsg = int(crs_epsg)
        self.folder = Path(folder) if folder is not None else None
        self.meta: dict = dict(meta or {})
        self.nx = nx.Graph()

    # --- construction --------------------------------------------------------------------------------------

    def __len__(self) -> int:
        return self.nx.number_of_nodes()

    def add_node(self, utm: tuple[float, float], gps: tuple[float, float] | None, yaw: float,
                 images: Sequence[str] = ()) -> int:
        i = len(self)
        self.nx.add_node(i, data=Node((float(utm[0]), float(utm[1])),
                                      None if gps is None else (float(gps[0]), float(gps[1])), float(yaw), list(images)))
        return i

    def node(self, i: int) -> Node:
        return self.nx.nodes[i]["data"]

    def add_edge(self, u: int, v: int, kind: str, length_m: float | None = None) -> None:
        if kind not in EDGE_KINDS:
            raise GraphError(f"edge kind must be one of {EDGE_KINDS}, got {kind!r}")
        if u == v:
            return
        if length_m is None:
            length_m = float(np.hypot(*np.subtract(self.node(u).utm, self.node(v).utm)))
        if self.nx.has_edge(u, v) and self.nx.edges[u, v]["kind"] == "traversal":
            return  # a driven connection stays marked as such
        # A tiny floor keeps zero-length edges (merged positions) visible to sparse shortest-path code.
        self.nx.add_edge(u, v, length_m=max(float(length_m), 1e-3), kind=kind)

    def add_image(self, i: int, image: np.ndarray, quality: int = 90) -> str:
        """Store a node image in the graph folder as JPEG; returns its relative path."""
        if self.folder is None:
            raise GraphError("this graph has no folder to store images in")
        node = self.node(i)
        rel = f"images/{i:06d}_{len(node.images)}.jpg"
        (self.folder / "images").mkdir(parents=True, exist_ok=True)
        buf = io.BytesIO()
        Image.fromarray(np.asarray(image, np.uint8)).save(buf, format="JPEG", quality=quality)
        atomic_write_bytes(self.folder / rel, buf.getvalue())
        node.images.append(rel)
        return rel

    # --- queries -------------------------------------------------------------------------------------------

    def positions(self) -> np.ndarray:
        """UTM (easting, northing) of every node, [N, 2]."""
        if len(self) == 0:
            return np.zeros((0, 2))
        return np.array([self.node(i).utm for i in range(len(self))], dtype=float)

    def image_paths(self) -> list[tuple[int, Path]]:
        """(node, absolute path) of every node image, in node order."""
        if self.folder is None:
            raise GraphError("this graph has no folder, so no images")
        return [(i, self.folder / rel) for i in range(len(self)) for rel in self.node(i).images]

    def image_headings(self, i: int) -> list[float]:
        """The compass heading (radians, counter-clockwise from east on the map grid) each image of node i looks
        along. A simulated exploration takes its views at fixed headings 2 pi k / views; a graph built from drives
        keeps frames of the drive, which look along the node's travel direction."""
        node = self.node(i)
        source = self.meta.get("source") or {}
        if source.get("kind") == "simulated-exploration":
            views = int((source.get("exploration") or {}).get("views", len(node.images)) or 1)
            return [2.0 * math.pi * (k % views) / views for k in range(len(node.images))]
        return [node.yaw] * len(node.images)

    def load_images(self, i: int) -> list[np.ndarray]:
        return [read_node_image(self.folder / rel) for rel in self.node(i).images]

    def adjacency(self) -> sparse.csr_matrix:
        """Symmetric [N, N] matrix of edge lengths in metres."""
        n = len(self)
        if self.nx.number_of_edges() == 0:
            return sparse.csr_matrix((n, n))
        u, v, w = zip(*((a, b, d["length_m"]) for a, b, d in self.nx.edges(data=True)))
        rows = np.concatenate([u, v])
        cols = np.concatenate([v, u])
        return sparse.csr_matrix((np.concatenate([w, w]), (rows, cols)), shape=(n, n))

    def path_length(self, path: Sequence[int]) -> float:
        return float(sum(self.nx.edges[a, b]["length_m"] for a, b in zip(path[:-1], path[1:])))

    def nearest_node(self, e: float, n: float) -> int:
        if len(self) == 0:
            raise GraphError("the graph has no nodes")
        return int(np.argmin(np.hypot(*(self.positions() - [e, n]).T)))

    # --- save / load ---------------------------------------------------------------------------------------

    def to_json(self) -> dict:
        nodes = [{"id": i, "utm": [round(d.utm[0], 3), round(d.utm[1], 3)],
                  "gps": None if d.gps is None else [round(d.gps[0], 8), round(d.gps[1], 8)],
                  "yaw": round(d.yaw, 4), "images": d.images}
                 for i, d in ((i, self.node(i)) for i in range(len(self)))]
        edges = [{"u": int(a), "v": int(b), "length_m": round(d["length_m"], 3), "kind": d["kind"]}
                 for a, b, d in sorted(self.nx.edges(data=True))]
        return {"format": FORMAT, "version": VERSION, "crs": f"EPSG:{self.crs_epsg}", "nodes": nodes, "edges": edges,
                "meta": self.meta}

    def save(self, folder: str | Path | None = None) -> Path:
        """Write graph.json into `folder` (default: the graph's own folder, where its images are)."""
        folder = Path(folder) if folder is not None else self.folder
        if folder is None:
            raise GraphError("no folder to save the graph in")
        if self.folder is not None and folder.resolve() != self.folder.resolve():
            # Saving elsewhere copies the images along, so the folder is self-contained.
            (folder / "images").mkdir(parents=True, exist_ok=True)
            for _, p in self.image_paths():
                atomic_write_bytes(folder / "images" / p.name, p.read_bytes())
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(folder / "graph.json", json.dumps(self.to_json()).encode())
        self.folder = folder
        return folder / "graph.json"

    @classmethod
    def load(cls, folder: str | Path) -> TopologicalGraph:
        folder = Path(folder)
        path = folder / "graph.json"
        if not path.is_file():
            raise GraphError(f"{folder} is not a graph folder (no graph.json); build one with `kiterunner graph build`")
        try:
            raw = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise GraphError(f"{path} is not valid JSON: {exc}") from None
        if not isinstance(raw, dict) or raw.get("format") != FORMAT:
            raise GraphError(f"{path} is not a kiterunner topological graph")
        if raw.get("version") != VERSION:
            raise GraphError(f"{path} has graph format version {raw.get('version')}; this kiterunner reads {VERSION}")
        try:
            crs = str(raw["crs"])
            if not crs.startswith("EPSG:"):
                raise ValueError(f"crs must be 'EPSG:<code>', got {crs!r}")
            g = cls(int(crs[5:]), folder, raw.get("meta") or {})
            for k, nd in enumerate(raw["nodes"]):
                if int(nd["id"]) != k:
                    raise ValueError(f"node ids must be 0..N-1 in order; entry {k} has id {nd['id']}")
                gps = nd.get("gps")
                g.add_node(_point(nd["utm"], f"node {k} utm"), None if gps is None else _point(gps, f"node {k} gps"),
                           _finite(nd["yaw"], f"node {k} yaw"), [_image_path(folder, p, k) for p in nd["images"]])
            n = len(g)
            for ed in raw["edges"]:
                u, v = int(ed["u"]), int(ed["v"])
                if not (0 <= u < n and 0 <= v < n):
                    raise ValueError(f"edge ({u}, {v}) names a node outside 0..{n - 1}")
                length = float(ed["length_m"])
                if not (math.isfinite(length) and length >= 0):
                    raise ValueError(f"edge ({u}, {v}) has length {length}")
                g.add_edge(u, v, str(ed["kind"]), length)
        except (KeyError, TypeError, ValueError) as exc:
            raise GraphError(f"{path} is malformed: {exc}") from None
        return g


def read_node_image(path: Path) -> np.ndarray:
    """A node image as RGB uint8 [H, W, 3]; GraphError naming the file when it is missing or unreadable."""
    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"))
    except FileNotFoundError:
        raise GraphError(f"node image {path} is missing; the graph folder is incomplete (rebuild it with "
                         "`kiterunner graph build`)") from None
    except (OSError, ValueError, Image.DecompressionBombError) as exc:
        raise GraphError(f"node image {path} is unreadable ({exc})") from None


def _finite(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def _point(value: object, what: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ValueError(f"{what} must be 2 numbers, got {value!r}")
    return _finite(value[0], what), _finite(value[1], what)


def _image_path(folder: Path, rel: object, node: int) -> str:
    """A node image path as stored: relative, and inside the graph folder (a planted graph.json must not make us
    read files elsewhere)."""
    if not isinstance(rel, str) or not rel:
        raise ValueError(f"node {node} has an image path that is not a non-empty string: {rel!r}")
    root = folder.resolve()
    if Path(rel).is_absolute() or not (root / rel).resolve().is_relative_to(root):
        raise ValueError(f"node {node} image path {rel!r} points outside the graph folder")
    return rel
