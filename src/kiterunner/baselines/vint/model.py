"""The ViNT-style model: EfficientNet-like tokens of every context frame and of current||goal, a transformer over
them, the flattened output through MLPs to waypoints and temporal distance."""

from __future__ import annotations

import torch
from torch import nn

from kiterunner.baselines.common import BaselineModel, TokenTransformer, mlp
from kiterunner.baselines.vint.config import ViNTConfig
from kiterunner.local_planner.model import ActionNormaliser


class ViNTModel(BaselineModel):
    kind = "vint"
    config_class = ViNTConfig

    def __init__(self, config: ViNTConfig, normaliser: ActionNormaliser) -> None:
        super().__init__(config, normaliser)
        c = config
        self.encoder = TokenTransformer(c)
        self.decoder = nn.Sequential(nn.Linear((c.context_frames + 1) * c.encoding_dim, c.hidden_dim), nn.SiLU())
        self.action_head = mlp(c.hidden_dim, c.hidden_dim, c.horizon * 2)
        self.distance_head = mlp(c.hidden_dim, c.hidden_dim, 1)

    def decode(self, frames: torch.Tensor, current: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Frame tokens [B, C, D], current and goal frames -> the decoder's features [B, hidden]."""
        return self.decoder(self.encoder(frames, current, goal).flatten(1))

    def losses(self, batch: dict[str, torch.Tensor], generator: torch.Generator | None = None
               ) -> dict[str, torch.Tensor]:
        frames, current = self.encoder.frame_tokens(batch["context"]), batch["context"][:, -1]
        actions = self.action_head(self.decode(frames, current, batch["goal"])).view(-1, self.config.horizon, 2)
        action = torch.nn.functional.mse_loss(actions, self.normaliser.normalise(batch["waypoints"]))
        dist = self.distance_head(self.decode(frames, current, batch["distance_goal"]))[:, 0]
        distance = self.distance_loss(dist, batch["distance"])
        return {"loss": action + self.config.distance_loss_weight * distance, "action": action, "distance": distance}

    @torch.no_grad()
    def predict_distance(self, context: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        frames, current = self.encoder.context_for(context, goals.shape[0])
        return self.distance_head(self.decode(frames, current, goals))[:, 0] * self.config.max_distance

    @torch.no_grad()
    def propose(self, context: torch.Tensor, goal: torch.Tensor, generator: torch.Generator | None = None
                ) -> torch.Tensor:
        features = self.decode(self.encoder.frame_tokens(context), context[:, -1], goal)
        return self.normaliser.unnormalise(self.action_head(features).view(-1, 1, self.config.horizon, 2))
