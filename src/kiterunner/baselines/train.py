"""Training of a baseline on the Local Planner's training samples (same datasets, same sample building) with the
Local Planner's training settings (`local_planner.train.TrainConfig`: AdamW with warm-up, EMA weights, noise draws
per encoding for the diffusion model), seeded, resumable from its output folder, a loss history and curve."""

from __future__ import annotations

from pathlib import Path

from kiterunner.baselines import model_class
from kiterunner.baselines.common import BaselineConfig, BaselineModel
from kiterunner.local_planner.train import TrainConfig, prepare_training


def _purpose(method: str) -> str:
    return f"{method} baseline training"


def train_baseline(method: str, data_dir: str | Path, out_dir: str | Path, model_config: BaselineConfig | None = None,
                   train_config: TrainConfig | None = None, *, on_error: str = "skip", progress: bool = True,
                   splits_dir: str | Path | None = None, spacing: dict[str, float] | None = None) -> dict:
    """Train (or resume training) `method` on the train split of a visualnav dataset (see
    `local_planner.train.prepare_training`); the EMA model is saved in out_dir (save_pretrained format) with the
    resume state, the loss history and curve. Returns a summary."""
    cls: type[BaselineModel] = model_class(method)
    train_config = train_config or TrainConfig()
    d = prepare_training(data_dir, out_dir, _purpose(method), model_config or cls.config_class(), train_config,
                         lambda cfg: cfg.sample_config(), on_error=on_error, progress=progress,
                         splits_dir=splits_dir, spacing=spacing)
    model, step, losses, seconds = d.fit(
        cls, train_config, loss_keys=("action", "distance"),
        loss_kwargs={"noise_draws": train_config.noise_draws} if cls.samples else {}, desc=f"train {method}",
        progress=progress)
    return {"method": method, **d.summary(step, losses, seconds), "parameters": model.parameter_count()}
