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


def make_policy(name: str, **config) -> NavigationPolicy:
    """The policy registered as `name`, configured by keyword arguments (its config's fields)."""
    if name not in POLICIES:
        raise ConfigError(f"unknown navigation method {name!r}: choose one of {', '.join(POLICIES)}")
    policy = POLICIES[name][0](**config)
    policy.name = name
    return policy
