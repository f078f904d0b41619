"""What the three baselines share: the data fields of their configs (which frames they see, which waypoints they
predict, as the Local Planner's training samples define them), the convolutional blocks of their encoders, and one
checkpoint format (safetensors + config.json + normaliser.json, refused when missing, misshapen or non-finite)."""

from __future__ import annotations

import math
from abc import abstractmethod
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import ClassVar, Sequence

import torch
from torch import nn

from kiterunner.errors import ConfigError, checked_config_dict
from kiterunner.local_planner.config import LocalPlannerConfig
from kiterunner.local_planner.model import NORMALISER_FILE, ActionNormaliser
from kiterunner.outputs import CONFIG_FILE


def check_positive_ints(owner: object, names: Sequence[str]) -> None:
    for name in names:
        v = getattr(owner, name)
        if not isinstance(v, int) or isinstance(v, bool) or v < 1:
            raise ConfigError(f"{type(owner).__name__}.{name} must be a positive integer, got {v!r}")


def check_widths(owner: object, name: str) -> None:
    v = tuple(getattr(owner, name))
    object.__setattr__(owner, name, v)
    if not v or any(not isinstance(c, int) or isinstance(c, bool) or c < 1 for c in v):
        raise ConfigError(f"{type(owner).__name__}.{name} must be positive integers, got {v}")


@dataclass(frozen=True)
class BaselineConfig:
    """The fields every baseline has. Time is counted in dataset frames recorded at `frame_rate_hz`: the context is
    `context_size` past frames `context_stride` apart plus the current one, the prediction `horizon` waypoints
    `waypoint_stride` frames apart (the Local Planner's 8 x 2), subgoals `min_goal_steps`..`max_goal_steps` ahead;
    the temporal distance is regressed in frames, clamped at `max_distance`."""

    image_size: int = 64
    context_size: int = 5
    context_stride: int = 1
    horizon: int = 8
    waypoint_stride: int = 2
    min_goal_steps: int = 1
    max_goal_steps: int = 20
    max_distance: int = 20
    encoding_dim: int = 128
    distance_loss_weight: float = 0.5
    frame_rate_hz: float = 5.0

    def __post_init__(self) -> None:
        check_positive_ints(self, ("context_stride", "horizon", "waypoint_stride", "min_goal_steps", "max_goal_steps",
                                   "max_distance", "encoding_dim"))
        name = type(self).__name__
        if not isinstance(self.context_size, int) or isinstance(self.context_size, bool) or self.context_size < 0:
            raise ConfigError(f"{name}.context_size must be a non-negative integer, got {self.context_size!r}")
        if not isinstance(self.image_size, int) or not 16 <= self.image_size <= 256:
            raise ConfigError(f"{name}.image_size must be an integer within 16-256, got {self.image_size!r}")
        if self.min_goal_steps > self.max_goal_steps:
            raise ConfigError(f"{name}.min_goal_steps {self.min_goal_steps} exceeds max_goal_steps {self.max_goal_steps}")
        if not (isinstance(self.distance_loss_weight, (int, float)) and 0 < self.distance_loss_weight < 100):
            raise ConfigError(f"{name}.distance_loss_weight must be within (0, 100), got {self.distance_loss_weight!r}")
        if not (isinstance(self.frame_rate_hz, (int, float)) and math.isfinite(self.frame_rate_hz)
                and 0.1 <= self.frame_rate_hz <= 100.0):
            raise ConfigError(f"{name}.frame_rate_hz must be within 0.1-100 Hz, got {self.frame_rate_hz!r}")

    @property
    def context_frames(self) -> int:
        return self.context_size + 1

    @property
    def frame_period_s(self) -> float:
        return 1.0 / self.frame_rate_hz

    def sample_config(self) -> LocalPlannerConfig:
        """The Local Planner config whose training samples (`local_planner.data.SampleBuilder`) are this model's:
        the same frames, subgoals, waypoints and distances (the LP's architecture fields are not used)."""
        return LocalPlannerConfig(
            image_size=self.image_size, context_size=self.context_size, context_stride=self.context_stride,
            horizon=self.horizon, waypoint_stride=self.waypoint_stride, min_goal_steps=self.min_goal_steps,
            max_goal_steps=self.max_goal_steps, max_distance=self.max_distance,
            # only a goal-masked policy (NoMaD) has a share of samples whose goal is masked
            goal_mask_prob=getattr(self, "goal_mask_prob", 0.0),
            frame_rate_hz=self.frame_rate_hz, unet_dims=(8,), unet_groups=8)

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: dict) -> "BaselineConfig":
        checked_config_dict(cls, d, f"a {cls.__name__} (from a checkpoint of another method or version?)")
        try:
            return cls(**d)
        except TypeError as exc:
            raise ConfigError(f"bad {cls.__name__}: {exc}") from None


# ----------------------------------------------------------------------------- convolutional blocks


def _norm(channels: int) -> nn.GroupNorm:
    # GroupNorm rather than the published BatchNorm: the deployed policy sees batches of one and lockstep batches
    # of any size, and a checkpoint without running statistics is plain weights.
    return nn.GroupNorm(math.gcd(channels, 8), channels)


class InvertedResidual(nn.Module):
    """MobileNetV2's block: 1x1 expansion, 3x3 depthwise convolution (stride 1 or 2), 1x1 linear projection, a
    residual connection where the shape allows; `squeeze_excite` adds EfficientNet's channel attention (MBConv)."""

    def __init__(self, c_in: int, c_out: int, stride: int, expand: int, squeeze_excite: bool, act: type[nn.Module]
                 ) -> None:
        super().__init__()
        hidden = c_in * expand
        layers: list[nn.Module] = []
        if expand != 1:
            layers += [nn.Conv2d(c_in, hidden, 1, bias=False), _norm(hidden), act()]
        layers += [nn.Conv2d(hidden, hidden, 3, stride=stride, padding=1, groups=hidden, bias=False), _norm(hidden),
                   act()]
        self.expand_depthwise = nn.Sequential(*layers)
        squeeze = max(4, c_in // 4)
        self.excite = (nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Conv2d(hidden, squeeze, 1), act(),
                                     nn.Conv2d(squeeze, hidden, 1), nn.Sigmoid()) if squeeze_excite else None)
        self.project = nn.Sequential(nn.Conv2d(hidden, c_out, 1, bias=False), _norm(c_out))
        self.residual = stride == 1 and c_in == c_out

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.expand_depthwise(x)
        if self.excite is not None:
            h = h * self.excite(h)
        h = self.project(h)
        return x + h if self.residual else h


class ConvEncoder(nn.Module):
    """A stride-2 stem, then per width one stride-2 inverted-residual block followed by `repeats - 1` stride-1
    ones, global average pooling and a linear projection to `out_dim`. `style="mobilenet"`: ReLU6, no
    squeeze-excitation (MobileNetV2); `style="efficientnet"`: SiLU with squeeze-excitation (EfficientNet's MBConv)."""

    def __init__(self, in_channels: int, widths: Sequence[int], out_dim: int, style: str, expand: int = 4,
                 repeats: int = 1, stem_stride: int = 2) -> None:
        super().__init__()
        if style not in ("mobilenet", "efficientnet"):
            raise ConfigError(f"encoder style must be 'mobilenet' or 'efficientnet', got {style!r}")
        act = nn.ReLU6 if style == "mobilenet" else nn.SiLU
        se = style == "efficientnet"
        stem = widths[0]
        layers: list[nn.Module] = [nn.Conv2d(in_channels, stem, stem_stride + 1, stride=stem_stride, padding=1,
                                             bias=False), _norm(stem), act()]
        c = stem
        for w in widths[1:]:
            layers.append(InvertedResidual(c, w, 2, expand, se, act))
            layers += [InvertedResidual(w, w, 1, expand, se, act) for _ in range(repeats - 1)]
            c = w
        self.features = nn.Sequential(*layers)
        self.project = nn.Linear(c, out_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.project(self.features(x * 2.0 - 1.0).mean(dim=(2, 3)))


@dataclass(frozen=True)
class TokenConfig(BaselineConfig):
    """ViNT's and NoMaD's encoder: an MBConv tokeniser of each context frame and of current||goal (widths per
    stage, expansion, stem stride), a transformer over the tokens, MLP heads of `hidden_dim`."""

    encoder_widths: tuple[int, ...] = (16, 32, 64, 128)
    expand: int = 2
    stem_stride: int = 4  # a 4x4 patchify stem: the 64x64 frames are tokenised at 16x16 and below (CPU cost)
    transformer_layers: int = 2
    transformer_heads: int = 4
    hidden_dim: int = 256

    def __post_init__(self) -> None:
        super().__post_init__()
        check_widths(self, "encoder_widths")
        check_positive_ints(self, ("expand", "stem_stride", "transformer_layers", "transformer_heads", "hidden_dim"))
        if self.encoding_dim % self.transformer_heads:
            raise ConfigError(f"{type(self).__name__}.encoding_dim {self.encoding_dim} must be divisible by "
                              f"transformer_heads {self.transformer_heads}")


class TokenTransformer(nn.Module):
    """Tokens of the context frames and of current||goal (EfficientNet-like), position embeddings, a transformer."""

    def __init__(self, c: TokenConfig) -> None:
        super().__init__()
        d = c.encoding_dim
        self.frame_tokeniser = ConvEncoder(3, c.encoder_widths, d, "efficientnet", c.expand, stem_stride=c.stem_stride)
        self.goal_tokeniser = ConvEncoder(6, c.encoder_widths, d, "efficientnet", c.expand, stem_stride=c.stem_stride)
        self.positions = nn.Parameter(torch.randn(c.context_frames + 1, d) * 0.02)
        layer = nn.TransformerEncoderLayer(d, c.transformer_heads, dim_feedforward=4 * d, dropout=0.0,
                                           activation="gelu", batch_first=True, norm_first=True)
        self.transformer = nn.TransformerEncoder(layer, c.transformer_layers, enable_nested_tensor=False)

    def frame_tokens(self, context: torch.Tensor) -> torch.Tensor:
        """[B, C, 3, S, S] -> [B, C, D] (computed once, shared by the action and the distance goals)."""
        b, n = context.shape[:2]
        return self.frame_tokeniser(context.flatten(0, 1)).view(b, n, -1)

    def forward(self, frames: torch.Tensor, current: torch.Tensor, goal: torch.Tensor,
                ignore: torch.Tensor | None = None) -> torch.Tensor:
        """Frame tokens [B, C, D], current and goal frames [B, 3, S, S] -> output tokens [B, C + 1, D] (the goal's
        last); `ignore` [B, C + 1] masks tokens out of attention."""
        goal_tok = self.goal_tokeniser(torch.cat([current, goal], dim=1))
        tokens = torch.cat([frames, goal_tok[:, None]], dim=1) + self.positions
        return self.transformer(tokens, src_key_padding_mask=ignore)

    def context_for(self, context: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Frame tokens and current frame of one context [1, C, 3, S, S] for k goals (tokenised once)."""
        return self.frame_tokens(context).expand(k, -1, -1), context[:, -1].expand(k, *context.shape[2:])


def mlp(d_in: int, hidden: int, d_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(d_in, hidden), nn.SiLU(), nn.Linear(hidden, hidden), nn.SiLU(),
                         nn.Linear(hidden, d_out))


# ----------------------------------------------------------------------------- the models' common interface


class BaselineModel(nn.Module):
    """A baseline's network with the action normaliser of its training data. Subclasses set `kind`, `config_class`
    and implement `losses`, `predict_distance` and `propose`."""

    kind: ClassVar[str]
    config_class: ClassVar[type[BaselineConfig]]
    samples: ClassVar[bool] = False  # a diffusion model: it samples trajectories and trains on noise levels

    def __init__(self, config: BaselineConfig, normaliser: ActionNormaliser) -> None:
        super().__init__()
        if not isinstance(config, self.config_class):
            raise ConfigError(f"{type(self).__name__} needs a {self.config_class.__name__}, got {type(config).__name__}")
        self.config = config
        self.normaliser = normaliser

    @abstractmethod
    def losses(self, batch: dict[str, torch.Tensor], generator: torch.Generator | None = None
               ) -> dict[str, torch.Tensor]:
        """{"loss", "action", "distance"} on a `SampleBuilder` batch (a diffusion model, `samples`, also takes
        `noise_draws`: noise levels drawn per encoding)."""

    @abstractmethod
    def predict_distance(self, context: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        """Temporal distance in frames [K] of goals [K,3,S,S] from contexts [K,C,3,S,S] (or one, [1,C,3,S,S])."""

    @abstractmethod
    def propose(self, context: torch.Tensor, goal: torch.Tensor,
                generator: torch.Generator | Sequence[torch.Generator] | None = None
                ) -> torch.Tensor:
        """Trajectories [B, K, H, 2] in metres (robot frame) towards goals [B,3,S,S] from contexts [B,C,3,S,S]
        (a sampling model takes its sampler's settings as further keywords)."""

    def distance_loss(self, predicted: torch.Tensor, frames: torch.Tensor) -> torch.Tensor:
        """MSE of the predicted distance, both in units of `max_distance` frames (clamped there)."""
        target = frames.clamp(0, self.config.max_distance).float() / self.config.max_distance
        return torch.nn.functional.mse_loss(predicted, target)

    # --- checkpoints -------------------------------------------------------------------------------------------

    def save_pretrained(self, directory: str | Path, dtype: torch.dtype = torch.float32) -> Path:
        """Write model.safetensors, config.json and normaliser.json into `directory` (each atomically)."""
        from kiterunner.outputs import write_checkpoint

        tensors = {k: v.detach().to(dtype) for k, v in self.state_dict().items()}
        return write_checkpoint(directory, tensors, {"format": "pt", "kind": f"kiterunner-baseline-{self.kind}"},
                                {CONFIG_FILE: self.config.to_dict(), NORMALISER_FILE: self.normaliser.to_dict()})

    @classmethod
    def from_pretrained(cls, directory: str | Path) -> "BaselineModel":
        """Load a checkpoint folder; refuse one with missing or unreadable files, another method's or another
        configuration's tensors, or non-finite weights."""
        from kiterunner.outputs import load_into, read_model_checkpoint

        what = f"{cls.kind} checkpoint"
        config, (stats,), tensors = read_model_checkpoint(directory, cls.config_class, (NORMALISER_FILE,),
                                                          f"kiterunner-baseline-{cls.kind}", what)
        return load_into(cls(config, ActionNormaliser.from_dict(stats)), tensors, f"{what} {directory}")

    def parameter_count(self) -> int:
        return sum(p.numel() for p in self.parameters())
