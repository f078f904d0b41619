"""The paper's image-landmark similarity S in R^{|V| x n}: S_ij = max over node i's images of cos(image, landmark j).

Image embeddings depend only on the graph and the matcher, so they are cached in the graph folder
(embeddings/<matcher id>.npz, keyed by image path); only the n landmark texts are encoded per query.
"""

from __future__ import annotations

import io
from typing import Sequence

import numpy as np
from tqdm import tqdm

from kiterunner.graph.graph import GraphError, TopologicalGraph, read_node_image
from kiterunner.language.matching import ImageTextMatcher
from kiterunner.outputs import atomic_write_bytes

_CHUNK = 512


def image_embeddings(graph: TopologicalGraph, matcher: ImageTextMatcher, *, progress: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(node index of each image [K], embeddings [K, d]) for every node image, from the cache when it is current."""
    paths = graph.image_paths()
    if not paths:
        raise GraphError("the graph has no node images to match landmarks against")
    node_of = np.array([i for i, _ in paths], dtype=np.int64)
    keys = np.array([str(p.relative_to(graph.folder)) for _, p in paths])
    cache = graph.folder / "embeddings" / f"{matcher.matcher_id}.npz"
    if cache.exists():
        with np.load(cache, allow_pickle=False) as z:
            if z["keys"].shape == keys.shape and np.array_equal(z["keys"], keys):
                return node_of, z["embeddings"].astype(np.float32)
    missing = [p for _, p in paths if not p.is_file()]
    if missing:
        raise GraphError(f"{len(missing)} of {len(paths)} node images of the graph in {graph.folder} are missing "
                         f"(e.g. {missing[0]}); rebuild the graph with `kiterunner graph build`")
    rows = []
    for s in tqdm(range(0, len(paths), _CHUNK), desc="embed graph images", disable=not progress):
        ims = [read_node_image(p) for _, p in paths[s:s + _CHUNK]]
        rows.append(matcher.encode_images(ims))
    emb = np.concatenate(rows).astype(np.float32)
    cache.parent.mkdir(exist_ok=True)
    buf = io.BytesIO()
    np.savez(buf, keys=keys, embeddings=emb.astype(np.float16))
    atomic_write_bytes(cache, buf.getvalue())
    # Return what a later cached call returns, so results do not depend on whether the cache was warm.
    return node_of, emb.astype(np.float16).astype(np.float32)


def max_over_images(node_of: np.ndarray, sims: np.ndarray, num_nodes: int) -> np.ndarray:
    """[K, n] image similarities -> [num_nodes, n] per-node maxima (-inf for nodes without images)."""
    out = np.full((num_nodes, sims.shape[1]), -np.inf, dtype=np.float32)
    np.maximum.at(out, node_of, sims)
    return out


def similarity_matrix(graph: TopologicalGraph, matcher: ImageTextMatcher, landmarks: Sequence[str], *,
                      progress: bool = False) -> np.ndarray:
    """S [|V|, n] for the landmark texts, in their order."""
    if not landmarks:
        raise GraphError("no landmarks to match")
    node_of, emb = image_embeddings(graph, matcher, progress=progress)
    return max_over_images(node_of, emb @ matcher.encode_texts(list(landmarks)).T, len(graph))
