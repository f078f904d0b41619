"""The GNM-style model: stacked context + goal channels -> MobileNet-like encoder -> waypoints and distance."""

from __future__ import annotations

import torch

from kiterunner.baselines.common import BaselineModel, ConvEncoder, mlp
from kiterunner.baselines.gnm.config import GNMConfig
from kiterunner.local_planner.model import ActionNormaliser


class GNMModel(BaselineModel):
    kind = "gnm"
    config_class = GNMConfig

    def __init__(self, config: GNMConfig, normaliser: ActionNormaliser) -> None:
        super().__init__(config, normaliser)
        c = config
        self.encoder = ConvEncoder(3 * (c.context_frames + 1), c.encoder_widths, c.encoding_dim, "mobilenet",
                                   expand=c.expand, stem_stride=c.stem_stride)
        self.action_head = mlp(c.encoding_dim, c.hidden_dim, c.horizon * 2)
        self.distance_head = mlp(c.encoding_dim, c.hidden_dim, 1)

    def encode(self, context: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """context [B, C, 3, S, S] and goal [B, 3, S, S] stacked along the channels -> [B, D]."""
        return self.encoder(torch.cat([context.flatten(1, 2), goal], dim=1))

    def losses(self, batch: dict[str, torch.Tensor], generator: torch.Generator | None = None
               ) -> dict[str, torch.Tensor]:
        actions = self.action_head(self.encode(batch["context"], batch["goal"])).view(-1, self.config.horizon, 2)
        action = torch.nn.functional.mse_loss(actions, self.normaliser.normalise(batch["waypoints"]))
        distance = self.distance_loss(self.distance_head(self.encode(batch["context"], batch["distance_goal"]))[:, 0],
                                      batch["distance"])
        return {"loss": action + self.config.distance_loss_weight * distance, "action": action, "distance": distance}

    @torch.no_grad()
    def predict_distance(self, context: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        context = context.expand(goals.shape[0], *context.shape[1:])
        return self.distance_head(self.encode(context, goals))[:, 0] * self.config.max_distance

    @torch.no_grad()
    def propose(self, context: torch.Tensor, goal: torch.Tensor, generator: torch.Generator | None = None
                ) -> torch.Tensor:
        actions = self.action_head(self.encode(context, goal)).view(-1, 1, self.config.horizon, 2)
        return self.normaliser.unnormalise(actions)
