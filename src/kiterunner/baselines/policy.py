"""The baselines as navigation policies: the route following every method shares (`navigation.base`), with the
same language module (the VLP route gives the subgoal images and positions), localised along the route by the
baseline's OWN temporal-distance head, and no map. The planner is the baseline's network on images only: GNM and
ViNT regress one trajectory, which is driven; NoMaD samples `num_samples` (8) and drives the first of them, as its
deployment does (the samples are not scored: that is what KiteRunner's Global Planner adds)."""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields, replace
from typing import Sequence

import numpy as np
import torch

from kiterunner.baselines import METHODS, default_weights, model_class
from kiterunner.baselines.common import BaselineModel
from kiterunner.errors import CheckpointError, ConfigError
from kiterunner.navigation.base import FollowingConfig, RouteFollowingPolicy, check_sampler, sampler_steps

# Which of NoMaD's samples is driven: its deployment executes the first one.
EXECUTED_SAMPLE = 0


@dataclass(frozen=True)
class BaselinePolicyConfig(FollowingConfig):
    """GNM and ViNT: the route following and the checkpoint folder (None: the shipped weights)."""

    checkpoint: str | None = None


@dataclass(frozen=True)
class NoMaDPolicyConfig(BaselinePolicyConfig):
    """NoMaD adds its sampler: DDPM over its full (10-step) schedule by default, as its deployment does."""

    sampler: str = "ddpm"
    denoising_steps: int | None = None
    num_samples: int = 8

    def __post_init__(self) -> None:
        super().__post_init__()
        check_sampler("NoMaDPolicyConfig", self.sampler, self.denoising_steps)
        if not isinstance(self.num_samples, int) or isinstance(self.num_samples, bool) or self.num_samples < 1:
            raise ConfigError(f"NoMaDPolicyConfig.num_samples must be a positive integer, got {self.num_samples!r}")


@functools.lru_cache(maxsize=6)
def load_baseline(method: str, path: str | None) -> BaselineModel:
    """A baseline's checkpoint (the shipped one when path is None), loaded once per process."""
    folder = default_weights(method) if path is None else path
    try:
        return model_class(method).from_pretrained(folder)
    except CheckpointError as exc:
        if path is None:
            raise CheckpointError(f"{exc}; train and export it with `kiterunner baseline train --method {method} "
                                  f"... --export {folder}`") from None
        raise


class BaselinePlanner:
    """A baseline's network as the shared policy's planner (`navigation.base.Planner`): images only."""

    def __init__(self, model: BaselineModel, **sampling) -> None:
        self.model = model
        c = model.config
        self.image_size, self.context_frames, self.context_stride = c.image_size, c.context_frames, c.context_stride
        self.frame_period_s = c.frame_period_s
        self.batch_key = (id(model), tuple(sorted(sampling.items())))
        self.sampling = sampling

    def localisation(self, offsets: Sequence[tuple[float, float, float] | None]) -> None:
        return None  # the baselines see images only, no GPS offsets

    def predict_distance(self, context: torch.Tensor, goals: torch.Tensor,
                         localisation: torch.Tensor | None) -> torch.Tensor:
        return self.model.predict_distance(context, goals)

    def propose(self, context: torch.Tensor, goal: torch.Tensor, localisation: torch.Tensor | None,
                generator: Sequence[torch.Generator]) -> np.ndarray:
        return self.model.propose(context, goal, generator, **self.sampling).numpy()


class BaselinePolicy(RouteFollowingPolicy):
    """GNM, ViNT or NoMaD on the shared route following (see the module docstring)."""

    def __init__(self, method: str, config: BaselinePolicyConfig | None = None, **overrides) -> None:
        if method not in METHODS:
            raise ConfigError(f"unknown baseline {method!r}: choose one of {', '.join(METHODS)}")
        config_class = NoMaDPolicyConfig if method == "nomad" else BaselinePolicyConfig
        cfg = config or config_class()
        if not isinstance(cfg, config_class):
            raise ConfigError(f"the {method} policy needs a {config_class.__name__}, got {type(cfg).__name__}")
        unknown = sorted(set(overrides) - {f.name for f in fields(config_class)})
        if unknown:
            raise ConfigError(f"the {method} policy has no settings {unknown}")
        cfg = replace(cfg, **overrides) if overrides else cfg
        model = load_baseline(method, cfg.checkpoint)
        sampling = ({"num_samples": cfg.num_samples, "sampler": cfg.sampler,
                     "steps": sampler_steps(cfg.sampler, cfg.denoising_steps)} if method == "nomad" else {})
        super().__init__(cfg, BaselinePlanner(model, **sampling))
        self.method = method
        self.name = method

    def _choose(self, candidates: np.ndarray) -> None:
        self._track(candidates[EXECUTED_SAMPLE])
        self._info.update(candidates=np.asarray(candidates), chosen=EXECUTED_SAMPLE)
