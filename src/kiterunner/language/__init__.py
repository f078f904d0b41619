"""Language: the ordered landmark phrases of a navigation instruction (offline parser or an LLM)."""

from kiterunner.language.extractor import (InstructionParse, Landmark, LandmarkExtractor, NoLandmarkError,
                                           make_extractor, normalise_phrase)
from kiterunner.language.rules import RuleBasedExtractor

__all__ = ["InstructionParse", "Landmark", "LandmarkExtractor", "NoLandmarkError", "RuleBasedExtractor",
           "make_extractor", "normalise_phrase"]
