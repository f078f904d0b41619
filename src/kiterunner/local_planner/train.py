"""Training of the Local Planner: AdamW, EMA weights (diffusers' EMAModel), resumable checkpoints, loss curve."""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from tqdm import tqdm

from kiterunner.catalogue import HELD_OUT_MIN_SEED
from kiterunner.errors import ConfigError, DatasetError
from kiterunner.local_planner.config import LocalPlannerConfig
from kiterunner.local_planner.data import FrameStore, SampleBuilder, load_dataset, spacing_scales
from kiterunner.local_planner.model import ActionNormaliser, CheckpointError, LocalPlanner
from kiterunner.outputs import atomic_write_bytes, check_output_dir, prepare_output_dir, read_resume_state

PURPOSE = "local planner training"
STATE_FILE = "training_state.pt"
LOSSES_FILE = "losses.json"
CURVE_FILE = "loss_curve.png"


@dataclass(frozen=True)
class TrainConfig:
    steps: int = 20000
    batch_size: int = 64
    learning_rate: float = 3e-4
    weight_decay: float = 1e-4
    warmup_steps: int = 200
    ema_decay: float = 0.999
    # Noise levels drawn per encoded observation: the U-Net is cheap next to the image encoder.
    noise_draws: int = 4
    checkpoint_every: int = 500
    log_every: int = 50
    seed: int = 0
    # Stop (and save) after this many seconds of training in this run; None = run all steps.
    time_budget_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("steps", "batch_size", "warmup_steps", "noise_draws", "checkpoint_every", "log_every"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 1:
                raise ConfigError(f"TrainConfig.{name} must be a positive integer, got {v!r}")
        if not (self.learning_rate > 0 and math.isfinite(self.learning_rate)):
            raise ConfigError(f"learning rate must be positive, got {self.learning_rate}")
        if not 0.0 <= self.weight_decay < 1.0 or not 0.0 < self.ema_decay < 1.0:
            raise ConfigError("weight_decay must be in [0, 1) and ema_decay in (0, 1)")
        if self.time_budget_s is not None and not self.time_budget_s > 0:
            raise ConfigError(f"time budget must be positive, got {self.time_budget_s}")


def save_loss_curve(path: Path, losses: list[dict]) -> None:
    """One log-scale panel per loss term of the history."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in losses[0] if k != "step"]
    fig, axes = plt.subplots(1, len(keys), figsize=(4.5 * len(keys), 3.2), squeeze=False)
    steps = [r["step"] for r in losses]
    for ax, key in zip(axes[0], keys):
        ax.plot(steps, [r[key] for r in losses])
        ax.set(xlabel="step", title=f"{key} loss", yscale="log")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def fit(model: torch.nn.Module, builder: SampleBuilder, train_config: TrainConfig, out: Path, state: dict | None,
        describe: dict, export: Callable[[], torch.nn.Module], *, loss_keys: tuple[str, ...],
        loss_kwargs: dict | None = None, desc: str = "train", progress: bool = True) -> tuple[int, list[dict], float]:
    """The training loop every planner shares: AdamW with a linear warm-up, gradient clipping at 1, EMA weights,
    seeded batches; resumed from `state` (a resume state this function wrote). Every `checkpoint_every` steps and at
    the end it writes out/STATE_FILE (`describe` plus the optimiser, EMA and random states) and the EMA weights into
    `export()` (a fresh model of the same configuration) saved with save_pretrained, with the loss history and
    curve. Returns (steps done, loss history, seconds of training over all runs)."""
    import io

    from diffusers.training_utils import EMAModel

    optimiser = torch.optim.AdamW(model.parameters(), lr=train_config.learning_rate,
                                  weight_decay=train_config.weight_decay)
    ema = EMAModel(model.parameters(), decay=train_config.ema_decay, use_ema_warmup=True, power=0.75)
    rng = np.random.default_rng(train_config.seed)
    generator = torch.Generator().manual_seed(train_config.seed)
    step, losses, seconds = 0, [], 0.0
    if state is not None:
        model.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimiser"])
        ema.load_state_dict(state["ema"])
        rng.bit_generator.state = state["numpy_rng"]
        generator.set_state(state["torch_rng"])
        step, losses, seconds = int(state["step"]), list(state["losses"]), float(state.get("seconds", 0.0))
    started = time.monotonic()

    def checkpoint() -> None:
        resume = {**describe, "train_config": asdict(train_config), "batch_size": train_config.batch_size,
                  "model": model.state_dict(), "optimiser": optimiser.state_dict(), "ema": ema.state_dict(),
                  "numpy_rng": rng.bit_generator.state, "torch_rng": generator.get_state(), "step": step,
                  "losses": losses, "seconds": seconds + time.monotonic() - started}
        buf = io.BytesIO()
        torch.save(resume, buf)
        atomic_write_bytes(out / STATE_FILE, buf.getvalue())
        averaged = export()
        averaged.load_state_dict(model.state_dict())
        ema.copy_to(averaged.parameters())
        averaged.save_pretrained(out)
        atomic_write_bytes(out / LOSSES_FILE, json.dumps(losses).encode())
        if losses:
            save_loss_curve(out / CURVE_FILE, losses)

    model.train()
    window: list[dict[str, float]] = []
    with tqdm(total=train_config.steps, initial=step, desc=desc, unit="step", disable=not progress) as bar:
        try:
            while step < train_config.steps:
                if train_config.time_budget_s is not None and time.monotonic() - started > train_config.time_budget_s:
                    break
                for group in optimiser.param_groups:
                    group["lr"] = train_config.learning_rate * min(1.0, (step + 1) / train_config.warmup_steps)
                parts = model.losses(builder.batch(train_config.batch_size, rng), generator, **(loss_kwargs or {}))
                optimiser.zero_grad(set_to_none=True)
                parts["loss"].backward()
                torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
                optimiser.step()
                ema.step(model.parameters())
                step += 1
                window.append({k: parts[k].item() for k in loss_keys})
                if step % train_config.log_every == 0:
                    mean = {k: float(np.mean([w[k] for w in window])) for k in loss_keys}
                    losses.append({"step": step, **mean})
                    window.clear()
                    bar.set_postfix({k: f"{v:.4f}" for k, v in mean.items()})
                if step % train_config.checkpoint_every == 0:
                    checkpoint()
                bar.update(1)
        finally:
            checkpoint()
    return step, losses, seconds + time.monotonic() - started


def park_summary(records) -> dict[str, list[int]]:
    """Park seeds per park kind of the trajectories (from kiterunner side files; public datasets have none)."""
    parks: dict[str, set[int]] = {}
    for r in records:
        park = (r.extras or {}).get("park")
        if park:
            parks.setdefault(str(park["kind"]), set()).add(int(park["seed"]))
    return {kind: sorted(seeds) for kind, seeds in sorted(parks.items())}


def with_dataset_frame_rate(config: LocalPlannerConfig, records) -> LocalPlannerConfig:
    """The config with the frame rate the trajectories were recorded at (their side files' record_hz), so the
    checkpoint tells a policy at which rate to feed it frames; datasets without it keep the config's rate."""
    rates = {float(r.extras["record_hz"]) for r in records if r.extras and r.extras.get("record_hz")}
    if len(rates) > 1:
        raise DatasetError(f"the trajectories were recorded at different rates {sorted(rates)} Hz; the context and "
                           "waypoint strides count frames, so train on one rate (or resample the datasets)")
    return replace(config, frame_rate_hz=rates.pop()) if rates else config


@dataclass
class TrainingData:
    """What a planner's training run starts from (see `prepare_training`)."""

    out: Path
    state: dict | None  # the resume state, when resuming
    records: list
    skipped: list
    model_config: object  # the model's config, with the data's frame rate
    store: FrameStore
    builder: SampleBuilder
    normaliser: ActionNormaliser
    spacing: float  # the model's metric_waypoint_spacing

    def fit(self, model_class, train_config: TrainConfig,
            **fit_kwargs) -> tuple[torch.nn.Module, int, list[dict], float]:
        """`fit` a `model_class(model_config, normaliser)` built after seeding (so that a run's initial weights follow
        from its seed), described in its resume state by its config and normaliser; returns (model, steps done, loss
        history, seconds)."""
        torch.manual_seed(train_config.seed)
        model = model_class(self.model_config, self.normaliser)
        describe = {"model_config": self.model_config.to_dict(), "normaliser": self.normaliser.to_dict()}
        step, losses, seconds = fit(model, self.builder, train_config, self.out, self.state, describe,
                                    lambda: model_class(self.model_config, self.normaliser), **fit_kwargs)
        return model, step, losses, seconds

    def summary(self, steps: int, losses: list[dict], seconds: float) -> dict:
        return {"steps": steps, "samples": len(self.builder), "parks": park_summary(self.records),
                "trajectories": len(self.records), "frames": int(len(self.store.frames)), "skipped": self.skipped,
                "metric_waypoint_spacing": self.spacing, "losses": losses[-1:], "seconds": seconds}


def prepare_training(data_dir: str | Path, out_dir: str | Path, purpose: str, model_config, train_config: TrainConfig,
                     sample_config: Callable[[object], LocalPlannerConfig], *, on_error: str = "skip",
                     progress: bool = True, splits_dir: str | Path | None = None,
                     spacing: dict[str, float] | None = None) -> TrainingData:
    """The train split of a visualnav dataset (its own splits, or those in `splits_dir`; `spacing` sets datasets'
    metric_waypoint_spacing by name, see trajectory_spacings) as training samples, and the resume state of out_dir.
    Everything that can refuse the run (a held-out park, a resume with another configuration or batch size) is
    checked before the output folder is made. `sample_config` gives the Local Planner config whose samples the
    model trains on."""
    out = check_output_dir(out_dir, purpose)
    state_path = out / STATE_FILE
    state = read_resume_state(state_path, purpose) if state_path.exists() else None
    records, skipped = load_dataset(data_dir, "train", on_error=on_error, splits_dir=splits_dir)
    held_out = sorted({s for seeds in park_summary(records).values() for s in seeds if s >= HELD_OUT_MIN_SEED})
    if held_out:
        raise DatasetError(f"{data_dir} drives in held-out parks (seeds {held_out[:5]}"
                           f"{'...' if len(held_out) > 5 else ''}); train on park seeds below {HELD_OUT_MIN_SEED}")
    model_config = with_dataset_frame_rate(model_config, records)
    if state is not None and state.get("model_config") != model_config.to_dict():
        raise CheckpointError(f"cannot resume from {out}: it was trained with another model configuration "
                              f"({state.get('model_config')}); use a new --out folder")
    if state is not None and state.get("batch_size", train_config.batch_size) != train_config.batch_size:
        raise CheckpointError(f"cannot resume from {out}: it was trained at batch size {state.get('batch_size')}")
    model_spacing, scales = spacing_scales(data_dir, records, spacing)
    out = prepare_output_dir(out_dir, purpose)
    store = FrameStore.load(records, model_config.image_size, progress=progress)
    builder = SampleBuilder(store, sample_config(model_config), spacing_scale=scales)
    normaliser = (ActionNormaliser.from_dict(state["normaliser"]) if state is not None
                  else ActionNormaliser.fit(builder.all_waypoints(), model_spacing))
    return TrainingData(out, state, records, skipped, model_config, store, builder, normaliser, model_spacing)


def train(data_dir: str | Path, out_dir: str | Path, model_config: LocalPlannerConfig | None = None,
          train_config: TrainConfig | None = None, *, on_error: str = "skip", progress: bool = True,
          splits_dir: str | Path | None = None, spacing: dict[str, float] | None = None) -> dict:
    """Train (or resume training) on the train split of a visualnav dataset (see `prepare_training`); the EMA
    model is saved in out_dir (save_pretrained format) with the resume state, loss history and loss curve.
    Returns a summary."""
    train_config = train_config or TrainConfig()
    d = prepare_training(data_dir, out_dir, PURPOSE, model_config or LocalPlannerConfig(), train_config,
                         lambda cfg: cfg, on_error=on_error, progress=progress, splits_dir=splits_dir, spacing=spacing)
    _, step, losses, seconds = d.fit(LocalPlanner, train_config, loss_keys=("diffusion", "distance"),
                                     loss_kwargs={"noise_draws": train_config.noise_draws}, desc="train lp",
                                     progress=progress)
    return d.summary(step, losses, seconds)
