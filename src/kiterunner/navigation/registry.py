"""Every navigation method by name: `make_policy(name, **config)` builds it, whatever it is, so the evaluation
harness, the demo and the command line never branch on the method.

A name may also set some of its method's config fields, `name[field=value;field=value]` (values are Python
literals: numbers, True / False, None, quoted strings), so one run of the harness compares a method with itself
under another setting, trial for trial (`kiterunner eval --methods 'kiterunner,kiterunner[plan_period_s=0.8]'`).
A nested config's field is set as `follower.arrive_m=2.5`."""

from __future__ import annotations

import ast
import re
from typing import Callable

from kiterunner.errors import ConfigError
from kiterunner.navigation.policy import NavigationPolicy


def _kiterunner(**overrides) -> NavigationPolicy:
    from kiterunner.navigation.kiterunner import KiteRunnerPolicy

    return KiteRunnerPolicy(**overrides)


def _variant(**fixed) -> Callable[..., NavigationPolicy]:
    def build(**overrides) -> NavigationPolicy:
        clash = sorted(set(fixed) & set(overrides))
        if clash:
            raise ConfigError(f"{clash} define this method and cannot be overridden")
        return _kiterunner(**fixed, **overrides)

    return build


# The diffusion sampler's settings: the harness gives every method the same overrides, and a method that regresses
# its trajectory (GNM, ViNT) has no sampler for them to set, so they do not concern it.
SAMPLER_SETTINGS = ("sampler", "denoising_steps")


def _baseline(method: str, samples: bool) -> Callable[..., NavigationPolicy]:
    def build(**overrides) -> NavigationPolicy:
        from kiterunner.baselines.policy import BaselinePolicy

        if not samples:
            overrides = {k: v for k, v in overrides.items() if k not in SAMPLER_SETTINGS}
        return BaselinePolicy(method, **overrides)

    return build


# name -> (builder, one line for --help and the report)
POLICIES: dict[str, tuple[Callable[..., NavigationPolicy], str]] = {
    "kiterunner": (_variant(candidates="local_planner", scoring="map"),
                   "Ours(LP+GP): Local Planner candidates scored on the Global Planner's map"),
    "kiterunner-path-head": (_variant(candidates="local_planner", scoring="map+path_head"),
                             "Ours(LP+GP) with the map score times the trained path head"),
    "kiterunner-lattice": (_variant(candidates="local_planner+arc_lattice", scoring="map"),
                           "Ours(LP+GP) with the arc lattice beside the Local Planner's candidates, all on the map"),
    "kiterunner-clearance": (_variant(candidates="local_planner", scoring="map", camera_gate=True),
                             "Ours(LP+GP) with the camera clearance gate and the arc lattice behind it"),
    "lp-only": (_variant(candidates="local_planner", scoring="goal_only"),
                "Ours(LP): Local Planner candidates, the one heading best for the route (no map)"),
    "gp-only": (_variant(candidates="arc_lattice", scoring="map"),
                "Ours(GP): a fixed lattice of arcs scored on the Global Planner's map (no Local Planner)"),
    "vint": (_baseline("vint", samples=False),
             "ViNT: EfficientNet-like tokens and a transformer regress the trajectory to the subgoal image (no map)"),
    "gnm": (_baseline("gnm", samples=False),
            "GNM: a MobileNet-like encoder of stacked context and subgoal images regresses the trajectory (no map)"),
    "nomad": (_baseline("nomad", samples=True),
              "NoMaD: goal-masked diffusion on images only, 8 samples, the first one driven (no map)"),
}


def policy_names() -> list[str]:
    return list(POLICIES)


_SPEC = re.compile(r"^([a-z0-9-]+)(?:\[(.*)\])?$", re.S)
_FIELD = re.compile(r"^[a-z_][a-z0-9_]*(\.[a-z_][a-z0-9_]*)?$")


def parse_method(spec: str) -> tuple[str, dict]:
    """'name' or 'name[field=value;...]' -> (the registered name, the config fields it sets, nested ones as
    {'follower': {'arrive_m': 2.5}}). ConfigError names what is wrong with a malformed spec."""
    m = _SPEC.match(spec.strip()) if isinstance(spec, str) else None
    if m is None:
        raise ConfigError(f"method {spec!r} is not a name or name[field=value;...]")
    name, body = m.group(1), m.group(2)
    if name not in POLICIES:
        raise ConfigError(f"unknown navigation method {name!r}: choose one of {', '.join(POLICIES)}")
    fields: dict = {}
    for item in ([] if body is None else [x for x in body.split(";") if x.strip()]):
        key, eq, text = item.partition("=")
        key = key.strip()
        if not eq or not _FIELD.match(key):
            raise ConfigError(f"method {spec!r}: {item.strip()!r} is not field=value")
        try:
            value = ast.literal_eval(text.strip())
        except (ValueError, SyntaxError):
            raise ConfigError(f"method {spec!r}: the value of {key} ({text.strip()!r}) is not a Python literal "
                              "(a number, True, False, None or a quoted string)") from None
        outer, _, inner = key.partition(".")
        target = fields.setdefault(outer, {}) if inner else fields
        if not isinstance(target, dict) or (inner or key) in target:
            raise ConfigError(f"method {spec!r} sets {key} twice")
        target[inner or key] = value
    if body is not None and not fields:
        raise ConfigError(f"method {spec!r} sets no field between its brackets")
    return name, fields


def make_policy(name: str, **config) -> NavigationPolicy:
    """The policy registered as `name` (or a `name[field=value;...]` spec, whose fields win over `config`),
    configured by keyword arguments (its config's fields); its `name` is the spec as given."""
    base, fields = parse_method(name)
    merged = dict(config)
    for key, value in fields.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            value = {**merged[key], **value}
        merged[key] = value
    try:
        policy = POLICIES[base][0](**merged)
    except TypeError as e:
        if "unexpected keyword argument" not in str(e):
            raise
        raise ConfigError(f"method {name!r} has no such config field: {e}") from None
    policy.name = name.strip()
    return policy
