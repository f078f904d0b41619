"""The route: the paper's improved Dijkstra over the topological graph, honouring the landmarks' order.

Q = sum_j S_{v_j, j} - beta * D(P) is maximised over node sequences v_1..v_n (one node per landmark, in the
instruction's order) with P the shortest walk start -> v_1 -> ... -> v_n. As in LM-Nav it is a stage-wise
programme:  V_0(v) = 0 at the start node, -inf elsewhere;
            V_j(v) = S_vj + max_u [V_{j-1}(u) - beta d(u, v)],  d = graph shortest-path distance.
Each stage is ONE Dijkstra run from a virtual source joined to every u with weight C - V_{j-1}(u)/beta (C makes
the weights positive): its distance to v is C - max_u[V_{j-1}(u)/beta - d(u, v)], and its predecessor tree gives
the maximising u and the path. Backtracking the stages from argmax V_n yields P* and the node of each landmark.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from kiterunner.errors import ConfigError, KiterunnerError


class NoRouteError(KiterunnerError):
    """No node sequence reachable from the start can match the landmarks."""


@dataclass(frozen=True)
class RouteConfig:
    # Score given up per metre of route: 0.0002 trades 0.1 of cosine similarity for a 500 m detour. The kite
    # matcher separates a landmark's views from others by about 0.1, so a larger beta prefers near wrong nodes.
    beta: float = 0.0002

    def __post_init__(self) -> None:
        if not (isinstance(self.beta, (int, float)) and np.isfinite(self.beta) and self.beta > 0):
            raise ConfigError(f"route beta must be a positive number, got {self.beta!r}")


@dataclass
class RoutePlan:
    path: list[int]  # P*: node ids from the start to the last landmark's node
    landmark_nodes: list[int]  # the node matched to each landmark, in order
    landmark_scores: list[float]  # S at those nodes
    value: float  # Q = sum of scores - beta * length
    length_m: float


def plan_route(adjacency: sparse.spmatrix, similarity: np.ndarray, start: int, config: RouteConfig | None = None) -> RoutePlan:
    """The optimal route for the landmarks (columns of `similarity`, in order) from node `start`.

    `adjacency` is the symmetric [N, N] matrix of edge lengths (TopologicalGraph.adjacency())."""
    cfg = config or RouteConfig()
    S = np.asarray(similarity, dtype=np.float64)
    n_nodes = adjacency.shape[0]
    if S.ndim != 2 or S.shape[0] != n_nodes or S.shape[1] == 0:
        raise ConfigError(f"similarity must be [{n_nodes}, n >= 1], got {S.shape}")
    if not 0 <= start < n_nodes:
        raise ConfigError(f"start node {start} is not in the graph (0..{n_nodes - 1})")
    beta = float(cfg.beta)
    adj = sparse.csr_matrix(adjacency)
    # The augmented graph in CSR form: the N graph rows, then the virtual source's row (rebuilt per stage).
    base_indptr, base_indices, base_data = adj.indptr.astype(np.int64), adj.indices.astype(np.int64), adj.data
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
    scores = [float(S[v, j]) for j, v in enumerate(landmark_nodes)]
    length = float(sum(_edge_length(adj, a, b) for a, b in zip(path[:-1], path[1:])))
    return RoutePlan(path=path, landmark_nodes=landmark_nodes, landmark_scores=scores, value=total, length_m=length)


def _edge_length(adj: sparse.csr_matrix, a: int, b: int) -> float:
    row = slice(adj.indptr[a], adj.indptr[a + 1])
    return float(adj.data[row][adj.indices[row] == b].min())
