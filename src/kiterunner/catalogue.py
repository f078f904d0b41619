"""The object catalogue (catalogue.json): landmark types, their names, synonyms and attributes.

Shared by the simulator (what it builds) and the language side (the words for it); it holds no simulator state."""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

KINDS = ("structured", "unstructured")
# Parks with seeds from here on are held out: never trained on, only evaluated.
HELD_OUT_MIN_SEED = 1000


@dataclass(frozen=True)
class LandmarkType:
    type: str
    name: str
    synonyms: tuple[str, ...]
    kinds: tuple[str, ...]
    colours: dict[str, tuple[float, float, float]]
    sizes: dict[str, float]


@lru_cache(maxsize=1)
def _raw() -> dict:
    return json.loads(resources.files("kiterunner").joinpath("catalogue.json").read_text())


@lru_cache(maxsize=1)
def landmark_types() -> dict[str, LandmarkType]:
    """Every landmark type of the catalogue, by type id."""
    out = {}
    for key, v in _raw()["landmarks"].items():
        out[key] = LandmarkType(
            type=key,
            name=v["name"],
            synonyms=tuple(v["synonyms"]),
            kinds=tuple(v["kinds"]),
            colours={c: tuple(rgb) for c, rgb in v["colours"].items()},
            sizes=dict(v["sizes"]),
        )
    return out


def landmark_types_for(kind: str) -> list[LandmarkType]:
    """The landmark types that occur in parks of `kind`, in catalogue order."""
    return [t for t in landmark_types().values() if kind in t.kinds]


def prop_types() -> list[str]:
    """Non-landmark object types (trees, benches, ...), in catalogue order."""
    return list(_raw()["props"])


def prop_colours(prop: str) -> dict[str, tuple[float, float, float]]:
    return {c: tuple(rgb) for c, rgb in _raw()["props"][prop]["colours"].items()}


def describe(type_: str, colour: str, size: str) -> str:
    """The canonical text description of a landmark, e.g. 'large blue solar panel'."""
    t = landmark_types()[type_]
    words = [size] if size else []
    # The colour is already part of names such as 'red road post'.
    if colour and colour not in t.name.split():
        words.append(colour)
    words.append(t.name)
    return " ".join(words)
