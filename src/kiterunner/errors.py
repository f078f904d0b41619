"""Errors that carry a message meant for the user: the CLI prints them on one line and exits non-zero."""

from dataclasses import fields
from typing import Any


class KiterunnerError(Exception):
    """Base class: bad input or an unusable environment, described in one line."""


class ConfigError(KiterunnerError, ValueError):
    """A configuration value is out of range or inconsistent."""


class GeoTiffError(KiterunnerError):
    """A GeoTIFF is missing, lacks a CRS or georeference, or has the wrong bands."""


class DatasetError(KiterunnerError):
    """A dataset folder is missing, malformed, or not ours to write into."""


class RendererUnavailable(KiterunnerError):
    """No OpenGL backend could be opened for MuJoCo rendering."""


class CheckpointError(KiterunnerError):
    """A model checkpoint is missing, corrupt, or made for another configuration."""


def checked_config_dict(cls: type, d: Any, what: str) -> dict:
    """`d` itself, after checking it is a mapping whose keys are all fields of the dataclass `cls`: the common
    guard of every `from_dict` (a config file of another version or configuration is refused by name)."""
    if not isinstance(d, dict):
        raise ConfigError(f"{what} must be a mapping, got {type(d).__name__}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(d) - known)
    if unknown:
        raise ConfigError(f"{what} has unknown keys {unknown}; allowed: {sorted(known)}")
    return d


def parse_overrides(items: list[str] | None, cls: type, option: str) -> dict:
    """Command-line `KEY=VALUE` items (VALUE as JSON, else the plain string) as overrides of the dataclass `cls`'s
    fields, refusing a malformed item or an unknown key by name."""
    import json

    overrides = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ConfigError(f"{option} needs KEY=VALUE, got {item!r}")
        try:
            overrides[key] = json.loads(value)
        except ValueError:
            overrides[key] = value
    return checked_config_dict(cls, overrides, option)
