"""The landmark-extraction interface: an instruction in; its landmarks in travel order, the landmarks to avoid and
the surfaces to keep to out."""

from __future__ import annotations

import abc
import re
from dataclasses import dataclass

from kiterunner.errors import KiterunnerError


class NoLandmarkError(KiterunnerError):
    """The instruction names no landmark to navigate by."""

    def __init__(self, instruction: str):
        self.instruction = instruction
        shown = instruction if len(instruction) <= 80 else instruction[:77] + "..."
        super().__init__(f"the instruction names no landmark: {shown!r} (say what to go to, e.g. 'go to the red bollard')")


class ParseResultError(KiterunnerError):
    """A parse result (e.g. an LLM's JSON answer) does not have the schema's form."""


_LEADING_DETERMINER = re.compile(r"^(?:(?:the|a|an|this|that|these|those|your|my|our|their|his|its)\s+)+")


def normalise_phrase(phrase: str) -> str:
    """A landmark phrase as the matcher receives it: lower-cased, single-spaced, no leading article or end punctuation."""
    text = " ".join(phrase.lower().replace("\u2019", "'").split()).strip(" .,;:!?\"'")
    return _LEADING_DETERMINER.sub("", text)


@dataclass(frozen=True)
class Landmark:
    """One landmark: the object's own words ('large blue solar panel') and how it relates to another object
    ('near the statue'; empty when the instruction gives none)."""

    name: str
    qualifier: str = ""

    @property
    def phrase(self) -> str:
        """The whole phrase the matcher receives ('bench near the statue')."""
        return f"{self.name} {self.qualifier}".strip()

    def to_json(self) -> dict[str, str]:
        return {"name": self.name, "qualifier": self.qualifier}


@dataclass(frozen=True)
class InstructionParse:
    """Everything an instruction says about the route: the landmarks in travel order (the last is where the robot
    stops), the landmarks to keep away from, and the surfaces to keep to ('paved path', 'dirt trail')."""

    landmarks: tuple[Landmark, ...]
    avoid: tuple[Landmark, ...] = ()
    stay_on: tuple[str, ...] = ()

    @property
    def phrases(self) -> list[str]:
        return [lm.phrase for lm in self.landmarks]

    @property
    def avoid_phrases(self) -> list[str]:
        return [lm.phrase for lm in self.avoid]

    def to_json(self) -> dict:
        return {"landmarks": [lm.to_json() for lm in self.landmarks], "avoid": [lm.to_json() for lm in self.avoid],
                "stay_on": list(self.stay_on)}

    @classmethod
    def from_json(cls, data: object) -> InstructionParse:
        """The parse from its JSON form (PARSE_SCHEMA), phrases normalised; raises ParseResultError naming what is
        wrong."""
        if not isinstance(data, dict):
            raise ParseResultError(f"expected a JSON object, got {type(data).__name__}")
        unknown = sorted(set(data) - set(PARSE_SCHEMA["properties"]))
        if unknown:
            raise ParseResultError(f"unknown keys {unknown}")
        missing = [k for k in PARSE_SCHEMA["required"] if k not in data]
        if missing:
            raise ParseResultError(f"missing keys {missing}")

        def landmarks(key: str) -> tuple[Landmark, ...]:
            items = data[key]
            if not isinstance(items, list):
                raise ParseResultError(f'"{key}" must be a list')
            out = []
            for item in items:
                if not (isinstance(item, dict) and isinstance(item.get("name"), str)
                        and isinstance(item.get("qualifier", ""), str) and set(item) <= {"name", "qualifier"}):
                    raise ParseResultError(f'each of "{key}" must be {{"name": str, "qualifier": str}}, got {item!r}')
                name = normalise_phrase(item["name"])
                if name:
                    out.append(Landmark(name, " ".join(item.get("qualifier", "").lower().split()).strip(" .,;:!?")))
            return tuple(out)

        stay_on = data["stay_on"]
        if not (isinstance(stay_on, list) and all(isinstance(x, str) for x in stay_on)):
            raise ParseResultError('"stay_on" must be a list of strings')
        return cls(landmarks("landmarks"), landmarks("avoid"),
                   tuple(p for p in (normalise_phrase(x) for x in stay_on) if p))


_LANDMARK_ITEM = {"type": "object", "properties": {"name": {"type": "string"}, "qualifier": {"type": "string"}},
                  "required": ["name", "qualifier"], "additionalProperties": False}
# The JSON form of an InstructionParse (what the LLM backend asks for).
PARSE_SCHEMA = {
    "type": "object",
    "properties": {"landmarks": {"type": "array", "items": _LANDMARK_ITEM},
                   "avoid": {"type": "array", "items": _LANDMARK_ITEM},
                   "stay_on": {"type": "array", "items": {"type": "string"}}},
    "required": ["landmarks", "avoid", "stay_on"],
    "additionalProperties": False,
}


class LandmarkExtractor(abc.ABC):
    """Turns a free-form navigation instruction into the landmarks the robot should pass, in order."""

    @abc.abstractmethod
    def parse(self, instruction: str) -> InstructionParse:
        """The whole reading of the instruction; its landmarks may be empty."""

    def extract(self, instruction: str) -> list[str]:
        """Landmark phrases in travel order, lower-cased and without leading articles.

        Raises NoLandmarkError when the instruction names none.
        """
        return self.parse_with_landmarks(instruction).phrases

    def parse_with_landmarks(self, instruction: str) -> InstructionParse:
        """`parse`, raising NoLandmarkError when the instruction names no landmark to go to."""
        result = self.parse(instruction)
        if not result.landmarks:
            raise NoLandmarkError(instruction)
        return result
