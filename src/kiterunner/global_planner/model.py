"""The traversability U-Net with its path head, the focal loss, and checkpoint I/O (safetensors + config.json)."""

from __future__ import annotations

import math
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from kiterunner.errors import CheckpointError, ConfigError
from kiterunner.global_planner.config import GlobalPlannerConfig
from kiterunner.outputs import CONFIG_FILE

STATS_FILE = "stats.json"


def focal_loss(p: torch.Tensor, target: torch.Tensor, lam: float = 3.0, gamma: float = 2.0) -> torch.Tensor:
    """Per-element focal loss of probabilities p against binary targets:
    -lam (1-p)^gamma log p where target = 1 and -lam p^gamma log(1-p) where target = 0 (no reduction)."""
    eps = 1e-6
    p = p.clamp(eps, 1.0 - eps)
    pos = -lam * (1.0 - p) ** gamma * torch.log(p)
    neg = -lam * p ** gamma * torch.log1p(-p)
    return torch.where(target > 0.5, pos, neg)


def focal_loss_logits(logits: torch.Tensor, target: torch.Tensor, lam: float, gamma: float) -> torch.Tensor:
    """focal_loss computed from logits, with log-sigmoid for numerical stability."""
    p = torch.sigmoid(logits)
    pos = -lam * (1.0 - p) ** gamma * F.logsigmoid(logits)
    neg = -lam * p ** gamma * F.logsigmoid(-logits)
    return torch.where(target > 0.5, pos, neg)


def checked_input_stats(stats: object) -> dict:
    """`stats` itself, after checking it holds the input normalisation: 'mean' and 'std' of the three colour
    bands, finite, std > 0 (a zero or non-finite std would turn every input into NaN or infinity)."""
    if not isinstance(stats, dict) or not {"mean", "std"} <= set(stats):
        raise ConfigError("the input stats need the colour normalisation 'mean' and 'std'")
    for name in ("mean", "std"):
        value = stats[name]
        if not isinstance(value, list) or len(value) != 3 or any(
                isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in value):
            raise ConfigError(f"input stats '{name}' must be 3 finite numbers (one per colour band), got {value!r}")
    if any(v <= 0 for v in stats["std"]):
        raise ConfigError(f"input stats 'std' must be > 0, got {stats['std']!r}")
    return stats


class _ConvBlock(nn.Sequential):
    def __init__(self, cin: int, cout: int) -> None:
        super().__init__(
            nn.Conv2d(cin, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
            nn.Conv2d(cout, cout, 3, padding=1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True),
        )


class TraversabilityUNet(nn.Module):
    """Orthophoto tile (RGB normalised + valid mask, [B,4,H,W] at config.resolution_m) -> traversability logits
    [B,1,H,W] and decoder features [B,C,H,W]; `path_logits` scores candidates from those features.

    BatchNorm (not GroupNorm) keeps the eval-mode network a local operator, so tiles of a large map agree with a
    whole-map pass away from the tile borders."""

    def __init__(self, config: GlobalPlannerConfig) -> None:
        super().__init__()
        self.config = config
        widths = [config.base_channels * 2**i for i in range(config.levels)]
        self.encoders = nn.ModuleList()
        cin = config.in_channels
        for w in widths:
            self.encoders.append(_ConvBlock(cin, w))
            cin = w
        self.ups = nn.ModuleList()
        self.decoders = nn.ModuleList()
        for w_skip, w_deep in zip(reversed(widths[:-1]), reversed(widths[1:])):
            self.ups.append(nn.ConvTranspose2d(w_deep, w_skip, 2, stride=2))
            self.decoders.append(_ConvBlock(2 * w_skip, w_skip))
        self.head = nn.Conv2d(widths[0], 1, 1)
        n = config.num_waypoints
        self.path_mlp = nn.Sequential(
            nn.Linear(n * (widths[0] + 1 + 2), config.path_hidden), nn.ReLU(inplace=True),
            nn.Linear(config.path_hidden, config.path_hidden), nn.ReLU(inplace=True),
            nn.Linear(config.path_hidden, 1),
        )

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mult = 2 ** (self.config.levels - 1)
        if x.shape[-1] % mult or x.shape[-2] % mult:
            raise ValueError(f"input size {tuple(x.shape[-2:])} must be a multiple of {mult}")
        skips = []
        for i, enc in enumerate(self.encoders):
            x = enc(x if i == 0 else F.max_pool2d(x, 2))
            skips.append(x)
        x = skips.pop()
        for up, dec in zip(self.ups, self.decoders):
            x = dec(torch.cat([up(x), skips.pop()], dim=1))
        return self.head(x), x

    def path_logits(self, features: torch.Tensor, logits: torch.Tensor, waypoints_px: torch.Tensor,
                    waypoints_robot_m: torch.Tensor, batch_index: torch.Tensor) -> torch.Tensor:
        """One logit per candidate.

        features/logits: forward() outputs [B,C,H,W]/[B,1,H,W]; waypoints_px: [K,N,2] (col, row) continuous model
        pixels (pixel centres at +0.5) in the tile of batch item batch_index[K]; waypoints_robot_m: [K,N,2] the same
        waypoints in the robot frame (x forward, y left, metres). The decoder features and the map's own logit are
        sampled bilinearly at each waypoint, joined with the normalised robot-frame coordinates, and the MLP maps
        the concatenation over all N waypoints to the candidate's logit."""
        _, _, h, w = features.shape
        grid = torch.stack([waypoints_px[..., 0] / w * 2 - 1, waypoints_px[..., 1] / h * 2 - 1], dim=-1)
        maps = torch.cat([features, logits], dim=1)
        sampled = maps.new_zeros(grid.shape[0], grid.shape[1], maps.shape[1])
        for b in torch.unique(batch_index).tolist():  # per tile: never copies a feature map per candidate
            sel = batch_index == b
            got = F.grid_sample(maps[b:b + 1], grid[sel][None], mode="bilinear", padding_mode="zeros",
                                align_corners=False)  # [1, C+1, k, N]
            sampled[sel] = got[0].permute(1, 2, 0)
        coords = waypoints_robot_m / self.config.coord_scale_m
        return self.path_mlp(torch.cat([sampled, coords], dim=-1).flatten(1))[:, 0]

    # --- checkpoints -------------------------------------------------------------------------------------------

    def save_pretrained(self, directory: str | Path, stats: dict, *, fp16: bool = False) -> Path:
        """Write model.safetensors, config.json and stats.json (input normalisation) into `directory` (each
        atomically)."""
        from kiterunner.outputs import write_checkpoint

        tensors = {k: v.half() if fp16 and v.is_floating_point() else v for k, v in self.state_dict().items()}
        return write_checkpoint(directory, tensors, {"format": "pt", "kind": "kiterunner-global-planner"},
                                {CONFIG_FILE: self.config.to_dict(), STATS_FILE: stats})

    @classmethod
    def from_pretrained(cls, directory: str | Path,
                        expected_config: GlobalPlannerConfig | None = None) -> tuple[TraversabilityUNet, dict]:
        """Load (model in eval mode, stats). `expected_config`: refuse a checkpoint whose
        architecture differs from it (as `LocalPlanner.from_pretrained`)."""
        from kiterunner.outputs import load_into, read_model_checkpoint

        directory = Path(directory)
        config, (stats,), tensors = read_model_checkpoint(directory, GlobalPlannerConfig, (STATS_FILE,),
                                                          "kiterunner-global-planner", "Global Planner checkpoint")
        try:
            stats = checked_input_stats(stats)
        except ConfigError as exc:
            raise CheckpointError(f"{directory / STATS_FILE}: {exc}") from None
        if expected_config is not None:
            diff = [k for k in GlobalPlannerConfig.ARCHITECTURE
                    if getattr(expected_config, k) != getattr(config, k)]
            if diff:
                raise CheckpointError(f"{directory} was made for another configuration: {', '.join(diff)} differ")
        model = load_into(cls(config), tensors, f"Global Planner checkpoint {directory}")
        return model, stats
