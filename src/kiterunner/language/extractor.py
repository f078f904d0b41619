"""The landmark-extraction interface: an instruction in, its landmark phrases in travel order out."""

from __future__ import annotations

import abc
import re

from kiterunner.errors import KiterunnerError


class NoLandmarkError(KiterunnerError):
    """The instruction names no landmark to navigate by."""

    def __init__(self, instruction: str):
        self.instruction = instruction
        shown = instruction if len(instruction) <= 80 else instruction[:77] + "..."
        super().__init__(f"the instruction names no landmark: {shown!r} (say what to go to, e.g. 'go to the red bollard')")


class LandmarkExtractor(abc.ABC):
    """Turns a free-form navigation instruction into the ordered landmark phrases the robot should pass."""

    @abc.abstractmethod
    def extract(self, instruction: str) -> list[str]:
        """Landmark phrases in travel order, lower-cased and without leading articles.

        Raises NoLandmarkError when the instruction names none.
        """


_LEADING_DETERMINER = re.compile(r"^(?:(?:the|a|an|this|that|these|those|your|my|our)\s+)+")


def normalise_phrase(phrase: str) -> str:
    """A landmark phrase as the matcher receives it: lower-cased, single-spaced, no leading article or end punctuation."""
    text = " ".join(phrase.lower().replace("\u2019", "'").split()).strip(" .,;:!?\"'")
    return _LEADING_DETERMINER.sub("", text)


def make_extractor(backend: str = "offline", **config) -> LandmarkExtractor:
    """The extractor for a backend name: 'offline' (rule-based parser) or 'openai' (any OpenAI-compatible LLM).

    Keyword arguments configure the backend: for 'openai' they are LLMConfig fields (unset ones come from the
    environment); 'offline' takes none.
    """
    if backend == "offline":
        if config:
            raise KiterunnerError(f"the offline landmark parser takes no options, got {sorted(config)}")
        from kiterunner.language.rules import RuleBasedExtractor

        return RuleBasedExtractor()
    if backend == "openai":
        from kiterunner.language.llm import LLMConfig, OpenAIExtractor

        return OpenAIExtractor(LLMConfig.from_env(**config))
    raise KiterunnerError(f"unknown landmark backend {backend!r}: choose 'offline' or 'openai'")
