"""The one seam from an instruction to a route over the topological graph: instruction -> ordered landmarks
(language) -> image-landmark similarity S (matcher) -> the route that visits them in order (graph). The policy,
`kiterunner route`, the demo and the retrieval benchmark all go through here.

A landmark that matches nothing in the graph well is not silently routed through random nodes: when the best
node's similarity for it is below `min_match_score`, `plan_instruction_route` raises `UnmatchedLandmarkError`
naming it (the score of the best node is in the message).

The landmarks the instruction says to avoid are matched too, and the nodes that look like them cost extra metres
to pass through (graph.route.avoidance_penalty, from the same calibrated threshold), so the route goes around them
where the graph allows. The route ends at the node of the instruction's last landmark: where the robot stops.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np
from scipy import sparse

from kiterunner.errors import KiterunnerError
from kiterunner.graph.graph import TopologicalGraph
from kiterunner.graph.route import RouteConfig, RoutePlan, avoidance_penalty, matching_scores, plan_route
from kiterunner.graph.similarity import similarity_matrix
from kiterunner.language.extractor import LandmarkExtractor
from kiterunner.language.matching import ImageTextMatcher

# Below this cosine no node of a graph looks like the landmark. Calibrated with the shipped matcher on the
# exploration graphs of training parks 900-901 of both kinds (`python benchmarks/vlp.py --calibrate`): the best
# node of each landmark a park has scored 0.27 or more (38 landmarks), while 72% of the catalogue landmarks a park
# lacks scored below 0.22 (the rest overlap the present ones and cannot be told apart by this matcher).
DEFAULT_MIN_MATCH_SCORE = 0.22


class UnmatchedLandmarkError(KiterunnerError):
    """A landmark of the instruction matches no node of the graph well enough to route to it."""

    def __init__(self, unmatched: Sequence[tuple[str, float]], threshold: float) -> None:
        self.unmatched = list(unmatched)
        names = ", ".join(f"{name!r} (best node score {score:.2f})" for name, score in self.unmatched)
        super().__init__(f"no node of the graph matches {names}; the calibrated threshold is {threshold:.2f}: "
                         "check the instruction, or explore the area where that landmark is")


@dataclass
class InstructionRoute:
    """The route of an instruction over a graph, with what it was made from."""

    landmarks: list[str]
    similarity: np.ndarray  # S [N, n]: per node, the max over its images of the cosine with each landmark
    plan: RoutePlan
    best_scores: list[float]  # per landmark, the best node's S
    avoid: list[str] = field(default_factory=list)  # landmarks to keep away from
    avoid_penalty_m: np.ndarray | None = None  # per node, the metres charged for entering it (None: nothing avoided)

    @property
    def path(self) -> list[int]:
        return self.plan.path

    @property
    def landmark_nodes(self) -> list[int]:
        return self.plan.landmark_nodes


def unmatched_landmarks(landmarks: Sequence[str], similarity: np.ndarray, threshold: float) -> list[tuple[str, float]]:
    """(landmark, best node score) of every landmark whose best node scores below `threshold`."""
    S = np.asarray(similarity, dtype=np.float64)
    best = np.max(np.where(np.isfinite(S), S, -np.inf), axis=0, initial=-np.inf)
    return [(name, float(b)) for name, b in zip(landmarks, best) if not b >= threshold]


def without_edges(adjacency: sparse.spmatrix, edges: Sequence[tuple[int, int]]) -> sparse.spmatrix:
    """The adjacency with the undirected `edges` taken out (the same matrix when there are none)."""
    if not edges:
        return adjacency
    out = adjacency.tolil(copy=True)
    for u, v in edges:
        out[u, v] = out[v, u] = 0
    return out.tocsr()


def route_for_landmarks(graph: TopologicalGraph | None, landmarks: Sequence[str], similarity: np.ndarray, start: int,
                        config: RouteConfig | None = None,
                        min_match_score: float | None = DEFAULT_MIN_MATCH_SCORE,
                        blocked_edges: Sequence[tuple[int, int]] = (),
                        adjacency: sparse.spmatrix | None = None, avoid: Sequence[str] = (),
                        avoid_similarity: np.ndarray | None = None) -> InstructionRoute:
    """The route for landmarks whose similarity S is known (columns in the landmarks' order), not using
    `blocked_edges` (edges the robot found it cannot drive). `adjacency` is the graph's, when already at hand (the
    graph itself is then not needed). `avoid_similarity` [N, len(avoid)] is the similarity of the landmarks to
    avoid; the nodes like them cost extra to pass (the threshold is min_match_score, else the default)."""
    S = np.asarray(similarity)
    if min_match_score is not None:
        bad = unmatched_landmarks(landmarks, S, min_match_score)
        if bad:
            raise UnmatchedLandmarkError(bad, min_match_score)
    own = graph.adjacency() if graph is not None else adjacency
    adjacency = own if adjacency is None else adjacency
    adjacency = without_edges(adjacency, blocked_edges)
    # The matching scores' neighbourhoods are the graph's own (edges added for routing would blur them), the route
    # runs on `adjacency`.
    cfg = config or RouteConfig()
    penalty = None
    if avoid:
        if avoid_similarity is None or np.shape(avoid_similarity) != (S.shape[0], len(avoid)):
            raise KiterunnerError(f"the similarity of the {len(avoid)} landmark(s) to avoid must be "
                                  f"[{S.shape[0]}, {len(avoid)}], got {np.shape(avoid_similarity)}")
        threshold = DEFAULT_MIN_MATCH_SCORE if min_match_score is None else min_match_score
        penalty = avoidance_penalty(avoid_similarity, threshold, cfg.avoid_penalty_m, own, cfg.neighbourhood_hops,
                                    cfg.peak_weight)
    M = matching_scores(S, cfg, own)
    plan = plan_route(adjacency, M, start, replace(cfg, scores="cosine", neighbourhood_hops=0), penalty)
    plan.landmark_scores = [float(S[v, j]) for j, v in enumerate(plan.landmark_nodes)]
    best = np.max(np.where(np.isfinite(S), S, -np.inf), axis=0, initial=-np.inf)
    return InstructionRoute(list(landmarks), S, plan, [float(b) for b in best], list(avoid), penalty)


def plan_instruction_route(graph: TopologicalGraph, instruction: str | None = None, *,
                           landmarks: Sequence[str] | None = None, extractor: LandmarkExtractor | None = None,
                           matcher: ImageTextMatcher | None = None, start: int = 0,
                           config: RouteConfig | None = None,
                           min_match_score: float | None = DEFAULT_MIN_MATCH_SCORE,
                           progress: bool = False, avoid: Sequence[str] = ()) -> InstructionRoute:
    """Instruction (or explicit landmarks) -> landmarks and the landmarks to avoid -> S -> route from node
    `start`, ending at the last landmark's node.

    extractor defaults to the offline parser and matcher to the shipped kite matcher; explicit `landmarks` come
    with `avoid` (default none), an instruction gives both."""
    if landmarks is None:
        if not instruction:
            raise KiterunnerError("give an instruction or the landmarks to route through")
        if extractor is None:
            from kiterunner.language import make_extractor

            extractor = make_extractor("offline")
        reading = extractor.parse_with_landmarks(instruction)
        landmarks, avoid = reading.phrases, reading.avoid_phrases
    if matcher is None:
        from kiterunner.language.factory import load_matcher

        matcher = load_matcher("kite")
    texts = list(landmarks) + [a for a in avoid if a not in landmarks]
    S = similarity_matrix(graph, matcher, texts, progress=progress)
    n = len(landmarks)
    return route_for_landmarks(graph, list(landmarks), S[:, :n], start, config, min_match_score,
                               avoid=texts[n:], avoid_similarity=S[:, n:])
