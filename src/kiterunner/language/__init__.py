"""Language: the ordered landmark phrases of a navigation instruction (offline parser or an LLM), and the image-text
matchers that score graph nodes against them."""

from kiterunner.language.extractor import InstructionParse, Landmark, LandmarkExtractor, NoLandmarkError, normalise_phrase
from kiterunner.language.factory import load_matcher, make_extractor
from kiterunner.language.rules import RuleBasedExtractor

__all__ = ["InstructionParse", "Landmark", "LandmarkExtractor", "NoLandmarkError", "RuleBasedExtractor",
           "load_matcher", "make_extractor", "normalise_phrase"]
