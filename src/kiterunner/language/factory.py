"""The language part's factories: a landmark extractor and an image-text matcher by backend name. They sit apart
from the interfaces (`extractor`, `matching`) so that every backend imports its interface and nothing imports
back: the package has no import circle."""

from __future__ import annotations

from pathlib import Path

from kiterunner.errors import KiterunnerError
from kiterunner.language.extractor import LandmarkExtractor
from kiterunner.language.matching import BACKENDS, ImageTextMatcher, MatcherError


def make_extractor(backend: str = "offline", **config) -> LandmarkExtractor:
    """The extractor for a backend name: 'offline' (rule-based parser) or 'openai' (any OpenAI-compatible LLM).

    Keyword arguments configure the backend: for 'openai' they are LLMConfig fields (unset ones come from the
    environment); 'offline' takes none. The offline backend is the rules and then the shipped place filter (see
    language.place_filter).
    """
    if backend == "offline":
        if config:
            raise KiterunnerError(f"the offline landmark parser takes no options, got {sorted(config)}")
        from kiterunner.language.place_filter import offline_extractor

        return offline_extractor()
    if backend == "openai":
        from kiterunner.language.llm import LLMConfig, OpenAIExtractor

        return OpenAIExtractor(LLMConfig.from_env(**config))
    raise KiterunnerError(f"unknown landmark backend {backend!r}: choose 'offline' or 'openai'")


def default_matcher_dir() -> Path:
    """The shipped weights of the project's matcher."""
    from kiterunner.outputs import shipped_weights

    return shipped_weights("matcher")


def load_matcher(backend: str = "kite", path: str | Path | None = None, *, model_name: str | None = None,
                 device: str = "cpu") -> ImageTextMatcher:
    """A matcher by backend name; `path` is the weights folder (kite, hf-clip) or file (open-clip)."""
    if backend == "kite":
        from kiterunner.language.matching_kite import KiteMatcher

        return KiteMatcher.from_pretrained(path or default_matcher_dir(), device=device)
    if backend == "hf-clip":
        from kiterunner.language.matching_clip import HFClipMatcher

        if path is None:
            raise MatcherError("the hf-clip matcher needs --matcher-path, a folder with a CLIP model and processor")
        return HFClipMatcher(path, device=device)
    if backend == "open-clip":
        from kiterunner.language.matching_clip import OpenClipMatcher

        if path is None or model_name is None:
            raise MatcherError("the open-clip matcher needs a weights file and a model name (e.g. ViT-B-32)")
        return OpenClipMatcher(model_name, path, device=device)
    raise MatcherError(f"unknown matcher backend {backend!r}: choose one of {', '.join(BACKENDS)}")
