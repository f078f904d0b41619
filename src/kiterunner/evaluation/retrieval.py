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
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy import sparse

from kiterunner.data.exploration import ExplorationConfig, explore_park
from kiterunner.graph.graph import TopologicalGraph
from kiterunner.graph.route import RouteConfig, matching_scores, plan_route
from kiterunner.navigation.route import route_for_landmarks
from kiterunner.graph.similarity import similarity_matrix
from kiterunner.language.matching import ImageTextMatcher
from kiterunner.world import ParkConfig, generate_park
from kiterunner.catalogue import landmark_types


@dataclass
class ParkCase:
    """What one park's evaluation needs, computed once: the graph, the truth, S per query style, the instructions."""

    park: str
    kind: str
    positions: np.ndarray  # [N, 2] node UTM positions (GPS-derived, as the robot knows them)
    adjacency: sparse.csr_matrix
    truth: np.ndarray  # [L, 2] UTM positions of the park's landmarks
    queries: dict[str, list[str]]  # query style -> one text per landmark
    similarity: dict[str, np.ndarray]  # query style -> S [N, L]
    instructions: list[tuple[np.ndarray, int]]  # (landmark indices in travel order, start node)
    graph: TopologicalGraph | None = None  # the graph itself (routes need only its adjacency)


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


def prepare_park(kind: str, seed: int, matcher: ImageTextMatcher, graph_dir: Path, *, size_m: float = 200.0,
                 routes: int = 20, exploration: ExplorationConfig | None = None, progress: bool = True) -> ParkCase:
    """Explore the park into graph_dir/<kind>_sNNNN (kept for later runs), embed it, and draw the instructions:
    3-5 of the park's landmarks in a random order from a random start node (seeded by the park)."""
    park_cfg = ParkConfig(kind=kind, seed=seed, size_m=size_m)
    folder = Path(graph_dir) / f"{kind}_s{seed:04d}"
    if (folder / "graph.json").exists():
        graph = TopologicalGraph.load(folder)
    else:
        graph = explore_park(park_cfg, folder, exploration, progress=progress)
    park = generate_park(park_cfg)
    lms = park.landmarks
    truth = np.stack(park.frame.local_to_utm(np.array([o.x for o in lms]), np.array([o.y for o in lms])), axis=1)
    rng = np.random.default_rng([seed, 5])
    queries = {"description": [o.description for o in lms], "synonym": [synonym_phrase(o, rng) for o in lms]}
    similarity = {style: similarity_matrix(graph, matcher, texts) for style, texts in queries.items()}
    instructions = []
    for _ in range(routes):
        k = int(rng.integers(3, 6))
        order = rng.choice(len(lms), size=min(k, len(lms)), replace=False)
        instructions.append((order, int(rng.integers(len(graph)))))
    return ParkCase(park=folder.name, kind=kind, graph=graph, positions=graph.positions(), adjacency=graph.adjacency(),
                    truth=truth, queries=queries, similarity=similarity, instructions=instructions)


def score_retrieval(case: ParkCase, radius_m: float = 10.0) -> tuple[dict[str, list[bool]], list[str]]:
    """Per query style, whether each landmark's top-1 node of S lies within radius_m of it; and the misses."""
    results, failures = {}, []
    for style, S in case.similarity.items():
        top = S.argmax(axis=0)
        d = np.hypot(*(case.positions[top] - case.truth).T)
        results[style] = (d <= radius_m).tolist()
        failures += [f"{case.park}: {style} {case.queries[style][j]!r} -> node {top[j]} at {d[j]:.0f} m"
                     for j in range(len(d)) if d[j] > radius_m]
    return results, failures


def score_routes(case: ParkCase, route_config: RouteConfig | None = None,
                 radius_m: float = 10.0) -> tuple[list[bool], list[bool], list[float]]:
    """For each instruction (described by the landmarks' catalogue descriptions): whether P* passes within
    radius_m of every landmark in order; whether every matched node is within radius_m of its landmark; the
    planning time in ms (the matching scores M included)."""
    cfg = route_config or RouteConfig()
    S = case.similarity["description"]
    # M acts on each landmark's column alone, so it is made once for all of them (and timed once).
    t0 = time.perf_counter()
    M = matching_scores(S, cfg, case.adjacency)
    scoring_ms = (time.perf_counter() - t0) * 1000
    on_scores = replace(cfg, scores="cosine", neighbourhood_hops=0)  # plan on M as it is
    ordered, matched, ms = [], [], []
    for order, start in case.instructions:
        t0 = time.perf_counter()
        # The policy's own seam, on the precomputed scores (the no-match check is the calibration's business).
        plan = route_for_landmarks(case.graph, [case.queries["description"][j] for j in order], M[:, order], start,
                                   on_scores, min_match_score=None, adjacency=case.adjacency).plan
        ms.append((time.perf_counter() - t0) * 1000 + scoring_ms)
        ordered.append(visits_in_order(case.positions[plan.path], case.truth[order], radius_m))
        matched.append(bool((np.hypot(*(case.positions[plan.landmark_nodes] - case.truth[order]).T) <= radius_m).all()))
    return ordered, matched, ms


def score_route_retrieval(case: ParkCase, route_config: RouteConfig, radius_m: float = 10.0) -> list[bool]:
    """Whether each landmark's top-1 node of the route's matching scores M lies within radius_m of it."""
    M = matching_scores(case.similarity["description"], route_config, case.adjacency)
    return (np.hypot(*(case.positions[M.argmax(axis=0)] - case.truth).T) <= radius_m).tolist()


def sweep_route_configs(cases: list[ParkCase], configs: list[RouteConfig],
                        radius_m: float = 10.0) -> list[dict]:
    """Route-order success of each configuration on the cases, pooled and per park kind (for tuning: pass
    training parks only)."""
    rows = []
    for cfg in configs:
        by_kind: dict[str, list[bool]] = {}
        for case in cases:
            by_kind.setdefault(case.kind, []).extend(score_routes(case, cfg, radius_m)[0])
        pooled = [x for v in by_kind.values() for x in v]
        rows.append({"hops": cfg.neighbourhood_hops, "peak_weight": cfg.peak_weight, "scores": cfg.scores,
                     "beta": cfg.beta,
                     "temperature": cfg.temperature if cfg.scores == "softmax" else None,
                     "route_order_success": float(np.mean(pooled)),
                     "by_kind": {k: float(np.mean(v)) for k, v in sorted(by_kind.items())}, "routes": len(pooled)})
    return rows


def synthetic_planning_ms(nodes: int = 5000, landmarks: int = 5, route_config: RouteConfig | None = None,
                          repeats: int = 15, seed: int = 0) -> tuple[float, float]:
    """(median, first) time in ms of plan_route (matching scores included) on a random geometric graph (about 8
    edges per node) of `nodes` nodes; the first query also builds the graph's neighbourhood operator."""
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
        plan_route(adj, S, int(rng.integers(nodes)), route_config)
        times.append((time.perf_counter() - t0) * 1000)
    return float(np.median(times)), times[0]


def best_match_scores(kind: str, seed: int, matcher: ImageTextMatcher, graph_dir: Path, *, size_m: float = 200.0,
                      progress: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(best-node S of each landmark the park has, best-node S of each catalogue landmark it lacks, in every colour
    the catalogue gives it): the two distributions that the no-match threshold of the route seam separates."""
    from kiterunner.catalogue import describe

    park_cfg = ParkConfig(kind=kind, seed=seed, size_m=size_m)
    folder = Path(graph_dir) / f"{kind}_s{seed:04d}"
    graph = TopologicalGraph.load(folder) if (folder / "graph.json").exists() else explore_park(
        park_cfg, folder, progress=progress)
    park = generate_park(park_cfg)
    have = {o.type for o in park.landmarks}
    present = [o.description for o in park.landmarks]
    absent = [describe(t.type, c, "") for t in landmark_types().values() if t.type not in have for c in t.colours]
    best = similarity_matrix(graph, matcher, present + absent).max(axis=0)
    return best[:len(present)], best[len(present):]
