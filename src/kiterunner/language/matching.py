"""Image-text matching: one interface that embeds first-person images and landmark texts into a shared space.

Backends (chosen by name with `load_matcher`):
- "kite": the project's own matcher for the simulated parks (frozen MiniLM text tower, CNN image tower trained
  LiT-style by `kiterunner matcher train`); weights ship in kiterunner/weights/matcher.
- "hf-clip": transformers' CLIPModel + CLIPProcessor loaded from a local folder (real CLIP weights).
- "open-clip": open_clip (optional extra) with weights from a local file.
Every backend returns L2-normalised float32 rows, so a dot product is the cosine similarity.
"""

from __future__ import annotations

import hashlib
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Sequence

import numpy as np

from kiterunner.errors import KiterunnerError

BACKENDS = ("kite", "hf-clip", "open-clip")


class MatcherError(KiterunnerError):
    """A matcher cannot be loaded or used: missing weights, a wrong checkpoint, a missing optional package."""


def l2_normalise(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float32)
    return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)


def check_images(images: Sequence[np.ndarray]) -> None:
    for i, im in enumerate(images):
        a = np.asarray(im)
        if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
            raise MatcherError(f"image {i} must be an HxWx3 uint8 array, got shape {a.shape} dtype {a.dtype}")


def file_digest(paths: Sequence[Path]) -> str:
    """A short content hash of weight files: the identity of a matcher for embedding caches."""
    h = hashlib.sha256()
    for p in sorted(Path(p) for p in paths):
        h.update(p.name.encode())
        with open(p, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
    return h.hexdigest()[:16]


class ImageTextMatcher(ABC):
    """Embeds images and texts into one space; rows are L2-normalised."""

    #: Identifies the model and its weights; image embeddings are cached per graph under this id.
    matcher_id: str

    @abstractmethod
    def encode_images(self, images: Sequence[np.ndarray]) -> np.ndarray:
        """HxWx3 uint8 images -> float32 [N, d]."""

    @abstractmethod
    def encode_texts(self, texts: Sequence[str]) -> np.ndarray:
        """Texts -> float32 [M, d]."""

    def similarity(self, images: Sequence[np.ndarray], texts: Sequence[str]) -> np.ndarray:
        """Cosine similarities [N, M]."""
        return self.encode_images(images) @ self.encode_texts(texts).T
