"""LiT-style contrastive training of the kite matcher's image tower on a landmark-views dataset.

The dataset (kiterunner.data.landmark_views) gives, for each image, what is in it: a landmark (its names,
colour and size) or a background class (phrases). Captions are worded here from that: name or synonym,
with or without the attributes, inside one of several templates. All captions are embedded once by the frozen
text tower (cached in the output folder). The loss is a symmetric InfoNCE with a learned temperature where a
caption counts as positive for every image it truthfully describes (same type; colour and size only when the
caption mentions them), so two views of blue kiosks are not pushed apart.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from kiterunner.errors import ConfigError, DatasetError
from kiterunner.language.matching_kite import ImageTower, KiteMatcher, KiteMatcherConfig, TextTower
from kiterunner.outputs import atomic_write_bytes, read_resume_state

LANDMARK_TEMPLATES = ("{}", "a {}", "the {}", "a photo of the {}", "the {} near the path", "a view of a {}",
                      "go to the {}")
BACKGROUND_TEMPLATES = ("{}", "a photo of {}", "a view of {}")


@dataclass(frozen=True)
class TrainConfig:
    steps: int = 3000
    batch_size: int = 128
    lr: float = 2e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 100
    val_fraction: float = 0.08
    eval_every: int = 250
    seed: int = 0
    threads: int = 1

    def __post_init__(self) -> None:
        if self.steps < 1 or self.batch_size < 4:
            raise ConfigError("steps must be >= 1 and batch_size >= 4")
        if not self.lr > 0 or self.weight_decay < 0:
            raise ConfigError("lr must be > 0 and weight_decay >= 0")
        if not 0.0 < self.val_fraction < 0.5:
            raise ConfigError("val_fraction must be within (0, 0.5)")
        if self.eval_every < 1 or self.threads < 1 or self.warmup_steps < 0:
            raise ConfigError("eval_every and threads must be >= 1, warmup_steps >= 0")


def _attribute_phrases(label: dict) -> list[tuple[str, bool, bool]]:
    """(descriptor, mentions colour, mentions size) for each name of a landmark."""
    colour, size = label.get("colour", ""), label.get("size", "")
    out = []
    for name in label["names"]:
        words = name.split()
        has_colour = bool(colour) and colour in words
        options = [([], has_colour, False)]
        if colour and not has_colour:
            options.append(([colour], True, False))
        if size:
            options.append(([size], has_colour, True))
            if colour and not has_colour:
                options.append(([size, colour], True, True))
        for pre, mc, ms in options:
            out.append((" ".join(pre + [name]), mc, ms))
    return out


def landmark_captions(label: dict) -> list[tuple[str, bool, bool]]:
    return [(t.format(d), mc, ms) for d, mc, ms in _attribute_phrases(label) for t in LANDMARK_TEMPLATES]


def background_captions(label: dict) -> list[str]:
    return [t.format(p) for p in label["phrases"] for t in BACKGROUND_TEMPLATES]


@dataclass
class CaptionBank:
    """Every caption string, what it says (type, colour or '', size or ''), and the captions of each image."""

    texts: list[str]
    text_type: np.ndarray  # [T] int: index into `types`
    text_colour: np.ndarray  # [T] int: index into `colours`, -1 = not mentioned
    text_size: np.ndarray  # [T] int, -1 = not mentioned
    image_type: np.ndarray  # [N]
    image_colour: np.ndarray  # [N]
    image_size: np.ndarray  # [N]
    image_captions: list[np.ndarray]  # per image: indices into texts
    types: list[str]


def build_caption_bank(labels: list[dict]) -> CaptionBank:
    texts: dict[tuple[str, int, int, int], int] = {}
    types: dict[str, int] = {}
    colours: dict[str, int] = {}
    sizes: dict[str, int] = {}
    t_type, t_col, t_size, im_type, im_col, im_size, im_caps = [], [], [], [], [], [], []
    by_key: dict[tuple, np.ndarray] = {}

    def text_index(s: str, ty: int, c: int, z: int) -> int:
        key = (s, ty, c, z)
        if key not in texts:
            texts[key] = len(texts)
            t_type.append(ty), t_col.append(c), t_size.append(z)
        return texts[key]

    for lab in labels:
        landmark = lab["category"] == "landmark"
        ty = types.setdefault(("L:" if landmark else "B:") + lab["type"], len(types))
        c = colours.setdefault(lab.get("colour", ""), len(colours)) if landmark else -1
        z = sizes.setdefault(lab.get("size", ""), len(sizes)) if landmark else -1
        key = (ty, c, z)
        if key not in by_key:
            if landmark:
                idx = [text_index(s, ty, c if mc else -1, z if ms else -1) for s, mc, ms in landmark_captions(lab)]
            else:
                idx = [text_index(s, ty, -1, -1) for s in background_captions(lab)]
            by_key[key] = np.array(sorted(set(idx)))
        im_type.append(ty), im_col.append(c), im_size.append(z), im_caps.append(by_key[key])
    order = sorted(texts, key=texts.get)
    return CaptionBank(texts=[k[0] for k in order], text_type=np.array(t_type), text_colour=np.array(t_col),
                       text_size=np.array(t_size), image_type=np.array(im_type), image_colour=np.array(im_col),
                       image_size=np.array(im_size), image_captions=im_caps, types=sorted(types, key=types.get))


def positive_mask(bank: CaptionBank, images: np.ndarray, texts: np.ndarray) -> np.ndarray:
    """[B, T] bool: caption texts[j] truthfully describes image images[i]."""
    ty = bank.image_type[images][:, None] == bank.text_type[texts][None, :]
    tc = bank.text_colour[texts][None, :]
    tz = bank.text_size[texts][None, :]
    col = (tc < 0) | (bank.image_colour[images][:, None] == tc)
    size = (tz < 0) | (bank.image_size[images][:, None] == tz)
    return ty & col & size


def load_landmark_views(folders: str | Path | list) -> tuple[np.ndarray, list[dict]]:
    """Images and labels of one landmark-views folder, or of several in order."""
    if isinstance(folders, (list, tuple)):
        parts = [load_landmark_views(f) for f in folders]
        if not parts:
            raise DatasetError("no landmark-views folder given")
        return np.concatenate([p[0] for p in parts]), [l for p in parts for l in p[1]]
    folder = Path(folders)
    meta = folder / "dataset.json"
    if not meta.is_file():
        raise DatasetError(f"{folder} is not a landmark-views dataset (no dataset.json)")
    images, labels = [], []
    for name in json.loads(meta.read_text())["parks"]:
        jl = folder / "parks" / f"{name}.jsonl"
        if not jl.exists():
            continue
        with np.load(folder / "parks" / f"{name}.npz") as z:
            images.append(z["images"])
        labels += [json.loads(line) for line in jl.read_text().splitlines() if line]
    if not labels:
        raise DatasetError(f"{folder} holds no complete park yet")
    return np.concatenate(images), labels


def embed_captions(texts: list[str], cache_path: Path, tower: TextTower | None = None) -> np.ndarray:
    """Text-tower embeddings of every caption, cached on disk by string."""
    cached: dict[str, np.ndarray] = {}
    if cache_path.exists():
        with np.load(cache_path, allow_pickle=False) as z:
            cached = dict(zip(z["texts"].tolist(), z["embeddings"]))
    missing = [t for t in texts if t not in cached]
    if missing:
        tower = tower or TextTower()
        cached.update(zip(missing, tower.encode(missing)))
        import io

        buf = io.BytesIO()
        keys = sorted(cached)
        np.savez(buf, texts=np.array(keys), embeddings=np.stack([cached[k] for k in keys]).astype(np.float32))
        atomic_write_bytes(cache_path, buf.getvalue())
    return np.stack([cached[t] for t in texts]).astype(np.float32)


def _augment(x: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
    """Horizontal flips, shifts of up to 6 px and mild brightness/contrast changes (hue is kept: colours matter)."""
    b = x.shape[0]
    flip = torch.rand(b, generator=gen) < 0.5
    x = torch.where(flip[:, None, None, None], x.flip(3), x)
    pad = 6
    xp = torch.nn.functional.pad(x, (pad, pad, pad, pad), mode="replicate")
    dx, dy = torch.randint(0, 2 * pad + 1, (2,), generator=gen).tolist()
    x = xp[:, :, dy:dy + x.shape[2], dx:dx + x.shape[3]]
    gain = 1.0 + 0.25 * (torch.rand(b, 1, 1, 1, generator=gen) - 0.5)
    bias = 20.0 * (torch.rand(b, 1, 1, 1, generator=gen) - 0.5)
    return (x * gain + bias).clamp(0, 255)


def contrastive_loss(img: torch.Tensor, txt: torch.Tensor, pos: torch.Tensor, log_scale: torch.Tensor) -> torch.Tensor:
    """Symmetric multi-positive InfoNCE; pos[i, j] marks the texts that describe image i."""
    logits = img @ txt.T * log_scale.clamp(max=math.log(100.0)).exp()
    neg_inf = torch.finfo(logits.dtype).min
    i2t = torch.logsumexp(logits.masked_fill(~pos, neg_inf), 1) - torch.logsumexp(logits, 1)
    t2i = torch.logsumexp(logits.masked_fill(~pos, neg_inf), 0) - torch.logsumexp(logits, 0)
    return -(i2t.mean() + t2i.mean()) / 2


def _split(labels: list[dict], val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    parks = sorted({l["park"] for l in labels})
    rng = np.random.default_rng(seed)
    val_parks = set(rng.choice(parks, max(1, int(round(len(parks) * val_fraction))), replace=False).tolist())
    is_val = np.array([l["park"] in val_parks for l in labels])
    return np.flatnonzero(~is_val), np.flatnonzero(is_val)


def evaluate(tower: ImageTower, text_tower: TextTower, images: np.ndarray, labels: list[dict], idx: np.ndarray) -> dict:
    """On validation landmark views: is the right canonical description the best among all descriptions?"""
    lm = [i for i in idx if labels[i]["category"] == "landmark"]
    if not lm:
        return {}
    descs = sorted({labels[i]["description"] for i in lm})
    bg = sorted({labels[i]["phrases"][0] for i in idx if labels[i]["category"] == "background"})
    txt = torch.from_numpy(text_tower.encode(descs + bg))
    tower.eval()
    correct = 0
    with torch.inference_mode():
        for s in range(0, len(lm), 256):
            part = lm[s:s + 256]
            x = torch.from_numpy(images[part]).permute(0, 3, 1, 2).float()
            best = (tower(x) @ txt.T).argmax(1).numpy()
            correct += sum(int(descs[b] == labels[i]["description"]) if b < len(descs) else 0
                           for b, i in zip(best, part))
    tower.train()
    return {"val_landmark_top1": correct / len(lm), "val_landmark_views": len(lm)}


def train_matcher(data: str | Path | list, out: str | Path, model_cfg: KiteMatcherConfig | None = None,
                  train_cfg: TrainConfig | None = None, *, progress: bool = True) -> Path:
    """Train (or resume) the image tower; writes the matcher to `out` with training.json and loss_curve.png."""
    from kiterunner.outputs import prepare_output_dir

    model_cfg = model_cfg or KiteMatcherConfig()
    train_cfg = train_cfg or TrainConfig()
    torch.set_num_threads(train_cfg.threads)
    out = prepare_output_dir(out, "matcher train")
    images, labels = load_landmark_views(data)
    bank = build_caption_bank(labels)
    text_tower = TextTower()
    text_emb = torch.from_numpy(embed_captions(bank.texts, out / "text_cache.npz", text_tower))
    train_idx, val_idx = _split(labels, train_cfg.val_fraction, train_cfg.seed)

    torch.manual_seed(train_cfg.seed)
    tower = ImageTower(model_cfg)
    opt = torch.optim.AdamW(tower.parameters(), lr=train_cfg.lr, weight_decay=train_cfg.weight_decay)

    def lr_at(step: int) -> float:
        if step < train_cfg.warmup_steps:
            return train_cfg.lr * (step + 1) / train_cfg.warmup_steps
        f = (step - train_cfg.warmup_steps) / max(1, train_cfg.steps - train_cfg.warmup_steps)
        return train_cfg.lr * 0.5 * (1 + math.cos(math.pi * min(1.0, f)))

    ckpt = out / "resume.pt"
    step, history, evals = 0, [], []
    if ckpt.exists():
        state = read_resume_state(ckpt, "matcher training")
        if state.get("model_cfg") != json.dumps(asdict(model_cfg)) or state["train_cfg"] != json.dumps(asdict(train_cfg)):
            raise ConfigError(f"{ckpt} was made with another configuration; use a new --out folder")
        tower.load_state_dict(state["tower"])
        opt.load_state_dict(state["opt"])
        step, history, evals = int(state["step"]), list(state["history"]), json.loads(state["evals"])
    rng = np.random.default_rng([train_cfg.seed, step])
    gen = torch.Generator().manual_seed(train_cfg.seed * 1_000_003 + step)
    tower.train()
    t0 = time.time()
    bar = tqdm(total=train_cfg.steps, initial=step, desc="matcher train", disable=not progress)
    while step < train_cfg.steps:
        batch = rng.choice(train_idx, train_cfg.batch_size, replace=False)
        caps = np.array([rng.choice(bank.image_captions[i]) for i in batch])
        pos = torch.from_numpy(positive_mask(bank, batch, caps))
        x = _augment(torch.from_numpy(images[batch]).permute(0, 3, 1, 2).float(), gen)
        for g in opt.param_groups:
            g["lr"] = lr_at(step)
        loss = contrastive_loss(tower(x), text_emb[caps], pos, tower.log_scale)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        step += 1
        history.append(float(loss.detach()))
        bar.update(1)
        bar.set_postfix(loss=f"{np.mean(history[-50:]):.3f}", T=f"{math.exp(-float(tower.log_scale.detach())):.3f}")
        if step % train_cfg.eval_every == 0 or step == train_cfg.steps:
            ev = {"step": step, "loss": float(np.mean(history[-train_cfg.eval_every:])),
                  **evaluate(tower, text_tower, images, labels, val_idx)}
            evals.append(ev)
            bar.write(json.dumps(ev))
            torch.save({"tower": tower.state_dict(), "opt": opt.state_dict(), "step": step, "history": history,
                        "evals": json.dumps(evals), "model_cfg": json.dumps(asdict(model_cfg)),
                        "train_cfg": json.dumps(asdict(train_cfg))}, ckpt)
    bar.close()
    _write_outputs(out, data, labels, bank, tower, model_cfg, train_cfg, step, history, evals, time.time() - t0)
    return out


def _write_outputs(out: Path, data, labels: list[dict], bank: CaptionBank, tower: ImageTower,
                   model_cfg: KiteMatcherConfig, train_cfg: TrainConfig, step: int, history: list[float],
                   evals: list[dict], wall_s: float) -> None:
    KiteMatcher(model_cfg, tower.eval()).save_pretrained(out)
    n_lm = sum(l["category"] == "landmark" for l in labels)
    data_arg = " ".join(str(d) for d in data) if isinstance(data, (list, tuple)) else str(data)
    info = {"command": f"kiterunner matcher train --data {data_arg} --out {out} --steps {train_cfg.steps} "
                       f"--batch-size {train_cfg.batch_size} --lr {train_cfg.lr:g} --image-size {model_cfg.image_size} "
                       f"--eval-every {train_cfg.eval_every} --threads {train_cfg.threads}",
            "steps_done": step, "finished": step >= train_cfg.steps,
            "data": {"folder": data_arg, "images": len(labels), "landmark_views": n_lm,
                     "parks": sorted({l['park'] for l in labels}), "captions": len(bank.texts)},
            "train_config": asdict(train_cfg), "model_config": asdict(model_cfg), "evaluations": evals,
            "final_temperature": math.exp(-float(tower.log_scale.detach())), "wall_s_this_run": round(wall_s, 1)}
    (out / "training.json").write_text(json.dumps(info, indent=1))
    _plot_loss(history, out / "loss_curve.png")


def export_checkpoint(data: str | Path | list, out: str | Path) -> Path:
    """Write the matcher of an unfinished training run's last checkpoint (`resume.pt`) into its folder;
    training.json records how many of the planned steps were done. A later `train` run still resumes."""
    out = Path(out)
    ckpt = out / "resume.pt"
    if not ckpt.exists():
        raise ConfigError(f"{out} holds no training checkpoint (resume.pt)")
    state = read_resume_state(ckpt, "matcher export")
    model_cfg = KiteMatcherConfig.from_dict(json.loads(state["model_cfg"]))
    train_cfg = TrainConfig(**json.loads(state["train_cfg"]))
    tower = ImageTower(model_cfg)
    tower.load_state_dict(state["tower"])
    _, labels = load_landmark_views(data)
    _write_outputs(out, data, labels, build_caption_bank(labels), tower, model_cfg, train_cfg, int(state["step"]),
                   list(state["history"]), json.loads(state["evals"]), 0.0)
    info = json.loads((out / "training.json").read_text())
    data_arg = " ".join(str(d) for d in data) if isinstance(data, (list, tuple)) else str(data)
    info["exported_by"] = f"kiterunner matcher export --data {data_arg} --out {out}"
    (out / "training.json").write_text(json.dumps(info, indent=1))
    return out


def _plot_loss(history: list[float], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    h = np.asarray(history)
    ax.plot(h, alpha=0.3, label="step")
    if len(h) >= 50:
        ax.plot(np.arange(49, len(h)), np.convolve(h, np.ones(50) / 50, "valid"), label="mean of 50")
    ax.set_xlabel("step")
    ax.set_ylabel("contrastive loss")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
