"""Training of a baseline on the Local Planner's training samples (same datasets, same sample building) with the
Local Planner's training settings (`local_planner.train.TrainConfig`: AdamW with warm-up, EMA weights, noise draws
per encoding for the diffusion model), seeded, resumable from its output folder, a loss history and curve."""

from __future__ import annotations

import io
import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from kiterunner.baselines import model_class
from kiterunner.baselines.common import BaselineConfig, BaselineModel
from kiterunner.catalogue import HELD_OUT_MIN_SEED
from kiterunner.errors import CheckpointError, DatasetError
from kiterunner.local_planner.data import FrameStore, SampleBuilder, dataset_spacing, load_dataset
from kiterunner.local_planner.model import ActionNormaliser
from kiterunner.local_planner.train import TrainConfig, park_summary, with_dataset_frame_rate
from kiterunner.outputs import atomic_write_bytes, check_output_dir, prepare_output_dir, read_resume_state

STATE_FILE = "training_state.pt"
LOSSES_FILE = "losses.json"
CURVE_FILE = "loss_curve.png"


def _purpose(method: str) -> str:
    return f"{method} baseline training"


def save_loss_curve(path: Path, losses: list[dict]) -> None:
    """One log-scale panel per loss term of the history."""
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


def train_baseline(method: str, data_dir: str | Path, out_dir: str | Path, model_config: BaselineConfig | None = None,
                   train_config: TrainConfig | None = None, *, on_error: str = "skip",
                   progress: bool = True) -> dict:
    """Train (or resume training) `method` on the train split of a visualnav dataset; the EMA model is saved in
    out_dir (save_pretrained format) with the resume state, the loss history and curve. Returns a summary."""
    cls: type[BaselineModel] = model_class(method)
    model_config = model_config or cls.config_class()
    train_config = train_config or TrainConfig()
    purpose = _purpose(method)
    # Everything that can refuse the run is checked before the output folder is made.
    out = check_output_dir(out_dir, purpose)
    state_path = out / STATE_FILE
    state = read_resume_state(state_path, purpose) if state_path.exists() else None
    records, skipped = load_dataset(data_dir, "train", on_error=on_error)
    parks = park_summary(records)
    held_out = sorted({s for seeds in parks.values() for s in seeds if s >= HELD_OUT_MIN_SEED})
    if held_out:
        raise DatasetError(f"{data_dir} drives in held-out parks (seeds {held_out[:5]}); train on park seeds below "
                           f"{HELD_OUT_MIN_SEED}")
    model_config = with_dataset_frame_rate(model_config, records)
    if state is not None and state.get("model_config") != model_config.to_dict():
        raise CheckpointError(f"cannot resume from {out}: it was trained with another model configuration "
                              f"({state.get('model_config')}); use a new --out folder")
    if state is not None and state.get("batch_size") != train_config.batch_size:
        raise CheckpointError(f"cannot resume from {out}: it was trained at batch size {state.get('batch_size')}")
    spacing = dataset_spacing(data_dir, records)
    out = prepare_output_dir(out_dir, purpose)
    store = FrameStore.load(records, model_config.image_size, progress=progress)
    builder = SampleBuilder(store, model_config.sample_config())
    normaliser = (ActionNormaliser.from_dict(state["normaliser"]) if state is not None
                  else ActionNormaliser.fit(builder.all_waypoints(), spacing))

    torch.manual_seed(train_config.seed)
    model = cls(model_config, normaliser)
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
        elapsed = seconds + time.monotonic() - started
        resume = {"model_config": model_config.to_dict(), "train_config": asdict(train_config),
                  "batch_size": train_config.batch_size, "normaliser": normaliser.to_dict(),
                  "model": model.state_dict(), "optimiser": optimiser.state_dict(), "ema": ema.state_dict(),
                  "numpy_rng": rng.bit_generator.state, "torch_rng": generator.get_state(), "step": step,
                  "losses": losses, "seconds": elapsed}
        buf = io.BytesIO()
        torch.save(resume, buf)
        atomic_write_bytes(state_path, buf.getvalue())
        averaged = cls(model_config, normaliser)
        averaged.load_state_dict(model.state_dict())
        ema.copy_to(averaged.parameters())
        averaged.save_pretrained(out)
        atomic_write_bytes(out / LOSSES_FILE, json.dumps(losses).encode())
        if losses:
            save_loss_curve(out / CURVE_FILE, losses)

    model.train()
    window: list[dict[str, float]] = []
    with tqdm(total=train_config.steps, initial=step, desc=f"train {method}", unit="step",
              disable=not progress) as bar:
        try:
            while step < train_config.steps:
                for group in optimiser.param_groups:
                    group["lr"] = train_config.learning_rate * min(1.0, (step + 1) / train_config.warmup_steps)
                if train_config.time_budget_s is not None and time.monotonic() - started > train_config.time_budget_s:
                    break
                extra = {"noise_draws": train_config.noise_draws} if cls.samples else {}
                parts = model.losses(builder.batch(train_config.batch_size, rng), generator, **extra)
                optimiser.zero_grad(set_to_none=True)
                parts["loss"].backward()
                torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
                optimiser.step()
                ema.step(model.parameters())
                step += 1
                window.append({"action": parts["action"].item(), "distance": parts["distance"].item()})
                if step % train_config.log_every == 0:
                    mean = {k: float(np.mean([w[k] for w in window])) for k in window[0]}
                    losses.append({"step": step, **mean})
                    window.clear()
                    bar.set_postfix({k: f"{v:.4f}" for k, v in mean.items()})
                if step % train_config.checkpoint_every == 0:
                    checkpoint()
                bar.update(1)
        finally:
            checkpoint()
    return {"method": method, "steps": step, "samples": len(builder), "parks": parks, "trajectories": len(records),
            "frames": int(len(store.frames)), "skipped": skipped, "metric_waypoint_spacing": spacing,
            "losses": losses[-1:], "seconds": seconds + time.monotonic() - started,
            "parameters": model.parameter_count()}
