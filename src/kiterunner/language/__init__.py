"""Language: the ordered landmark phrases of a navigation instruction (offline parser or an LLM)."""

from kiterunner.language.extractor import LandmarkExtractor, NoLandmarkError, make_extractor, normalise_phrase
from kiterunner.language.rules import RuleBasedExtractor

__all__ = ["LandmarkExtractor", "NoLandmarkError", "RuleBasedExtractor", "make_extractor", "normalise_phrase"]
