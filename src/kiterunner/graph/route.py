"""The route: the paper's improved Dijkstra over the topological graph, honouring the landmarks' order.

Q = sum_j M_{v_j, j} - beta * D(P) is maximised over node sequences v_1..v_n (one node per landmark, in the
instruction's order) with P the shortest walk start -> v_1 -> ... -> v_n. As in LM-Nav it is a stage-wise
programme:  V_0(v) = 0 at the start node, -inf elsewhere;
            V_j(v) = M_vj + max_u [V_{j-1}(u) - beta d(u, v)],  d = graph shortest-path distance.
Each stage is ONE Dijkstra run from a virtual source joined to every u with weight C - V_{j-1}(u)/beta (C makes
the weights positive): its distance to v is C - max_u[V_{j-1}(u)/beta - d(u, v)], and its predecessor tree gives
the maximising u and the path. Backtracking the stages from argmax V_n yields P* and the node of each landmark.

M is the semantic matching score of a node, made from the similarity matrix S (cosines, [|V|, n]) in two steps:
1. neighbourhood (RouteConfig.neighbourhood_hops = k): S'_vj = mean of S_uj over the nodes u within k edges of v
   (v included; k = 0 keeps the paper's S). A landmark is seen, from every side, by the nodes around it, while a
   far node that sees a large landmark whole is surrounded by nodes that see less of it: the mean puts the peak
   where the robot is at the landmark, not where it sees it best. The mean also dilutes a small landmark seen
   from one or two nodes of a sparse stretch, so the node's own S is blended back in (RouteConfig.peak_weight = w):
   S'_vj = w S_vj + (1 - w) mean_k(S)_vj;
2. scale (RouteConfig.scores), per landmark over the graph's nodes:
   "cosine":  M = S';
   "zscore":  M_vj = (S'_vj - mean_u S'_uj) / std_u S'_uj, evidence measured against how that text scores
              everywhere (texts differ in their typical cosine);
   "softmax": M_vj = exp(S'_vj / tau) / sum_u exp(S'_uj / tau), the probability that node v is landmark j
              (LM-Nav's matching distribution), summed as in the paper's Q.
Both steps act on each landmark's column alone, so the objective stays the paper's sum of per-landmark matching
scores minus beta times the path length, with the landmarks' order honoured.

Landmarks to avoid ('stay away from the fountain') lengthen the route through the nodes that look like them:
entering node v costs avoid_penalty(v) metres on top of the edge (`avoidance_penalty`: RouteConfig.avoid_penalty_m
at the avoided landmark's best node, falling linearly to 0 at the match threshold), so the Dijkstra stages above
keep their form with D(P) the penalised length.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from kiterunner.errors import ConfigError, KiterunnerError


class NoRouteError(KiterunnerError):
    """No node sequence reachable from the start can match the landmarks."""


SCORES = ("cosine", "zscore", "softmax")


@dataclass(frozen=True)
class RouteConfig:
    # Score given up per metre of route, in the units of `scores` (1e-5 of a cosine per metre: 0.001 per 100 m).
    # The defaults were chosen on training parks (seeds 900-903, `python benchmarks/vlp.py --tune`, with the shipped
    # matcher): the cosine over a 4-hop neighbourhood mean with a quarter of the node's own S blended back in, beta
    # 1e-5, ordered 99.7 % of the 320 routes right (z-scores the same); the plain mean did best at 3 hops in
    # z-scores (92.5 %), the node's own S alone (0 hops) 72.5 %.
    beta: float = 1e-5
    scores: str = "cosine"
    # Softmax temperature over the nodes (a cosine difference of tau is a factor e in probability).
    temperature: float = 0.01
    # Edges around a node whose S is averaged into its score (0: the node's own S, the paper's).
    neighbourhood_hops: int = 4
    # Share of the node's own S blended with the neighbourhood mean (0: the mean alone; 1: the node's own S).
    peak_weight: float = 0.25
    # Extra metres charged for entering the node that best matches a landmark to avoid (others: see
    # avoidance_penalty). 300 m outweighs any detour in the parks (300-600 m routes) without forbidding the node.
    avoid_penalty_m: float = 300.0

    def __post_init__(self) -> None:
        if not (isinstance(self.beta, (int, float)) and np.isfinite(self.beta) and self.beta > 0):
            raise ConfigError(f"route beta must be a positive number, got {self.beta!r}")
        if self.scores not in SCORES:
            raise ConfigError(f"route scores must be one of {SCORES}, got {self.scores!r}")
        if not (isinstance(self.temperature, (int, float)) and np.isfinite(self.temperature) and self.temperature > 0):
            raise ConfigError(f"route temperature must be a positive number, got {self.temperature!r}")
        if not (isinstance(self.neighbourhood_hops, int) and 0 <= self.neighbourhood_hops <= 10):
            raise ConfigError(f"route neighbourhood_hops must be an integer within 0-10, got {self.neighbourhood_hops!r}")
        if not (isinstance(self.peak_weight, (int, float)) and 0.0 <= self.peak_weight <= 1.0):
            raise ConfigError(f"route peak_weight must be a number within 0-1, got {self.peak_weight!r}")
        if not (isinstance(self.avoid_penalty_m, (int, float)) and np.isfinite(self.avoid_penalty_m)
                and self.avoid_penalty_m >= 0):
            raise ConfigError(f"route avoid_penalty_m must be a number of metres >= 0, got {self.avoid_penalty_m!r}")


_REACH_CACHE: OrderedDict[tuple, sparse.csr_matrix] = OrderedDict()


def _reach(adjacency: sparse.spmatrix, hops: int) -> sparse.csr_matrix:
    """[N, N] 0/1 matrix: u within `hops` edges of v. It depends on the graph alone, so the last few are kept by
    the graph's content (a route query on a known graph does not rebuild it)."""
    adj = sparse.csr_matrix(adjacency)
    key = (adj.shape, hops, hashlib.sha1(adj.indptr.tobytes() + adj.indices.tobytes()).hexdigest())
    if key in _REACH_CACHE:
        _REACH_CACHE.move_to_end(key)
        return _REACH_CACHE[key]
    step = (adj != 0).astype(np.float64) + sparse.identity(adj.shape[0], format="csr")
    reach = step
    for _ in range(hops - 1):
        reach = reach @ step
        reach.data[:] = 1.0
    _REACH_CACHE[key] = reach.tocsr()
    while len(_REACH_CACHE) > 4:
        _REACH_CACHE.popitem(last=False)
    return _REACH_CACHE[key]


def neighbourhood_mean(adjacency: sparse.spmatrix, similarity: np.ndarray, hops: int) -> np.ndarray:
    """Each node's mean of S over the nodes within `hops` edges (itself included), over those with images."""
    S = np.asarray(similarity, dtype=np.float64)
    if hops == 0:
        return S
    reach = _reach(adjacency, hops)
    finite = np.isfinite(S)
    count = reach @ finite.astype(np.float64)
    total = reach @ np.where(finite, S, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1.0), -np.inf)


def neighbourhood_score(adjacency: sparse.spmatrix | None, similarity: np.ndarray, hops: int,
                        peak_weight: float = 0.0) -> np.ndarray:
    """S' = w S + (1 - w) mean over the nodes within `hops` edges (step 1 of the module docstring; hops 0: S). A
    node without images (-inf in S) has no S of its own: its neighbours' mean alone."""
    S = np.asarray(similarity, dtype=np.float64)
    if not hops:
        return S
    if adjacency is None:
        raise ConfigError("a neighbourhood score needs the graph's adjacency")
    mean = neighbourhood_mean(adjacency, S, hops)
    if not peak_weight:
        return mean
    own = np.where(np.isfinite(S), S, mean)
    with np.errstate(invalid="ignore"):  # -inf in both: 0 * -inf at w = 1, put back below
        blend = peak_weight * own + (1 - peak_weight) * mean
    return np.where(np.isfinite(mean), blend, -np.inf)


def matching_scores(similarity: np.ndarray, config: RouteConfig, adjacency: sparse.spmatrix | None = None) -> np.ndarray:
    """M from S (see the module docstring); nodes without images (-inf in S) stay -inf unless a neighbour has
    images. `adjacency` is needed when config.neighbourhood_hops > 0."""
    S = neighbourhood_score(adjacency, similarity, config.neighbourhood_hops, config.peak_weight)
    if config.scores == "cosine":
        return S
    finite = np.isfinite(S)
    if config.scores == "zscore":
        n = np.maximum(finite.sum(axis=0), 1)
        Sf = np.where(finite, S, 0.0)
        mean = Sf.sum(axis=0) / n
        std = np.sqrt((np.where(finite, S - mean, 0.0) ** 2).sum(axis=0) / n)
        return np.where(finite, (S - mean) / np.maximum(std, 1e-9), -np.inf)
    logits = np.where(finite, S / config.temperature, -np.inf)
    top = np.max(logits, axis=0, initial=-np.inf, where=finite)
    e = np.where(finite, np.exp(logits - np.where(np.isfinite(top), top, 0.0)), 0.0)
    return np.where(finite, e / np.maximum(e.sum(axis=0), 1e-300), -np.inf)


def avoidance_penalty(avoid_similarity: np.ndarray, threshold: float, penalty_m: float,
                      adjacency: sparse.spmatrix | None = None, hops: int = 0, peak_weight: float = 0.0
                      ) -> np.ndarray:
    """Per node, the metres charged for entering it: for each avoided landmark (columns of `avoid_similarity`,
    cosines [N, k], made a neighbourhood score like the landmarks' by `neighbourhood_score`), penalty_m at its best
    node, falling linearly to 0 at `threshold`; the largest over the avoided landmarks. A landmark no node matches
    above the threshold charges nothing."""
    A = np.asarray(avoid_similarity, dtype=np.float64)
    if A.ndim != 2:
        raise ConfigError(f"avoid similarity must be [N, k], got {A.shape}")
    if A.shape[1] == 0:
        return np.zeros(A.shape[0])
    A = neighbourhood_score(adjacency, A, hops, peak_weight)
    A = np.where(np.isfinite(A), A, -np.inf)
    best = A.max(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        degree = np.clip((A - threshold) / (best - threshold), 0.0, 1.0)
    degree = np.where(np.isfinite(degree) & (best > threshold), degree, 0.0)
    return penalty_m * degree.max(axis=1)


@dataclass
class RoutePlan:
    path: list[int]  # P*: node ids from the start to the last landmark's node
    landmark_nodes: list[int]  # the node matched to each landmark, in order
    landmark_scores: list[float]  # S (cosine) at those nodes
    value: float  # Q = sum of matching scores M - beta * length
    length_m: float


def plan_route(adjacency: sparse.spmatrix, similarity: np.ndarray, start: int, config: RouteConfig | None = None,
               node_penalty_m: np.ndarray | None = None) -> RoutePlan:
    """The optimal route for the landmarks (columns of `similarity` S, in order) from node `start`; the route ends
    at the last landmark's node, where the robot stops.

    `adjacency` is the symmetric [N, N] matrix of edge lengths (TopologicalGraph.adjacency()); `node_penalty_m`
    (per node, >= 0; see avoidance_penalty) is added to the length of every edge into that node."""
    cfg = config or RouteConfig()
    raw = np.asarray(similarity, dtype=np.float64)
    n_nodes = adjacency.shape[0]
    if raw.ndim != 2 or raw.shape[0] != n_nodes or raw.shape[1] == 0:
        raise ConfigError(f"similarity must be [{n_nodes}, n >= 1], got {raw.shape}")
    S = matching_scores(raw, cfg, adjacency)
    if not 0 <= start < n_nodes:
        raise ConfigError(f"start node {start} is not in the graph (0..{n_nodes - 1})")
    beta = float(cfg.beta)
    adj = sparse.csr_matrix(adjacency)
    # The augmented graph in CSR form: the N graph rows, then the virtual source's row (rebuilt per stage).
    base_indptr, base_indices, base_data = adj.indptr.astype(np.int64), adj.indices.astype(np.int64), adj.data
    if node_penalty_m is not None:
        penalty = np.asarray(node_penalty_m, dtype=np.float64)
        if penalty.shape != (n_nodes,) or not np.all(np.isfinite(penalty)) or np.any(penalty < 0):
            raise ConfigError(f"node_penalty_m must be [{n_nodes}] finite metres >= 0, got shape {penalty.shape}")
        base_data = base_data + penalty[base_indices]
    virtual = n_nodes
    value = np.full(n_nodes, -np.inf)
    value[start] = 0.0
    preds = []
    for j in range(S.shape[1]):
        src = np.flatnonzero(np.isfinite(value))
        offset = value[src].max() / beta + 1.0  # +1: every weight > 0 (a zero may read as no edge)
        g = sparse.csr_matrix((np.concatenate([base_data, offset - value[src] / beta]),
                               np.concatenate([base_indices, src]),
                               np.concatenate([base_indptr, [base_indptr[-1] + len(src)]])),
                              shape=(n_nodes + 1, n_nodes + 1))
        dist, pred = dijkstra(g, directed=True, indices=virtual, return_predecessors=True)
        best_prior = beta * (offset - dist[:n_nodes])  # max_u [V_{j-1}(u) - beta d(u, v)]
        value = np.where(np.isfinite(best_prior), S[:, j] + best_prior, -np.inf)
        value[~np.isfinite(S[:, j])] = -np.inf
        preds.append(pred)
        if not np.isfinite(value).any():
            raise NoRouteError(f"no node reachable from node {start} can match landmark {j + 1}")
    last = int(np.argmax(value))
    total = float(value[last])
    landmark_nodes = [last]
    path = [last]
    for j in range(S.shape[1] - 1, -1, -1):
        v = landmark_nodes[0]
        segment = []
        while preds[j][v] != virtual:
            v = int(preds[j][v])
            segment.append(v)
        # v is now the node the stage started from: the previous landmark's node (or the start).
        path = segment[::-1] + path if segment else path
        if j > 0:
            landmark_nodes.insert(0, v)
    if path[0] != start:
        path.insert(0, start)
    scores = [float(raw[v, j]) for j, v in enumerate(landmark_nodes)]
    length = float(sum(_edge_length(adj, a, b) for a, b in zip(path[:-1], path[1:])))
    return RoutePlan(path=path, landmark_nodes=landmark_nodes, landmark_scores=scores, value=total, length_m=length)


def _edge_length(adj: sparse.csr_matrix, a: int, b: int) -> float:
    row = slice(adj.indptr[a], adj.indptr[a + 1])
    return float(adj.data[row][adj.indices[row] == b].min())
