"""Evaluating the Global Planner against the simulator's ground truth on parks never used in training.

This module may import the world (the simulator) and its ground truth; the planner itself never does."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass

import numpy as np

from kiterunner.catalogue import HELD_OUT_MIN_SEED
from kiterunner.classification import auroc
from kiterunner.errors import ConfigError


def iou_f1(pred: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """IoU and F1 of the positive (traversable) class."""
    pred, truth = np.asarray(pred, bool), np.asarray(truth, bool)
    tp = float((pred & truth).sum())
    fp = float((pred & ~truth).sum())
    fn = float((~pred & truth).sum())
    iou = tp / max(tp + fp + fn, 1.0)
    f1 = 2 * tp / max(2 * tp + fp + fn, 1.0)
    return iou, f1


def parse_seeds(text: str) -> list[int]:
    from kiterunner.data.collect import parse_seed_range

    return list(parse_seed_range(text))


@dataclass
class ParkResult:
    kind: str
    seed: int
    map_kind: str
    iou: float
    f1: float
    iou_blocked: float  # IoU of the untraversable class: informative where the ground truth is mostly traversable
    auroc: float
    traversable_fraction: float
    seconds: float
    iou_calibrated: float | None = None


def park_prediction(kind: str, seed: int, map_kind: str, model, stats, size_m: float = 200.0,
                    ortho_resolution_m: float = 0.1) -> tuple[np.ndarray, np.ndarray, float]:
    """(probabilities on the orthophoto grid, ground-truth traversable, seconds to map) for one generated park.
    The satellite map is predicted at its own coarser grid and brought to the orthophoto grid bilinearly."""
    import torch
    import torch.nn.functional as F

    from kiterunner.global_planner.inference import predict_array
    from kiterunner.world import ParkConfig, generate_park, traversability_map
    from kiterunner.world.render import ParkRenderer, degrade_to_satellite

    park = generate_park(ParkConfig(kind=kind, seed=seed, size_m=size_m))
    truth = traversability_map(park, ortho_resolution_m).traversable
    with ParkRenderer(park) as renderer:
        if map_kind == "uav":
            image, res = renderer.orthophoto(ortho_resolution_m), ortho_resolution_m
        else:
            res = 0.5
            image = degrade_to_satellite(renderer.orthophoto(res, satellite=True), park.config.seed)
    rgb = np.ascontiguousarray(image.transpose(2, 0, 1))
    t0 = time.perf_counter()
    prob = predict_array(model, stats, rgb, np.ones(rgb.shape[1:], bool), res)
    seconds = time.perf_counter() - t0
    if prob.shape != truth.shape:
        prob = F.interpolate(torch.from_numpy(prob)[None, None], size=truth.shape, mode="bilinear",
                             align_corners=False)[0, 0].numpy()
    return prob, truth, seconds


def best_threshold(probs: list[np.ndarray], truths: list[np.ndarray]) -> float:
    """Threshold maximising the pooled traversable-class IoU (for calibration on TRAINING parks only)."""
    grid = np.linspace(0.05, 0.95, 19)
    p = np.concatenate([x.ravel() for x in probs])
    t = np.concatenate([x.ravel() for x in truths])
    ious = [iou_f1(p >= th, t)[0] for th in grid]
    return float(grid[int(np.argmax(ious))])


def evaluate(kind: str, seeds: list[int], map_kind: str = "uav", checkpoint: str | None = None,
             calibrate_seeds: list[int] | None = None, size_m: float = 200.0) -> dict:
    """Metrics per held-out park and pooled over all of them; optional threshold calibrated on training parks."""
    from kiterunner.global_planner import load_planner

    if map_kind not in ("uav", "satellite"):
        raise ConfigError(f"map must be 'uav' or 'satellite', got {map_kind!r}")
    bad = [s for s in seeds if s < HELD_OUT_MIN_SEED]
    if bad:
        raise ConfigError(f"evaluation parks must be held out (seed >= {HELD_OUT_MIN_SEED}); got {bad}")
    if calibrate_seeds and any(s >= HELD_OUT_MIN_SEED for s in calibrate_seeds):
        raise ConfigError(f"calibration uses training parks only (seed < {HELD_OUT_MIN_SEED})")
    model, stats = load_planner(checkpoint)
    threshold = None
    if calibrate_seeds:
        cal = [park_prediction(kind, s, map_kind, model, stats, size_m)[:2] for s in calibrate_seeds]
        threshold = best_threshold([c[0] for c in cal], [c[1] for c in cal])
    results, all_p, all_t = [], [], []
    for seed in seeds:
        prob, truth, seconds = park_prediction(kind, seed, map_kind, model, stats, size_m)
        iou, f1 = iou_f1(prob >= 0.5, truth)
        iou_blocked = iou_f1(prob < 0.5, ~truth)[0]
        r = ParkResult(kind, seed, map_kind, iou, f1, iou_blocked, auroc(prob, truth), float(truth.mean()), seconds)
        if threshold is not None:
            r.iou_calibrated = iou_f1(prob >= threshold, truth)[0]
        results.append(r)
        all_p.append(prob[::2, ::2].ravel())  # pooled AUROC on a 1-in-4 subsample keeps memory small
        all_t.append(truth[::2, ::2].ravel())
    pooled_iou = float(np.mean([r.iou for r in results]))
    summary = {
        "kind": kind, "map": map_kind, "seeds": seeds,
        "iou": pooled_iou, "f1": float(np.mean([r.f1 for r in results])),
        "iou_blocked": float(np.mean([r.iou_blocked for r in results])),
        "auroc": auroc(np.concatenate(all_p), np.concatenate(all_t)),
        "auroc_mean": float(np.mean([r.auroc for r in results])),
        "traversable_fraction": float(np.mean([r.traversable_fraction for r in results])),
        "all_traversable_iou": float(np.mean([r.traversable_fraction for r in results])),
        "seconds_per_map": float(np.median([r.seconds for r in results])),
        "per_park": [r.__dict__ for r in results],
    }
    if threshold is not None:
        summary["calibrated_threshold"] = threshold
        summary["calibration_seeds"] = calibrate_seeds
        summary["iou_calibrated"] = float(np.mean([r.iou_calibrated for r in results]))
    return summary


def run_eval(kind: str, seeds: str, map_kind: str = "uav", checkpoint: str | None = None,
             calibrate_seeds: str | None = None, size_m: float = 200.0, threads: int = 2) -> dict:
    """`kiterunner gp eval`: prints a table and a final JSON line."""
    import torch

    torch.set_num_threads(threads)
    summary = evaluate(kind, parse_seeds(seeds), map_kind, checkpoint,
                       parse_seeds(calibrate_seeds) if calibrate_seeds else None, size_m)
    cal = "iou@cal" if "calibrated_threshold" in summary else ""
    print(f"{'park':>28s} {'IoU':>6s} {'F1':>6s} {'IoU-bl':>6s} {'AUROC':>6s} {'trav%':>6s} {cal:>8s}")
    for r in summary["per_park"]:
        extra = f"{r['iou_calibrated']:8.3f}" if r["iou_calibrated"] is not None else ""
        print(f"{r['kind'] + ' ' + str(r['seed']) + ' ' + r['map_kind']:>28s} {r['iou']:6.3f} {r['f1']:6.3f} "
              f"{r['iou_blocked']:6.3f} {r['auroc']:6.3f} {100 * r['traversable_fraction']:6.1f} {extra}")
    print(f"{'mean':>28s} {summary['iou']:6.3f} {summary['f1']:6.3f} {summary['iou_blocked']:6.3f} "
          f"{summary['auroc']:6.3f} "
          f"{100 * summary['traversable_fraction']:6.1f}"
          + (f" {summary['iou_calibrated']:8.3f} (threshold {summary['calibrated_threshold']:.2f} from training "
             f"parks {summary['calibration_seeds']})" if cal else ""))
    print("(IoU/F1 of the traversable class, IoU-bl of the untraversable one, threshold 0.5; all-traversable "
          "baseline IoU = traversable fraction; AUROC pooled over all pixels of the parks)")
    line = {k: v for k, v in summary.items() if k != "per_park"}
    print(json.dumps(line))
    return summary


def path_head_eval(data_dir: str, checkpoint: str | None = None, max_maps: int | None = None) -> dict:
    """The path head on held-out drives (park seeds >= 1000), against the ground truth: among the candidates that
    are not real drives (turned-away synthetic ones and the ones into bumps), AUROC of its probability for those
    that stay on ground-truth traversable pixels against those that cross untraversable ones; and the same for
    real future segments against the crossing ones. Beside each, the map-only score mean P_m over the waypoints."""
    from pathlib import Path

    import torch

    from kiterunner.data.visualnav import VisualNavDataset
    from kiterunner.global_planner import load_planner
    from kiterunner.global_planner.labels import POSITIVE, build_map_sample
    from kiterunner.global_planner.raster import normalise
    from kiterunner.world import ParkConfig, generate_park, traversability_map

    model, stats = load_planner(checkpoint)
    ds = VisualNavDataset(data_dir, on_error="skip")
    by_map: dict = {}
    for rec in ds:
        extras = rec.extras or {}
        if extras.get("map") and int((extras.get("park") or {}).get("seed", -1)) >= HELD_OUT_MIN_SEED:
            by_map.setdefault(extras["map"], []).append(rec)
    head_scores, map_scores, labels = [], [], []
    rng = np.random.default_rng(0)
    for rel in sorted(by_map)[:max_maps]:
        sample = build_map_sample(Path(data_dir) / rel, by_map[rel], model.config, rng)
        park = generate_park(ParkConfig(kind=sample.kind, seed=int(sample.seed)))
        truth = traversability_map(park, model.config.resolution_m).traversable  # on the model grid
        valid = torch.from_numpy(sample.valid.astype(np.float32))
        x = normalise(torch.from_numpy(sample.colour).float() / 255.0, valid, stats["mean"], stats["std"])[None]
        h, w = truth.shape
        c = np.floor(sample.seg_px[..., 0]).astype(int)
        r = np.floor(sample.seg_px[..., 1]).astype(int)
        inside = ((c >= 0) & (c < w) & (r >= 0) & (r < h)).all(axis=1)
        blocked = np.zeros(len(c), bool)
        blocked[inside] = ~truth[r[inside], c[inside]].all(axis=1)
        real = sample.seg_label == POSITIVE
        keep = inside & (~real | ~blocked)
        if not keep.any():
            continue
        with torch.no_grad():
            logits, feats = model(x)
            px = torch.from_numpy(sample.seg_px[keep])
            head = torch.sigmoid(model.path_logits(feats, logits, px, torch.from_numpy(sample.seg_robot[keep]),
                                                   torch.zeros(int(keep.sum()), dtype=torch.long))).numpy()
        pm = torch.sigmoid(logits[0, 0]).numpy()
        map_scores.append(pm[r[keep], c[keep]].mean(axis=1))
        head_scores.append(head)
        labels.append(np.stack([real[keep], blocked[keep]], axis=1))
    if not labels:
        raise ConfigError(f"{data_dir}: no held-out drives (park seed >= {HELD_OUT_MIN_SEED}) with maps")
    lab = np.concatenate(labels)
    head, pm = np.concatenate(head_scores), np.concatenate(map_scores)
    real, blocked = lab[:, 0], lab[:, 1]
    synth = ~real
    return {"synthetic_free": int((synth & ~blocked).sum()), "synthetic_blocked": int((synth & blocked).sum()),
            "real": int(real.sum()),
            "head_auroc_synthetic_free_vs_blocked": auroc(head[synth], ~blocked[synth]),
            "map_auroc_synthetic_free_vs_blocked": auroc(pm[synth], ~blocked[synth]),
            "head_auroc_real_vs_blocked": auroc(head[real | blocked], real[real | blocked]),
            "map_auroc_real_vs_blocked": auroc(pm[real | blocked], real[real | blocked])}
