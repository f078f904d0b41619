"""Training the traversability U-Net and its path head on labelled crops (resumable, with a loss curve)."""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch

from kiterunner.errors import ConfigError, DatasetError
from kiterunner.global_planner.config import GlobalPlannerConfig
from kiterunner.global_planner.labels import NEGATIVE, NO_DATA, POSITIVE, UNLABELLED, MapSample, load_training_maps, \
    map_trajectories
from kiterunner.global_planner.model import TraversabilityUNet, checked_input_stats, focal_loss_logits
from kiterunner.global_planner.raster import normalise

STATE_FILE = "train_state.pt"
HISTORY_FILE = "history.json"


def colour_stats(samples: list[MapSample]) -> dict:
    """Per-channel mean and std of the valid pixels of the training maps (0..1 colours)."""
    tot = np.zeros(3)
    sq = np.zeros(3)
    cnt = 0
    for s in samples:
        v = s.valid
        c = s.colour[:, v].astype(np.float64) / 255.0
        tot += c.sum(axis=1)
        sq += (c**2).sum(axis=1)
        cnt += c.shape[1]
    if cnt == 0:
        raise ConfigError("the training maps hold no valid pixels")
    mean = tot / cnt
    std = np.sqrt(np.maximum(sq / cnt - mean**2, 1e-6))
    return {"mean": mean.tolist(), "std": std.tolist()}


def _crop(arr: np.ndarray, r0: int, c0: int, size: int, fill) -> np.ndarray:
    """arr[..., r0:r0+size, c0:c0+size] with out-of-range parts filled."""
    h, w = arr.shape[-2:]
    out = np.full(arr.shape[:-2] + (size, size), fill, dtype=arr.dtype)
    rs, cs = max(r0, 0), max(c0, 0)
    re, ce = min(r0 + size, h), min(c0 + size, w)
    if rs < re and cs < ce:
        out[..., rs - r0:re - r0, cs - c0:ce - c0] = arr[..., rs:re, cs:ce]
    return out


def _augment_points(pts: np.ndarray, k: int, flip: bool, size: int) -> np.ndarray:
    """Continuous (col,row) points under the same rot90(k) and horizontal flip applied to the crop."""
    x, y = pts[..., 0].copy(), pts[..., 1].copy()
    for _ in range(k):  # np.rot90 (counter-clockwise): new (row, col) = (size - col, row)
        x, y = y, size - x
    if flip:
        x = size - x
    return np.stack([x, y], axis=-1)


class CropSampler:
    """Random labelled crops with flips, rotations and colour jitter; candidate segments inside each crop."""

    def __init__(self, samples: list[MapSample], config: GlobalPlannerConfig, stats: dict, seed: int) -> None:
        self.samples = samples
        self.config = config
        self.stats = stats
        self.rng = np.random.default_rng(seed)

    def batch(self) -> dict[str, torch.Tensor]:
        cfg, rng, size = self.config, self.rng, self.config.crop_px
        xs, labels, seg_px, seg_robot, seg_label, seg_item = [], [], [], [], [], []
        for b in range(cfg.batch_size):
            s = self.samples[int(rng.integers(len(self.samples)))]
            h, w = s.label.shape
            u = rng.random()
            if u < cfg.on_path_crop_fraction:
                near = s.centres
            elif u < cfg.on_path_crop_fraction + cfg.on_contact_crop_fraction:
                near = s.contacts
            else:
                near = ()
            if len(near):
                cc, cr = near[int(rng.integers(len(near)))]
                c0 = int(cc + rng.uniform(-0.4, 0.4) * size - size / 2)
                r0 = int(cr + rng.uniform(-0.4, 0.4) * size - size / 2)
            else:
                m = cfg.edge_margin_px
                c0 = int(rng.integers(-m, max(w - size + m, -m + 1)))
                r0 = int(rng.integers(-m, max(h - size + m, -m + 1)))
            colour = _crop(s.colour, r0, c0, size, 0).astype(np.float32) / 255.0
            valid = _crop(s.valid, r0, c0, size, False)
            label = _crop(s.label, r0, c0, size, NO_DATA)
            # colour jitter: per-channel gain, brightness, contrast and a little noise
            gain = rng.uniform(0.9, 1.1, (3, 1, 1)) * rng.uniform(0.85, 1.15)
            mean = colour.mean(axis=(1, 2), keepdims=True)
            contrast = rng.uniform(0.8, 1.2)
            colour = ((colour - mean) * contrast + mean) * gain + rng.uniform(-0.05, 0.05)
            colour = colour + rng.normal(0, 0.01, colour.shape)
            colour = np.clip(colour, 0, 1).astype(np.float32)
            k, flip = int(rng.integers(4)), bool(rng.random() < 0.5)
            colour = np.rot90(colour, k, axes=(1, 2))
            valid = np.rot90(valid, k)
            label = np.rot90(label, k)
            if flip:
                colour, valid, label = colour[:, :, ::-1], valid[:, ::-1], label[:, ::-1]
            xs.append(normalise(torch.from_numpy(colour.copy()), torch.from_numpy(valid.astype(np.float32)),
                                self.stats["mean"], self.stats["std"]))
            labels.append(torch.from_numpy(label.astype(np.int64)))
            # candidate segments fully inside the crop, positives and the rest in equal shares
            local = s.seg_px - np.array([c0, r0], np.float32)
            inside = ((local >= 1.0) & (local <= size - 1.0)).all(axis=(1, 2))
            chosen = []
            for want in (s.seg_label == POSITIVE, s.seg_label != POSITIVE):
                idx = np.flatnonzero(inside & want)
                if len(idx):
                    chosen.append(rng.choice(idx, min(len(idx), cfg.segments_per_crop // 2), replace=False))
            if chosen:
                idx = np.concatenate(chosen)
                seg_px.append(_augment_points(local[idx], k, flip, size))
                seg_robot.append(s.seg_robot[idx])
                seg_label.append(s.seg_label[idx])
                seg_item.append(np.full(len(idx), b))
        out = {"x": torch.stack(xs), "label": torch.stack(labels)}
        if seg_px:
            out["seg_px"] = torch.from_numpy(np.concatenate(seg_px).astype(np.float32))
            out["seg_robot"] = torch.from_numpy(np.concatenate(seg_robot).astype(np.float32))
            out["seg_label"] = torch.from_numpy(np.concatenate(seg_label).astype(np.int64))
            out["seg_item"] = torch.from_numpy(np.concatenate(seg_item).astype(np.int64))
        return out


def pu_focal_loss(logits: torch.Tensor, label: torch.Tensor, config: GlobalPlannerConfig) -> torch.Tensor:
    """Weighted PU focal loss (the path head): mean focal loss of each labelled class, plus unlabelled_weight x the
    negative-class loss of the unlabelled. Per-class means keep the balance independent of the label counts."""
    lam, gamma = config.focal_lambda, config.focal_gamma
    total = logits.new_zeros(())
    classes = ((POSITIVE, 1.0, 1.0), (NEGATIVE, 0.0, 1.0), (UNLABELLED, 0.0, config.unlabelled_weight))
    for cls, target, weight in classes:
        mask = label == cls
        if weight > 0 and mask.any():
            sel = logits[mask]
            total = total + weight * focal_loss_logits(sel, torch.full_like(sel, target), lam, gamma).mean()
    return total


def nnpu_focal_loss(logits: torch.Tensor, label: torch.Tensor, config: GlobalPlannerConfig) -> torch.Tensor:
    """Non-negative PU risk (Kiryo et al. 2017) with focal losses, for the map:
    pi E_P[L+] + max(0, E_M[L-] - pi E_P[L-]) + E_N[L-], where P are footprint pixels, M all valid pixels (a sample
    of the map's marginal), N bump contacts and pi = class_prior. The middle term is the loss of the map's
    untraversable share: pushing down only what does not look like where the robot drove."""
    lam, gamma = config.focal_lambda, config.focal_gamma
    pi = config.class_prior
    total = logits.new_zeros(())
    pos = logits[label == POSITIVE]
    marginal = logits[label != NO_DATA]
    if len(pos):
        total = total + pi * focal_loss_logits(pos, torch.ones_like(pos), lam, gamma).mean()
    if len(marginal):
        neg_risk = focal_loss_logits(marginal, torch.zeros_like(marginal), lam, gamma).mean()
        if len(pos):
            neg_risk = neg_risk - pi * focal_loss_logits(pos, torch.zeros_like(pos), lam, gamma).mean()
        total = total + torch.clamp(neg_risk, min=0.0)
    neg = logits[label == NEGATIVE]
    if len(neg):
        total = total + focal_loss_logits(neg, torch.zeros_like(neg), lam, gamma).mean()
    return total


def training_loss(model: TraversabilityUNet, batch: dict[str, torch.Tensor],
                  config: GlobalPlannerConfig) -> tuple[torch.Tensor, dict[str, float]]:
    logits, features = model(batch["x"].contiguous(memory_format=torch.channels_last))
    map_loss = nnpu_focal_loss(logits[:, 0], batch["label"], config)
    path_loss = logits.new_zeros(())
    if "seg_px" in batch and config.path_loss_weight > 0:
        seg_logits = model.path_logits(features, logits, batch["seg_px"], batch["seg_robot"], batch["seg_item"])
        path_loss = pu_focal_loss(seg_logits, batch["seg_label"], config)
    loss = map_loss + config.path_loss_weight * path_loss
    return loss, {"loss": loss.item(), "map_loss": map_loss.item(), "path_loss": path_loss.item()}


def _lr_at(step: int, config: GlobalPlannerConfig) -> float:
    warm = min(100, config.steps // 10 + 1)
    if step < warm:
        return config.learning_rate * (step + 1) / warm
    t = (step - warm) / max(config.steps - warm, 1)
    return config.learning_rate * (0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(t, 1.0))))


def save_loss_curve(history: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([h["step"] for h in history])
    fig, ax = plt.subplots(figsize=(7, 4))
    for key in ("loss", "map_loss", "path_loss"):
        vals = np.array([h[key] for h in history])
        k = max(1, len(vals) // 50)
        smooth = np.convolve(vals, np.ones(k) / k, mode="valid")
        ax.plot(steps[k - 1:], smooth, label=key)
    ax.set_xlabel("step")
    ax.set_ylabel("focal loss")
    ax.set_yscale("log")
    ax.legend()
    ax.set_title("Global Planner training")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def train_split_only(by_map: dict[str, list], data_dir: str | Path, splits_dir: str | Path) -> dict[str, list]:
    """`by_map` restricted to the trajectories of the train split in `splits_dir`."""
    from kiterunner.data.visualnav import VisualNavDataset, split_datasets

    keep = {name for parent, dataset in split_datasets(splits_dir)
            for name in VisualNavDataset(data_dir, dataset_name=dataset, split="train", splits_dir=parent,
                                         on_error="skip").names}
    by_map = {rel: [r for r in recs if r.name in keep] for rel, recs in by_map.items()}
    by_map = {rel: recs for rel, recs in by_map.items() if recs}
    if not by_map:
        raise DatasetError(f"no trajectory of the train split in {splits_dir} names an orthophoto")
    return by_map


def train(data_dir: str | Path, out_dir: str | Path, config: GlobalPlannerConfig, *, threads: int = 1,
          command: str | None = None, max_minutes: float | None = None, progress: bool = True,
          splits_dir: str | Path | None = None) -> Path:
    """Train into out_dir; a re-run with the same config continues from its last saved step. Every trajectory of
    the dataset labels the maps, or only those of the train split in `splits_dir` (see load_dataset)."""
    from tqdm import tqdm

    from kiterunner.global_planner.model import CONFIG_FILE, CheckpointError
    from kiterunner.outputs import check_output_dir, prepare_output_dir, read_resume_state

    # Everything is checked before the folder is made: the folder, the run it holds, then the data.
    out = check_output_dir(out_dir, "gp train")
    state_path = out / STATE_FILE
    if (out / CONFIG_FILE).exists():
        try:
            saved = GlobalPlannerConfig.from_dict(json.loads((out / CONFIG_FILE).read_text()))
        except (ValueError, UnicodeDecodeError) as exc:  # ConfigError is a ValueError too
            raise CheckpointError(f"cannot resume global planner training: {out / CONFIG_FILE} is corrupt ({exc}); "
                                  "delete the folder to train anew") from None
        if dataclasses.replace(saved, steps=config.steps) != config:  # more steps may be asked of a run
            raise CheckpointError(f"{out} holds a run with another configuration; use a new folder to train anew")
    # Read the resume state before the (slow) data: a corrupt or planted one is refused at once.
    state = read_resume_state(state_path, "global planner training") if state_path.exists() else None
    by_map = map_trajectories(data_dir)  # refuses a dataset without maps, or with held-out parks
    if splits_dir is not None:
        by_map = train_split_only(by_map, data_dir, splits_dir)
    torch.set_num_threads(threads)
    prepare_output_dir(out, "gp train")
    torch.manual_seed(config.seed)
    samples = load_training_maps(data_dir, config, progress=progress, by_map=by_map)
    stats = colour_stats(samples)
    model = TraversabilityUNet(config).to(memory_format=torch.channels_last)  # faster CPU convolutions
    opt = torch.optim.AdamW(model.parameters(), lr=config.learning_rate, weight_decay=config.weight_decay)
    history: list[dict] = []
    step = 0
    elapsed_before = 0.0
    if state is not None:
        model.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        step = int(state["step"])
        elapsed_before = float(state.get("elapsed_s", 0.0))
        history = json.loads((out / HISTORY_FILE).read_text()) if (out / HISTORY_FILE).exists() else []
        if "stats" in state:
            try:
                stats = checked_input_stats(state["stats"])
            except ConfigError as exc:
                raise CheckpointError(f"cannot resume global planner training: {state_path}: {exc}") from None
    sampler = CropSampler(samples, config, stats, seed=config.seed + step)
    n_pos = int(sum((s.label == POSITIVE).sum() for s in samples))
    n_neg = int(sum((s.label == NEGATIVE).sum() for s in samples))

    def save(final: bool) -> None:
        tmp = out / f".{STATE_FILE}.tmp"
        torch.save({"model": model.state_dict(), "optimizer": opt.state_dict(), "step": step, "stats": stats,
                    "elapsed_s": elapsed_before + time.time() - t0}, tmp)
        tmp.replace(state_path)
        (out / HISTORY_FILE).write_text(json.dumps(history))
        model.save_pretrained(out, stats, fp16=final)
        if history:
            save_loss_curve(history, out / "loss_curve.png")
        kinds = sorted({s.kind for s in samples})
        info = {
            "command": command or " ".join(sys.argv),
            "data_dir": str(Path(data_dir).resolve()),
            "maps": len(samples), "park_kinds": kinds,
            "park_seeds": {k: sorted({int(s.seed) for s in samples if s.kind == k and s.seed is not None})
                           for k in kinds},
            "trajectory_segments": int(sum(len(s.seg_label) for s in samples)),
            "positive_pixels": n_pos, "negative_pixels": n_neg,
            "labels": "positives: robot footprint discs along driven positions; negatives: bump contact discs; "
                      f"rest unlabelled (non-negative PU risk, class prior {config.class_prior}); "
                      "no simulator ground truth",
            "steps_done": step, "steps_planned": config.steps, "threads": threads,
            "wall_time_s": round(elapsed_before + time.time() - t0, 1),
            "final_loss": float(np.mean([h["loss"] for h in history[-50:]])) if history else None,
            "weights": "fp16" if final else "fp32",
        }
        (out / "training.json").write_text(json.dumps(info, indent=2))

    t0 = time.time()
    model.train()
    bar = tqdm(total=config.steps, initial=step, desc="gp train", unit="step", disable=not progress)
    try:
        while step < config.steps:
            if max_minutes is not None and (time.time() - t0) > 60 * max_minutes:
                break
            for group in opt.param_groups:
                group["lr"] = _lr_at(step, config)
            batch = sampler.batch()
            loss, parts = training_loss(model, batch, config)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 5.0)
            opt.step()
            step += 1
            history.append({"step": step, **parts})
            bar.update(1)
            bar.set_postfix(loss=f"{parts['loss']:.4f}")
            if step % 100 == 0:
                save(final=False)
    finally:
        bar.close()
    model.eval()
    save(final=step >= config.steps)
    return out
