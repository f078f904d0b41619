"""The diffusion Local Planner: a NoMaD-style observation/goal encoder with a goal-mask token and localisation
features, a FiLM-conditioned 1-D temporal U-Net noise predictor, a temporal-distance head, DDPM/DDIM sampling
(diffusers) and the action normaliser, all saved together in one checkpoint folder."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from kiterunner.errors import CheckpointError, ConfigError
from kiterunner.local_planner.config import LocalPlannerConfig
from kiterunner.outputs import CONFIG_FILE

NORMALISER_FILE = "normaliser.json"  # the ActionNormaliser beside a checkpoint's weights
# (dx, dy) of the subgoal in the robot frame (x forward, y left), cos/sin of its relative heading, fix valid flag.
LOCALISATION_DIM = 5


# ----------------------------------------------------------------------------- normalisation


@dataclass(frozen=True)
class ActionNormaliser:
    """Waypoints (metres, robot frame) <-> the model's action space.

    Waypoints become per-step displacements, divided by the dataset's metric_waypoint_spacing (so datasets driven at
    different speeds share one scale, as in GNM/NoMaD), then mapped per axis from [delta_min, delta_max] to [-1, 1]."""

    metric_waypoint_spacing: float
    delta_min: tuple[float, float]
    delta_max: tuple[float, float]

    def __post_init__(self) -> None:
        if not (math.isfinite(self.metric_waypoint_spacing) and self.metric_waypoint_spacing > 0):
            raise ConfigError(f"metric_waypoint_spacing must be positive, got {self.metric_waypoint_spacing}")
        lo, hi = np.asarray(self.delta_min, float), np.asarray(self.delta_max, float)
        if lo.shape != (2,) or hi.shape != (2,) or not np.all(np.isfinite(lo)) or not np.all(np.isfinite(hi)):
            raise ConfigError(f"action stats must be two finite (x, y) pairs, got {self.delta_min}, {self.delta_max}")
        if np.any(hi - lo <= 1e-9):
            raise ConfigError(f"action stats have an empty range: min {self.delta_min}, max {self.delta_max}")
        object.__setattr__(self, "delta_min", tuple(float(v) for v in lo))
        object.__setattr__(self, "delta_max", tuple(float(v) for v in hi))

    @classmethod
    def fit(cls, waypoints_m: np.ndarray, metric_waypoint_spacing: float, margin: float = 0.05) -> "ActionNormaliser":
        """Stats from training waypoints [N, H, 2]; the range is widened by `margin` on each side."""
        deltas = _deltas(np.asarray(waypoints_m, float)) / metric_waypoint_spacing
        lo, hi = deltas.reshape(-1, 2).min(0), deltas.reshape(-1, 2).max(0)
        pad = np.maximum(hi - lo, 1e-3) * margin
        return cls(float(metric_waypoint_spacing), tuple(lo - pad), tuple(hi + pad))

    def normalise(self, waypoints_m: torch.Tensor) -> torch.Tensor:
        lo, hi = self._bounds(waypoints_m)
        deltas = torch.diff(waypoints_m, dim=-2, prepend=torch.zeros_like(waypoints_m[..., :1, :]))
        return (deltas / self.metric_waypoint_spacing - lo) / (hi - lo) * 2.0 - 1.0

    def unnormalise(self, actions: torch.Tensor) -> torch.Tensor:
        lo, hi = self._bounds(actions)
        deltas = ((actions + 1.0) * 0.5 * (hi - lo) + lo) * self.metric_waypoint_spacing
        return torch.cumsum(deltas, dim=-2)

    def _bounds(self, like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return (torch.tensor(self.delta_min, dtype=like.dtype, device=like.device),
                torch.tensor(self.delta_max, dtype=like.dtype, device=like.device))

    def to_dict(self) -> dict:
        return {"metric_waypoint_spacing": self.metric_waypoint_spacing, "delta_min": list(self.delta_min),
                "delta_max": list(self.delta_max)}

    @classmethod
    def from_dict(cls, d: dict) -> "ActionNormaliser":
        try:
            return cls(float(d["metric_waypoint_spacing"]), tuple(d["delta_min"]), tuple(d["delta_max"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(f"bad normaliser stats ({type(exc).__name__}: {exc})") from None


def _deltas(waypoints: np.ndarray) -> np.ndarray:
    return np.diff(waypoints, axis=-2, prepend=np.zeros_like(waypoints[..., :1, :]))


# ----------------------------------------------------------------------------- images


def prepare_images(images: Sequence[np.ndarray] | np.ndarray, size: int) -> torch.Tensor:
    """RGB uint8 images (HxWx3 each, any size) -> float tensor [N, 3, size, size] in [0, 1].

    Images that are not square are centre-cropped to 4:3 first, as training crops them (`local_planner.data`), then
    every image of another size is resized (bilinear); anything that is not 3-channel RGB is refused."""
    from PIL import Image

    from kiterunner.data.peer import crop_to_aspect

    out = np.empty((len(images), size, size, 3), dtype=np.uint8)
    for i, img in enumerate(images):
        arr = np.asarray(img)
        if arr.ndim != 3 or arr.shape[2] != 3:
            raise ConfigError(f"image {i} has shape {list(arr.shape)}: the local planner needs HxWx3 RGB images "
                              f"(grey or RGBA images are refused, not converted)")
        if arr.dtype != np.uint8:
            raise ConfigError(f"image {i} has dtype {arr.dtype}: the local planner needs uint8 RGB images")
        if arr.shape[0] != arr.shape[1]:
            arr = crop_to_aspect(arr)
        if arr.shape[0] != size or arr.shape[1] != size:
            arr = np.asarray(Image.fromarray(np.ascontiguousarray(arr)).resize((size, size), Image.BILINEAR))
        out[i] = arr
    return torch.from_numpy(out).permute(0, 3, 1, 2).float().div_(255.0)


# ----------------------------------------------------------------------------- encoder


def _group_count(channels: int) -> int:
    return math.gcd(channels, 8)


class FrameEncoder(nn.Module):
    """A small plain-torch CNN: stride-2 conv + GroupNorm + SiLU per width, global average pooling, a linear
    projection (one conv per level: a second one tripled the training cost on these CPUs)."""

    def __init__(self, in_channels: int, channels: Sequence[int], out_dim: int) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        c_in = in_channels
        for c in channels:
            layers += [nn.Conv2d(c_in, c, 3, stride=2, padding=1), nn.GroupNorm(_group_count(c), c), nn.SiLU()]
            c_in = c
        self.features = nn.Sequential(*layers)
        self.project = nn.Linear(c_in, out_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.project(self.features(x * 2.0 - 1.0).mean(dim=(2, 3)))


class ObservationEncoder(nn.Module):
    """Context frames (shared CNN, one token each) + a goal token (CNN over current||goal, early fusion as in
    ViNT/NoMaD, plus the localisation features) -> transformer -> one vector. Where the goal is masked the goal token
    is replaced by a learned mask token, so the same model explores (masked) or goes to the subgoal (unmasked)."""

    def __init__(self, cfg: LocalPlannerConfig) -> None:
        super().__init__()
        d = cfg.encoding_dim
        self.frame_encoder = FrameEncoder(3, cfg.cnn_channels, d)
        self.goal_encoder = FrameEncoder(6, cfg.cnn_channels, d)
        self.localisation = nn.Sequential(nn.Linear(LOCALISATION_DIM, d), nn.SiLU(), nn.Linear(d, d))
        self.mask_token = nn.Parameter(torch.randn(d) * 0.02)
        self.positions = nn.Parameter(torch.randn(cfg.context_frames + 1, d) * 0.02)
        layer = nn.TransformerEncoderLayer(d, cfg.fusion_heads, dim_feedforward=2 * d, dropout=0.0,
                                           activation="gelu", batch_first=True, norm_first=True)
        self.fusion = nn.TransformerEncoder(layer, cfg.fusion_layers, enable_nested_tensor=False)
        self.out_norm = nn.LayerNorm(d)

    def goal_token(self, current: torch.Tensor, goal: torch.Tensor, localisation: torch.Tensor) -> torch.Tensor:
        return self.goal_encoder(torch.cat([current, goal], dim=1)) + self.localisation(localisation)

    def frame_tokens(self, context: torch.Tensor) -> torch.Tensor:
        """context [B, C, 3, S, S] (oldest first, current last) -> [B, C, D]."""
        b, c = context.shape[:2]
        return self.frame_encoder(context.flatten(0, 1)).view(b, c, -1)

    def fuse(self, frames: torch.Tensor, goal_tok: torch.Tensor) -> torch.Tensor:
        tokens = torch.cat([frames, goal_tok[:, None]], dim=1) + self.positions
        return self.out_norm(self.fusion(tokens).mean(dim=1))

    def forward(self, context: torch.Tensor, goal: torch.Tensor | None, localisation: torch.Tensor | None,
                goal_mask: torch.Tensor) -> torch.Tensor:
        """context [B, C, 3, S, S]; goal [B, 3, S, S]; localisation [B, 5]; goal_mask [B] bool (True = explore:
        the goal token is the mask token). Returns [B, D]."""
        return self.fuse(self.frame_tokens(context), self.masked_goal_tokens(context, goal, localisation, goal_mask))

    def masked_goal_tokens(self, context: torch.Tensor, goal: torch.Tensor | None, localisation: torch.Tensor | None,
                           goal_mask: torch.Tensor) -> torch.Tensor:
        b = context.shape[0]
        goal_tok = self.mask_token.expand(b, -1)
        if goal is not None and not bool(goal_mask.all()):
            keep = ~goal_mask
            goal_tok = goal_tok.clone()
            goal_tok[keep] = self.goal_token(context[keep, -1], goal[keep], localisation[keep])
        return goal_tok


# ----------------------------------------------------------------------------- noise predictor


def timestep_embedding(t: torch.Tensor, dim: int) -> torch.Tensor:
    """Sinusoidal embedding of diffusion timesteps [B] -> [B, dim]."""
    half = dim // 2
    freqs = torch.exp(-math.log(10000.0) * torch.arange(half, dtype=torch.float32, device=t.device) / (half - 1))
    angles = t.float()[:, None] * freqs[None]
    return torch.cat([angles.sin(), angles.cos()], dim=1)


class ConvNormAct1d(nn.Sequential):
    def __init__(self, c_in: int, c_out: int, kernel: int, groups: int) -> None:
        super().__init__(nn.Conv1d(c_in, c_out, kernel, padding=kernel // 2), nn.GroupNorm(groups, c_out), nn.Mish())


class FiLMResidualBlock1d(nn.Module):
    """Two temporal convolutions; the first one's output is scaled and shifted per channel (FiLM). The scale and
    shift come from the U-Net, which computes those of all blocks with one linear layer (fewer small CPU ops)."""

    def __init__(self, c_in: int, c_out: int, kernel: int, groups: int) -> None:
        super().__init__()
        self.out_channels = c_out
        self.conv1 = ConvNormAct1d(c_in, c_out, kernel, groups)
        self.conv2 = ConvNormAct1d(c_out, c_out, kernel, groups)
        self.skip = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else nn.Identity()

    def forward(self, x: torch.Tensor, film: torch.Tensor) -> torch.Tensor:
        scale, shift = film[:, :, None].chunk(2, dim=1)
        return self.conv2(self.conv1(x) * (1.0 + scale) + shift) + self.skip(x)


class ConditionalUnet1d(nn.Module):
    """A 1-D temporal U-Net over [B, H, 2] action sequences, FiLM-conditioned on (timestep, encoding): one residual
    block per level going down (halving the length between levels), one in the middle, one per level going up."""

    def __init__(self, cfg: LocalPlannerConfig, action_dim: int = 2) -> None:
        super().__init__()
        k, g, tdim = cfg.unet_kernel_size, cfg.unet_groups, cfg.timestep_embedding_dim
        self.tdim = tdim
        self.time_mlp = nn.Sequential(nn.Linear(tdim, 4 * tdim), nn.Mish(), nn.Linear(4 * tdim, tdim))
        dims = [action_dim, *cfg.unet_dims]
        self.down = nn.ModuleList(FiLMResidualBlock1d(a, b, k, g) for a, b in zip(dims[:-1], dims[1:]))
        self.downsample = nn.ModuleList(nn.Conv1d(c, c, 3, stride=2, padding=1) for c in dims[1:-1])
        self.mid = FiLMResidualBlock1d(dims[-1], dims[-1], k, g)
        ups = list(reversed(list(zip(dims[1:-1], dims[2:]))))  # (width out, width in) from the deepest level up
        self.up = nn.ModuleList(FiLMResidualBlock1d(2 * c_in, c_out, k, g) for c_out, c_in in ups)
        self.upsample = nn.ModuleList(nn.ConvTranspose1d(c_out, c_out, 4, stride=2, padding=1) for c_out, _ in ups)
        blocks = [*self.down, self.mid, *self.up]
        self.film_sizes = [2 * b.out_channels for b in blocks]
        self.film = nn.Sequential(nn.Mish(), nn.Linear(tdim + cfg.encoding_dim, sum(self.film_sizes)))
        self.head = nn.Sequential(ConvNormAct1d(dims[1], dims[1], k, g), nn.Conv1d(dims[1], action_dim, 1))

    def forward(self, actions: torch.Tensor, timesteps: torch.Tensor, encoding: torch.Tensor) -> torch.Tensor:
        """actions [B, H, 2], timesteps [B], encoding [B, D] -> predicted noise [B, H, 2]."""
        cond = torch.cat([self.time_mlp(timestep_embedding(timesteps, self.tdim)), encoding], dim=1)
        films = iter(self.film(cond).split(self.film_sizes, dim=1))
        x = actions.transpose(1, 2)
        skips = []
        for i, block in enumerate(self.down):
            x = block(x, next(films))
            skips.append(x)
            if i < len(self.downsample):
                x = self.downsample[i](x)
        x = self.mid(x, next(films))
        for block, upsample in zip(self.up, self.upsample):  # the finest level's skip is unused (Janner et al.)
            x = upsample(block(torch.cat([x, skips.pop()], dim=1), next(films)))
        return self.head(x).transpose(1, 2)


# ----------------------------------------------------------------------------- the planner


def make_scheduler(cfg: LocalPlannerConfig, kind: str = "ddpm"):
    """diffusers' DDPM (the paper's sampler) or DDIM (the fast option) over the model's training noise schedule.
    One instance per schedule and kind is shared: building one costs about 10 ms, a tenth of a batched planning
    call, and `denoise` sets its timesteps afresh on every call (adding noise in training reads no timesteps)."""
    return _scheduler(cfg.diffusion_train_steps, cfg.beta_schedule, kind)


@functools.lru_cache(maxsize=8)
def _scheduler(train_steps: int, beta_schedule: str, kind: str):
    from diffusers import DDIMScheduler, DDPMScheduler

    common = dict(num_train_timesteps=train_steps, beta_schedule=beta_schedule, clip_sample=True,
                  prediction_type="epsilon")
    if kind == "ddpm":
        return DDPMScheduler(**common)
    if kind == "ddim":
        return DDIMScheduler(**common, set_alpha_to_one=True)
    raise ConfigError(f"sampler must be 'ddpm' or 'ddim', got {kind!r}")


def denoise(noise_net: nn.Module, scheduler, steps: int, cond: torch.Tensor, per_encoding: int, horizon: int,
            generator: torch.Generator | Sequence[torch.Generator] | None) -> torch.Tensor:
    """Normalised trajectories [R, horizon, 2] denoised from Gaussian noise by `scheduler` in `steps`, one per row of
    `cond` [R, D], where every `per_encoding` consecutive rows belong to one encoding. `generator` may be one per
    encoding: each encoding's noise then comes from its own generator alone, so a robot's candidates do not depend
    on which other robots share the batch (lockstep evaluation)."""
    from diffusers.utils.torch_utils import randn_tensor

    if isinstance(generator, Sequence):
        if len(generator) * per_encoding != len(cond):
            raise ConfigError(f"{len(generator)} generators for {len(cond) // per_encoding} encodings")
        # diffusers draws each row of the batch from its own generator of a list.
        generator = [g for g in generator for _ in range(per_encoding)]
    scheduler.set_timesteps(steps)
    x = randn_tensor((len(cond), horizon, 2), generator=generator)
    for t in scheduler.timesteps:
        x = scheduler.step(noise_net(x, t.expand(len(x)), cond), t, x, generator=generator).prev_sample
    return x


class LocalPlanner(nn.Module):
    """Encoder + noise predictor + temporal-distance head, with the action normaliser of its training data."""

    def __init__(self, config: LocalPlannerConfig, normaliser: ActionNormaliser) -> None:
        super().__init__()
        self.config = config
        self.normaliser = normaliser
        self.encoder = ObservationEncoder(config)
        self.noise_net = ConditionalUnet1d(config)
        d = config.encoding_dim
        self.distance_head = nn.Sequential(nn.Linear(d, d), nn.SiLU(), nn.Linear(d, config.max_distance + 1))
        self.train_scheduler = make_scheduler(config, "ddpm")

    # --- training ----------------------------------------------------------------------------------------------

    def losses(self, batch: dict[str, torch.Tensor], generator: torch.Generator | None = None,
               noise_draws: int = 1) -> dict[str, torch.Tensor]:
        """Noise-prediction MSE (each encoding reused for `noise_draws` noise levels) and temporal-distance
        cross-entropy. batch: context, goal, localisation, goal_mask, waypoints (metres), distance_goal,
        distance_localisation, distance (int frames)."""
        enc = self.encoder
        frames = enc.frame_tokens(batch["context"])
        cond = enc.fuse(frames, enc.masked_goal_tokens(batch["context"], batch["goal"], batch["localisation"],
                                                       batch["goal_mask"]))
        actions = self.normaliser.normalise(batch["waypoints"]).repeat(noise_draws, 1, 1)
        cond = cond.repeat(noise_draws, 1)
        noise = torch.randn(actions.shape, generator=generator)
        steps = torch.randint(0, self.config.diffusion_train_steps, (actions.shape[0],), generator=generator)
        noisy = self.train_scheduler.add_noise(actions, noise, steps)
        diffusion = F.mse_loss(self.noise_net(noisy, steps, cond), noise)

        dist_tok = enc.goal_token(batch["context"][:, -1], batch["distance_goal"], batch["distance_localisation"])
        logits = self.distance_head(enc.fuse(frames, dist_tok))
        labels = batch["distance"].clamp(0, self.config.max_distance)
        distance = F.cross_entropy(logits, labels)
        return {"loss": diffusion + 0.1 * distance, "diffusion": diffusion, "distance": distance}

    # --- inference ---------------------------------------------------------------------------------------------

    @torch.inference_mode()
    def encode(self, context: torch.Tensor, goal: torch.Tensor | None = None, localisation: torch.Tensor | None = None,
               goal_mask: torch.Tensor | None = None) -> torch.Tensor:
        """[B, D] conditioning; without a goal (or with goal_mask True) the model explores."""
        b = context.shape[0]
        if goal_mask is None:
            goal_mask = torch.full((b,), goal is None, dtype=torch.bool)
        if goal is not None and localisation is None:
            localisation = torch.zeros(b, LOCALISATION_DIM)
        return self.encoder(context, goal, localisation, goal_mask)

    @torch.inference_mode()
    def sample(self, encoding: torch.Tensor, num_candidates: int = 8, sampler: str = "ddpm",
               steps: int | None = None, generator: torch.Generator | Sequence[torch.Generator] | None = None
               ) -> torch.Tensor:
        """Denoise `num_candidates` trajectories per encoding, all in one batch (`generator`: one, or one per
        encoding, see `denoise`). Returns metres [B, n, H, 2]."""
        if num_candidates < 1:
            raise ConfigError(f"num_candidates must be at least 1, got {num_candidates}")
        steps = self.config.diffusion_train_steps if steps is None else int(steps)
        if not 1 <= steps <= self.config.diffusion_train_steps:
            raise ConfigError(f"denoising steps must be within 1..{self.config.diffusion_train_steps}, got {steps}")
        b = encoding.shape[0]
        x = denoise(self.noise_net, make_scheduler(self.config, sampler), steps,
                    encoding.repeat_interleave(num_candidates, dim=0), num_candidates, self.config.horizon, generator)
        return self.normaliser.unnormalise(x).view(b, num_candidates, self.config.horizon, 2)

    @torch.no_grad()
    def distance_logits(self, context: torch.Tensor, goals: torch.Tensor, localisation: torch.Tensor | None = None
                        ) -> torch.Tensor:
        """Temporal-distance logits [B, max_distance + 1] of goals [B, 3, S, S] from contexts [B, C, 3, S, S];
        a single context [1, C, 3, S, S] is encoded once and compared with every goal."""
        b = goals.shape[0]
        if localisation is None:
            localisation = torch.zeros(b, LOCALISATION_DIM)
        enc = self.encoder
        frames = enc.frame_tokens(context)
        if context.shape[0] == 1 and b > 1:
            frames, context = frames.expand(b, -1, -1), context.expand(b, *context.shape[1:])
        tok = enc.goal_token(context[:, -1], goals, localisation)
        return self.distance_head(enc.fuse(frames, tok))

    @torch.no_grad()
    def predict_distance(self, context: torch.Tensor, goals: torch.Tensor,
                         localisation: torch.Tensor | None = None) -> torch.Tensor:
        """Expected temporal distance in frames [B] (the mean of the predicted class distribution)."""
        probs = self.distance_logits(context, goals, localisation).softmax(dim=1)
        return probs @ torch.arange(probs.shape[1], dtype=probs.dtype)

    def plan(self, context_images: Sequence[np.ndarray], goal_image: np.ndarray | None = None,
             localisation: Sequence[float] | None = None, num_candidates: int = 8, sampler: str = "ddpm",
             steps: int | None = None, seed: int | None = None) -> np.ndarray:
        """One planning call from raw RGB images: returns candidate waypoints [n, H, 2] in metres, robot frame.

        context_images: the `context_frames` most recent frames, oldest first. localisation: (dx, dy, heading) of the
        subgoal relative to the robot (metres, radians; from GPS and the graph), or None if no fix."""
        cfg = self.config
        if len(context_images) != cfg.context_frames:
            raise ConfigError(f"plan needs {cfg.context_frames} context images (oldest first), got {len(context_images)}")
        context = prepare_images(context_images, cfg.image_size)[None]
        goal = None if goal_image is None else prepare_images([goal_image], cfg.image_size)
        loc = localisation_tensor([localisation], cfg) if goal is not None else None
        generator = torch.Generator().manual_seed(seed) if seed is not None else None
        self.eval()
        encoding = self.encode(context, goal, loc)
        return self.sample(encoding, num_candidates, sampler, steps, generator)[0].numpy()

    # --- checkpoints -------------------------------------------------------------------------------------------

    def save_pretrained(self, directory: str | Path, dtype: torch.dtype = torch.float32) -> Path:
        """Write model.safetensors, config.json and normaliser.json into `directory` (each atomically)."""
        from kiterunner.outputs import write_checkpoint

        tensors = {k: v.detach().to(dtype) for k, v in self.state_dict().items()}
        return write_checkpoint(directory, tensors, {"format": "pt", "kind": "kiterunner-local-planner"},
                                {CONFIG_FILE: self.config.to_dict(), NORMALISER_FILE: self.normaliser.to_dict()})

    @classmethod
    def from_pretrained(cls, directory: str | Path, expected_config: LocalPlannerConfig | None = None
                        ) -> "LocalPlanner":
        """Load a checkpoint folder; refuse one made for another configuration, or with missing/corrupt files."""
        from kiterunner.outputs import load_into, read_model_checkpoint

        what = "local planner checkpoint"
        config, (stats,), tensors = read_model_checkpoint(directory, LocalPlannerConfig, (NORMALISER_FILE,),
                                                          "kiterunner-local-planner", what)
        if expected_config is not None and config != expected_config:
            diff = {k: (v, expected_config.to_dict()[k]) for k, v in config.to_dict().items()
                    if expected_config.to_dict()[k] != v}
            raise CheckpointError(f"{what} {directory} was made for another configuration "
                                  f"(checkpoint vs expected: {diff})")
        return load_into(cls(config, ActionNormaliser.from_dict(stats)), tensors, f"{what} {directory}")


def localisation_row(dx: float, dy: float, heading: float, cfg: LocalPlannerConfig) -> np.ndarray:
    """The model's localisation input [5] of a subgoal at (dx, dy) metres and `heading` radians in the robot frame:
    (dx/scale, dy/scale, cos, sin, valid); training and inference both build it here, so they cannot drift apart."""
    s = cfg.localisation_scale_m
    return np.array([dx / s, dy / s, math.cos(heading), math.sin(heading), 1.0], dtype=np.float32)


def localisation_tensor(features: Sequence[Sequence[float] | None], cfg: LocalPlannerConfig) -> torch.Tensor:
    """(dx, dy, heading) of each subgoal in the robot frame (metres, radians), or None where there is no fix,
    -> the model's [B, 5] localisation input (`localisation_row`; all zeros, valid = 0, without a fix)."""
    out = torch.zeros(len(features), LOCALISATION_DIM)
    for i, f in enumerate(features):
        if f is None:
            continue
        dx, dy, heading = (float(v) for v in f)
        if not all(map(math.isfinite, (dx, dy, heading))):
            raise ConfigError(f"localisation features must be finite, got {f}")
        out[i] = torch.from_numpy(localisation_row(dx, dy, heading, cfg))
    return out
