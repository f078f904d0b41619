"""Evaluation of the Vision-Language Processor's matching and routing on simulated parks (uses ground truth).

For each park: build the exploration graph (kiterunner.data.exploration), then
- retrieval: every landmark is queried by its catalogue description ("large blue solar panel") and, separately,
  by a synonym phrasing ("large blue solar array"); success when the top-1 node of S lies within `radius_m` of the
  landmark's true position;
- routes: instructions made of 3-5 of the park's landmarks in a random order, from a random start node; success
  when the route P* passes, in that order, a node within `radius_m` of each landmark.
Node positions are the graph's (GPS-derived) positions, as the robot knows them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kiterunner.data.exploration import ExplorationConfig, explore_park
from kiterunner.graph.graph import TopologicalGraph
from kiterunner.graph.route import RouteConfig, plan_route
from kiterunner.graph.similarity import similarity_matrix
from kiterunner.language.matching import ImageTextMatcher
from kiterunner.world import ParkConfig, generate_park
from kiterunner.catalogue import landmark_types


@dataclass
class ParkResult:
    park: str
    nodes: int
    retrieval: dict[str, list[bool]] = field(default_factory=dict)  # query style -> success per landmark
    routes: list[bool] = field(default_factory=list)
    matched_routes: list[bool] = field(default_factory=list)
    plan_ms: list[float] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)


def synonym_phrase(o, rng: np.random.Generator) -> str:
    """The landmark named by one of its catalogue synonyms, with its attributes."""
    t = landmark_types()[o.type]
    name = str(rng.choice(t.synonyms))
    words = [o.size] if o.size else []
    if o.colour and o.colour not in name.split():
        words.append(o.colour)
    return " ".join(words + [name])


def visits_in_order(path_xy: np.ndarray, targets: np.ndarray, radius_m: float) -> bool:
    """Whether the path comes within radius_m of each target, in the targets' order."""
    k = 0
    for tx, ty in targets:
        near = np.flatnonzero(np.hypot(path_xy[k:, 0] - tx, path_xy[k:, 1] - ty) <= radius_m)
        if len(near) == 0:
            return False
        k += int(near[0])
    return True


def evaluate_park(kind: str, seed: int, matcher: ImageTextMatcher, graph_dir: Path, *, size_m: float = 200.0,
                  routes: int = 20, radius_m: float = 10.0, route_config: RouteConfig | None = None,
                  exploration: ExplorationConfig | None = None, progress: bool = True) -> ParkResult:
    park_cfg = ParkConfig(kind=kind, seed=seed, size_m=size_m)
    folder = graph_dir / f"{kind}_s{seed:04d}"
    if (folder / "graph.json").exists():
        graph = TopologicalGraph.load(folder)
    else:
        graph = explore_park(park_cfg, folder, exploration, progress=progress)
    park = generate_park(park_cfg)
    frame = park.frame
    lms = park.landmarks
    truth = np.stack(frame.local_to_utm(np.array([o.x for o in lms]), np.array([o.y for o in lms])), axis=1)
    pos = graph.positions()
    rng = np.random.default_rng([seed, 5])
    queries = {"description": [o.description for o in lms], "synonym": [synonym_phrase(o, rng) for o in lms]}
    res = ParkResult(park=folder.name, nodes=len(graph))
    S_by_style = {}
    for style, texts in queries.items():
        S = similarity_matrix(graph, matcher, texts)
        S_by_style[style] = S
        top = S.argmax(axis=0)
        d = np.hypot(*(pos[top] - truth).T)
        res.retrieval[style] = (d <= radius_m).tolist()
        res.failures += [f"{folder.name}: {style} {texts[j]!r} -> node {top[j]} at {d[j]:.0f} m"
                         for j in range(len(texts)) if d[j] > radius_m]
    adj = graph.adjacency()
    S_desc = S_by_style["description"]
    for _ in range(routes):
        k = int(rng.integers(3, 6))
        order = rng.choice(len(lms), size=min(k, len(lms)), replace=False)
        start = int(rng.integers(len(graph)))
        t0 = time.perf_counter()
        plan = plan_route(adj, S_desc[:, order], start, route_config)
        res.plan_ms.append((time.perf_counter() - t0) * 1000)
        res.routes.append(visits_in_order(pos[plan.path], truth[order], radius_m))
        res.matched_routes.append(bool((np.hypot(*(pos[plan.landmark_nodes] - truth[order]).T) <= radius_m).all()))
    return res


def synthetic_planning_ms(nodes: int = 5000, landmarks: int = 5, repeats: int = 15, seed: int = 0) -> float:
    """Median time of plan_route on a random geometric graph (about 4 edges per node) of `nodes` nodes."""
    from scipy import sparse
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    side = np.sqrt(nodes) * 3.5
    pts = rng.uniform(0, side, (nodes, 2))
    pairs = np.array(sorted(cKDTree(pts).query_pairs(5.5)))
    w = np.linalg.norm(pts[pairs[:, 0]] - pts[pairs[:, 1]], axis=1)
    adj = sparse.csr_matrix((np.r_[w, w], (np.r_[pairs[:, 0], pairs[:, 1]], np.r_[pairs[:, 1], pairs[:, 0]])),
                            shape=(nodes, nodes))
    times = []
    for r in range(repeats):
        S = rng.uniform(-0.2, 0.8, (nodes, landmarks))
        t0 = time.perf_counter()
        plan_route(adj, S, int(rng.integers(nodes)))
        times.append((time.perf_counter() - t0) * 1000)
    return float(np.median(times))
