"""The NoMaD-style model: a goal-masked transformer encoder over context and current||goal tokens, a diffusion
noise predictor over the waypoint sequence, and a temporal-distance head."""

from __future__ import annotations

from typing import Sequence

import torch
from torch.nn import functional as F

from kiterunner.baselines.common import BaselineModel, TokenTransformer, mlp
from kiterunner.baselines.nomad.config import NoMaDConfig
from kiterunner.errors import ConfigError
from kiterunner.local_planner.model import ActionNormaliser, ConditionalUnet1d, denoise, make_scheduler


class NoMaDModel(BaselineModel):
    kind = "nomad"
    config_class = NoMaDConfig
    samples = True

    def __init__(self, config: NoMaDConfig, normaliser: ActionNormaliser) -> None:
        super().__init__(config, normaliser)
        c = config
        self.encoder = TokenTransformer(c)
        self.noise_net = ConditionalUnet1d(c.unet_config())
        self.distance_head = mlp(c.encoding_dim, c.hidden_dim, 1)
        self.train_scheduler = make_scheduler(c.unet_config(), "ddpm")

    def encode(self, frames: torch.Tensor, current: torch.Tensor, goal: torch.Tensor, goal_mask: torch.Tensor
               ) -> torch.Tensor:
        """Frame tokens [B, C, D], current [B,3,S,S], goal [B,3,S,S], goal_mask [B] (True: explore, the goal token
        is masked out of attention and of the average) -> the conditioning [B, D]."""
        ignore = torch.zeros((len(frames), frames.shape[1] + 1), dtype=torch.bool)
        ignore[:, -1] = goal_mask
        out = self.encoder(frames, current, goal, ignore)
        keep = (~ignore).float()[:, :, None]
        return (out * keep).sum(dim=1) / keep.sum(dim=1)

    def losses(self, batch: dict[str, torch.Tensor], generator: torch.Generator | None = None,
               noise_draws: int = 1) -> dict[str, torch.Tensor]:
        """Noise-prediction MSE (each encoding reused for `noise_draws` noise levels, as the Local Planner trains)
        and the distance MSE with the goal unmasked."""
        frames, current = self.encoder.frame_tokens(batch["context"]), batch["context"][:, -1]
        cond = self.encode(frames, current, batch["goal"], batch["goal_mask"]).repeat(noise_draws, 1)
        actions = self.normaliser.normalise(batch["waypoints"]).repeat(noise_draws, 1, 1)
        noise = torch.randn(actions.shape, generator=generator)
        steps = torch.randint(0, self.config.diffusion_train_steps, (actions.shape[0],), generator=generator)
        action = F.mse_loss(self.noise_net(self.train_scheduler.add_noise(actions, noise, steps), steps, cond), noise)
        unmasked = torch.zeros(len(current), dtype=torch.bool)
        dist = self.distance_head(self.encode(frames, current, batch["distance_goal"], unmasked))[:, 0]
        distance = self.distance_loss(dist, batch["distance"])
        return {"loss": action + self.config.distance_loss_weight * distance, "action": action, "distance": distance}

    @torch.no_grad()
    def predict_distance(self, context: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        frames, current = self.encoder.context_for(context, goals.shape[0])
        enc = self.encode(frames, current, goals, torch.zeros(len(goals), dtype=torch.bool))
        return self.distance_head(enc)[:, 0] * self.config.max_distance

    @torch.no_grad()
    def propose(self, context: torch.Tensor, goal: torch.Tensor | None,
                generator: torch.Generator | Sequence[torch.Generator] | None = None,
                num_samples: int = 8, sampler: str = "ddpm", steps: int | None = None) -> torch.Tensor:
        """`num_samples` denoised trajectories per context [B, n, H, 2] (metres); goal None explores."""
        c = self.config
        if num_samples < 1:
            raise ConfigError(f"num_samples must be at least 1, got {num_samples}")
        steps = c.diffusion_train_steps if steps is None else int(steps)
        if not 1 <= steps <= c.diffusion_train_steps:
            raise ConfigError(f"denoising steps must be within 1..{c.diffusion_train_steps}, got {steps}")
        b = context.shape[0]
        explore = goal is None
        goal = torch.zeros_like(context[:, -1]) if explore else goal
        cond = self.encode(self.encoder.frame_tokens(context), context[:, -1], goal, torch.full((b,), explore))
        x = denoise(self.noise_net, make_scheduler(c.unet_config(), sampler), steps,
                    cond.repeat_interleave(num_samples, dim=0), num_samples, c.horizon, generator)
        return self.normaliser.unnormalise(x).view(b, num_samples, c.horizon, 2)
