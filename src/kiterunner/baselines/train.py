"""Training of a baseline on the Local Planner's training samples (same datasets, same sample building) with the
Local Planner's training settings (`local_planner.train.TrainConfig`: AdamW with warm-up, EMA weights, noise draws
per encoding for the diffusion model), seeded, resumable from its output folder, a loss history and curve."""

from __future__ import annotations

from pathlib import Path

import torch

from kiterunner.baselines import model_class
from kiterunner.baselines.common import BaselineConfig, BaselineModel
from kiterunner.catalogue import HELD_OUT_MIN_SEED
from kiterunner.errors import CheckpointError, DatasetError
from kiterunner.local_planner.data import FrameStore, SampleBuilder, dataset_spacing, load_dataset
from kiterunner.local_planner.model import ActionNormaliser
from kiterunner.local_planner.train import STATE_FILE, TrainConfig, fit, park_summary, with_dataset_frame_rate
from kiterunner.outputs import check_output_dir, prepare_output_dir, read_resume_state


def _purpose(method: str) -> str:
    return f"{method} baseline training"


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
    step, losses, seconds = fit(
        model, builder, train_config, out, state, {"model_config": model_config.to_dict(),
                                                    "normaliser": normaliser.to_dict()},
        lambda: cls(model_config, normaliser), loss_keys=("action", "distance"),
        loss_kwargs={"noise_draws": train_config.noise_draws} if cls.samples else {}, desc=f"train {method}",
        progress=progress)
    return {"method": method, "steps": step, "samples": len(builder), "parks": parks, "trajectories": len(records),
            "frames": int(len(store.frames)), "skipped": skipped, "metric_waypoint_spacing": spacing,
            "losses": losses[-1:], "seconds": seconds,
            "parameters": model.parameter_count()}
