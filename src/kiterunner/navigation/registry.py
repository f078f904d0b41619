"""Every navigation method by name: `make_policy(name, **config)` builds it, whatever it is, so the evaluation
harness, the demo and the command line never branch on the method."""

from __future__ import annotations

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


# name -> (builder, one line for --help and the report)
POLICIES: dict[str, tuple[Callable[..., NavigationPolicy], str]] = {
    "kiterunner": (_variant(candidates="local_planner", scoring="map"),
                   "Ours(LP+GP): Local Planner candidates scored on the Global Planner's map"),
    "kiterunner-path-head": (_variant(candidates="local_planner", scoring="map+path_head"),
                             "Ours(LP+GP) with the map score times the trained path head"),
    "lp-only": (_variant(candidates="local_planner", scoring="goal_only"),
                "Ours(LP): Local Planner candidates, the one heading best for the route (no map)"),
    "gp-only": (_variant(candidates="arc_lattice", scoring="map"),
                "Ours(GP): a fixed lattice of arcs scored on the Global Planner's map (no Local Planner)"),
}


def policy_names() -> list[str]:
    return list(POLICIES)


def make_policy(name: str, **config) -> NavigationPolicy:
    """The policy registered as `name`, configured by keyword arguments (its config's fields)."""
    if name not in POLICIES:
        raise ConfigError(f"unknown navigation method {name!r}: choose one of {', '.join(POLICIES)}")
    policy = POLICIES[name][0](**config)
    policy.name = name
    return policy
