"""The project's instruction set: navigation instructions with their expected ordered landmark phrases."""

from __future__ import annotations

import importlib.resources
import json
from dataclasses import dataclass
from pathlib import Path

from kiterunner.errors import DatasetError

SPLITS = ("dev", "heldout")


@dataclass(frozen=True)
class InstructionExample:
    id: int
    split: str  # "dev" (used to tune the parser rules) or "heldout" (never looked at while tuning)
    instruction: str
    landmarks: tuple[str, ...]


def heldout_by_rule(example_id: int) -> bool:
    """The split rule fixed before any tuning: 40% held out."""
    return example_id % 5 in (2, 4)


def load_instruction_set(path: str | Path | None = None) -> list[InstructionExample]:
    """Read an instruction set (default: the one shipped in the package); checks every entry and the split rule."""
    source = Path(path) if path is not None else importlib.resources.files("kiterunner") / "language" / "instructions.json"
    try:
        raw = json.loads(source.read_text("utf-8"))
        entries = raw["instructions"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise DatasetError(f"instruction set {source} is unreadable: {exc}") from exc
    examples = []
    for entry in entries:
        try:
            ex = InstructionExample(int(entry["id"]), str(entry["split"]), str(entry["instruction"]),
                                    tuple(str(x) for x in entry["landmarks"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise DatasetError(f"instruction set {source}: bad entry {entry!r}: {exc}") from exc
        if ex.split != ("heldout" if heldout_by_rule(ex.id) else "dev"):
            raise DatasetError(f"instruction set {source}: entry {ex.id} is in split {ex.split!r}, against the rule")
        if not ex.landmarks:
            raise DatasetError(f"instruction set {source}: entry {ex.id} lists no landmark")
        examples.append(ex)
    if len({ex.id for ex in examples}) != len(examples):
        raise DatasetError(f"instruction set {source}: duplicate ids")
    return examples
