"""`kiterunner clearance train`: fit `ClearanceNet` to a dataset's frames and map-derived arc labels."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from kiterunner.clearance.config import ClearanceConfig, ClearanceTrainConfig
from kiterunner.clearance.labels import ClearanceData, load_clearance_data
from kiterunner.classification import auroc
from kiterunner.clearance.model import ClearanceNet
from kiterunner.errors import DatasetError
from kiterunner.local_planner.train import save_loss_curve


def split_maps(n_maps: int, val_fraction: float, seed: int) -> np.ndarray:
    """bool [n_maps]: the held-out maps (whole parks, so no held-out frame shares a park with a training one)."""
    held = np.zeros(n_maps, dtype=bool)
    k = int(round(val_fraction * n_maps))
    if val_fraction > 0 and n_maps >= 2:
        held[np.random.default_rng(seed).permutation(n_maps)[:max(1, min(k, n_maps - 1))]] = True
    return held


def evaluate(model: ClearanceNet, frames: np.ndarray, blocked: np.ndarray, batch: int = 512) -> dict:
    """Mean per-arc AUC, and recall / precision of 'blocked' at probability 0.5, on held-out frames."""
    model.eval()
    with torch.no_grad():
        p = np.concatenate([torch.sigmoid(model(_batch(frames[i:i + batch]))).numpy()
                            for i in range(0, len(frames), batch)])
    aucs = [auroc(p[:, a], blocked[:, a]) for a in range(blocked.shape[1])]
    pred, y = p > 0.5, blocked.astype(bool)
    tp = int((pred & y).sum())
    return {"frames": int(len(frames)), "blocked_rate": round(float(y.mean()), 4),
            "mean_arc_auc": round(float(np.nanmean(aucs)), 4),
            "recall": round(tp / max(int(y.sum()), 1), 4), "precision": round(tp / max(int(pred.sum()), 1), 4)}


def _batch(frames: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(frames)).permute(0, 3, 1, 2).float().div_(255.0)


def fit(data: ClearanceData, config: ClearanceConfig, train_cfg: ClearanceTrainConfig, *, progress: bool = True
        ) -> tuple[ClearanceNet, list[dict], dict, np.ndarray]:
    """(model, loss history, held-out metrics or {}, held-out map mask): the training loop, deterministic per seed."""
    from tqdm import tqdm

    torch.manual_seed(train_cfg.seed)
    rng = np.random.default_rng(train_cfg.seed)
    held = split_maps(len(data.maps), train_cfg.val_fraction, train_cfg.seed)
    val = held[data.map_index]
    train_idx = np.flatnonzero(~val)
    if len(train_idx) == 0:
        raise DatasetError("no training frames are left after holding out the validation maps")
    model = ClearanceNet(config)
    opt = torch.optim.AdamW(model.parameters(), lr=train_cfg.lr, weight_decay=train_cfg.weight_decay)
    per_epoch = max(1, len(train_idx) // train_cfg.batch_size)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, train_cfg.lr, total_steps=train_cfg.epochs * per_epoch)
    labels = torch.from_numpy(data.blocked.astype(np.float32))
    history = []
    bar = tqdm(total=train_cfg.epochs * per_epoch, desc="clearance", unit="step", disable=not progress)
    for _ in range(train_cfg.epochs):
        model.train()
        order = rng.permutation(train_idx)
        for b in range(per_epoch):
            ix = order[b * train_cfg.batch_size:(b + 1) * train_cfg.batch_size]
            x, y = _batch(data.frames[ix]), labels[ix].clone()
            flip = torch.from_numpy(rng.random(len(ix)) < 0.5)
            x[flip] = x[flip].flip(-1)  # a mirrored view: the mirrored arcs (the lattice is symmetric)
            y[flip] = y[flip].flip(-1)
            loss = nn.functional.binary_cross_entropy_with_logits(model(x), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            value = float(loss.detach())
            history.append({"step": len(history), "loss": value})
            bar.update(1)
            bar.set_postfix(loss=f"{value:.3f}")
    bar.close()
    metrics = evaluate(model, data.frames[val], data.blocked[val]) if val.any() else {}
    return model.eval(), history, metrics, held


def train_clearance(data_dir: str | Path, out_dir: str | Path, config: ClearanceConfig | None = None,
                    train_cfg: ClearanceTrainConfig | None = None, *, global_planner: str | None = None,
                    command: str | None = None, progress: bool = True) -> dict:
    """Label the dataset, train, and write the checkpoint (fp16), training.json and loss_curve.png to out_dir."""
    from kiterunner.outputs import atomic_write_bytes, prepare_output_dir

    config, train_cfg = config or ClearanceConfig(), train_cfg or ClearanceTrainConfig()
    out = prepare_output_dir(out_dir, "clearance checkpoint")
    t0 = time.perf_counter()
    data = load_clearance_data(data_dir, config, train_cfg.frame_every, global_planner=global_planner,
                               progress=progress)
    model, history, metrics, held = fit(data, config, train_cfg, progress=progress)
    model.save_pretrained(out)
    report = {
        "command": command,
        "data": str(Path(data_dir).resolve()),
        "global_planner": global_planner or "shipped",
        "train": train_cfg.__dict__,
        "frames": int(len(data.frames)), "train_frames": int((~held[data.map_index]).sum()),
        "train_maps": [m for m, h in zip(data.maps, held) if not h],
        "held_out_maps": [m for m, h in zip(data.maps, held) if h],
        "blocked_rate": round(float(data.blocked.mean()), 4),
        "blocked_by_moving_rate": round(float(data.by_moving.mean()), 4),  # pedestrians and vehicles recorded
        "held_out": metrics,
        "final_loss": round(float(np.mean([h["loss"] for h in history[-50:]])), 4),
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    atomic_write_bytes(out / "training.json", json.dumps(report, indent=2).encode())
    save_loss_curve(out / "loss_curve.png", history)
    return report
