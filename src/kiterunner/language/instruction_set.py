"""The project's instruction sets: navigation instructions with their expected ordered landmark phrases.

Two sets ship with the package:
  * "project" (instructions.json): 133 instructions the project wrote while building the parser, 40% held out by
    an id rule;
  * "people" (instructions_people.json): 384 instructions written in many people's own styles, labelled also with
    the landmarks to avoid and the surfaces to keep to; half held out by a seeded random draw, frozen (committed)
    before the parser was tuned on the other half (both halves have since been seen while tuning);
  * "tuning" (instructions_tuning.json): 5000 instructions in styles unlike the other two, written for the parser's
    second to eleventh rounds in batches (the sixth to eleventh rounds' by writers who never saw the parser or the
    other sets), each labelled before the parser was run on it, then tuned on as a whole; it declares itself so
    (a top-level "all_dev": true: every entry is in split "dev");
and fresh held-out sets may be added:
  * "fresh" (instructions_fresh.json): written by someone else after that tuning and never used for it; it declares
    itself all held out (a top-level "all_heldout": true, which overrides any "split_seed"), and every entry is then
    in split "heldout" (an entry may leave its split out);
  * "fresh2" (instructions_fresh2.json): written the same way and frozen before the parser's third round of tuning;
  * "fresh3" (instructions_fresh3.json): written the same way and frozen before the parser's fourth round of tuning;
  * "fresh4" (instructions_fresh4.json): written by a writer blind to the parser and frozen before its eighth round;
  * "fresh5" (instructions_fresh5.json): written the same way and frozen before its tenth round;
  * "fresh6" (instructions_fresh6.json): written the same way and frozen before its eleventh round;
  * "fresh7" (instructions_fresh7.json): written the same way and frozen before its twelfth round;
  * "fresh8" (instructions_fresh8.json): written the same way and frozen before its fourteenth round.
"""

from __future__ import annotations

import importlib.resources
import json
import random
from dataclasses import dataclass
from pathlib import Path

from kiterunner.errors import DatasetError

SPLITS = ("dev", "heldout")
WHOLE_SET_SPLITS = {"all_heldout": "heldout", "all_dev": "dev"}  # a set's declaration that all of it is in a split
SETS = {"project": "instructions.json", "people": "instructions_people.json", "tuning": "instructions_tuning.json",
        "fresh": "instructions_fresh.json", "fresh2": "instructions_fresh2.json", "fresh3": "instructions_fresh3.json",
        "fresh4": "instructions_fresh4.json", "fresh5": "instructions_fresh5.json",
        "fresh6": "instructions_fresh6.json", "fresh7": "instructions_fresh7.json",
        "fresh8": "instructions_fresh8.json"}


@dataclass(frozen=True)
class InstructionExample:
    id: int
    split: str  # "dev" (used to tune the parser rules) or "heldout" (never looked at while tuning)
    instruction: str
    landmarks: tuple[str, ...]
    avoid: tuple[str, ...] = ()  # landmarks the route must keep away from
    stay_on: tuple[str, ...] = ()  # surfaces to keep to (paths, trails, lawns)


def heldout_by_rule(example_id: int) -> bool:
    """The project set's split rule, fixed before any tuning: 40% held out."""
    return example_id % 5 in (2, 4)


def heldout_by_draw(ids: list[int], seed: int) -> set[int]:
    """The people set's split: half of the ids drawn with a fixed seed, before any tuning."""
    ordered = sorted(ids)
    return set(random.Random(seed).sample(ordered, len(ordered) // 2))


def _strings(entry: dict, key: str) -> tuple[str, ...]:
    value = entry.get(key, [])
    if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
        raise TypeError(f"{key!r} must be a list of strings")
    return tuple(value)


def packaged_set_path(name: str) -> Path:
    """Where the packaged instruction set `name` lives (it may be absent: the fresh sets are added separately)."""
    if name not in SETS:
        raise DatasetError(f"unknown instruction set {name!r}: choose one of {sorted(SETS)}")
    return Path(str(importlib.resources.files("kiterunner") / "language" / SETS[name]))


def load_instruction_set(path: str | Path | None = None, name: str = "project") -> list[InstructionExample]:
    """Read an instruction set: `path`, else the packaged set `name` ('project', 'people', 'tuning', 'fresh',
    'fresh2', ..., 'fresh8'); checks every entry and the split (the project set's id rule, the
    people set's seeded draw, or, for a set declaring "all_heldout": true or "all_dev": true, every entry held out or
    every entry tuned on)."""
    source = packaged_set_path(name) if path is None else Path(path)
    try:
        raw = json.loads(source.read_text("utf-8"))
        entries = raw["instructions"]
        seed = raw.get("split_seed")
        whole = {key: raw.get(key, False) for key in WHOLE_SET_SPLITS}
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise DatasetError(f"instruction set {source} is unreadable: {exc}") from exc
    for key, value in whole.items():
        if not isinstance(value, bool):
            raise DatasetError(f"instruction set {source}: \"{key}\" must be true or false, got {value!r}")
    if all(whole.values()):
        raise DatasetError(f"instruction set {source}: \"all_heldout\" and \"all_dev\" cannot both be true")
    whole_key = next((key for key, value in whole.items() if value), None)
    whole_split = WHOLE_SET_SPLITS.get(whole_key)
    examples = []
    for entry in entries:
        try:
            split = entry.get("split", whole_split) if whole_split else entry["split"]  # a whole set's may be implied
            ex = InstructionExample(int(entry["id"]), str(split), str(entry["instruction"]),
                                    _strings(entry, "landmarks"), _strings(entry, "avoid"), _strings(entry, "stay_on"))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise DatasetError(f"instruction set {source}: bad entry {entry!r}: {exc}") from exc
        if not ex.landmarks:
            raise DatasetError(f"instruction set {source}: entry {ex.id} lists no landmark")
        examples.append(ex)
    if len({ex.id for ex in examples}) != len(examples):
        raise DatasetError(f"instruction set {source}: duplicate ids")
    if whole_split:
        rule, wrong = f"its \"{whole_key}\"", [ex.id for ex in examples if ex.split != whole_split]
    elif isinstance(seed, int):
        held = heldout_by_draw([ex.id for ex in examples], seed)
        rule = f"the draw with seed {seed}"
        wrong = [ex.id for ex in examples if (ex.id in held) != (ex.split == "heldout")]
    else:
        rule, wrong = "the rule", [ex.id for ex in examples if heldout_by_rule(ex.id) != (ex.split == "heldout")]
    if wrong:
        raise DatasetError(f"instruction set {source}: entry {wrong[0]} is in split "
                           f"{next(ex.split for ex in examples if ex.id == wrong[0])!r}, against {rule}")
    return examples
