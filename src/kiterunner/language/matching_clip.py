"""CLIP backends for real robots: transformers' CLIPModel from a local folder, or open_clip with a local weights file."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from kiterunner.language.matching import ImageTextMatcher, MatcherError, check_images, file_digest, l2_normalise

_BATCH = 64


class HFClipMatcher(ImageTextMatcher):
    """transformers CLIPModel + CLIPProcessor saved with save_pretrained in one local folder (no download)."""

    def __init__(self, folder: str | Path, device: str = "cpu") -> None:
        import torch
        from transformers import CLIPModel, CLIPProcessor

        folder = Path(folder)
        if not (folder / "config.json").is_file():
            raise MatcherError(f"{folder} is not a CLIP model folder (no config.json); save one with "
                               "CLIPModel.save_pretrained and CLIPProcessor.save_pretrained")
        try:
            self.model = CLIPModel.from_pretrained(folder, local_files_only=True).to(device).eval()
            self.processor = CLIPProcessor.from_pretrained(folder, local_files_only=True)
        except (OSError, ValueError) as exc:
            raise MatcherError(f"could not load a CLIP model and processor from {folder}: {exc}") from None
        self.device = device
        self._torch = torch
        weights = sorted(folder.glob("*.safetensors")) or sorted(folder.glob("*.bin"))
        self.matcher_id = f"hf-clip-{file_digest(weights + [folder / 'config.json'])}"

    @staticmethod
    def _features(out) -> "object":
        # transformers >= 5 returns a model output with the projected features in pooler_output.
        return out if hasattr(out, "norm") else out.pooler_output

    def encode_images(self, images: Sequence[np.ndarray]) -> np.ndarray:
        check_images(images)
        rows = []
        with self._torch.inference_mode():
            for i in range(0, len(images), _BATCH):
                batch = self.processor(images=[np.asarray(im) for im in images[i:i + _BATCH]], return_tensors="pt")
                feats = self.model.get_image_features(pixel_values=batch["pixel_values"].to(self.device))
                rows.append(self._features(feats).float().cpu().numpy())
        dim = self.model.config.projection_dim
        return l2_normalise(np.concatenate(rows) if rows else np.zeros((0, dim), np.float32))

    def encode_texts(self, texts: Sequence[str]) -> np.ndarray:
        rows = []
        with self._torch.inference_mode():
            for i in range(0, len(texts), _BATCH):
                batch = self.processor(text=list(texts[i:i + _BATCH]), return_tensors="pt", padding=True,
                                       truncation=True)
                feats = self.model.get_text_features(input_ids=batch["input_ids"].to(self.device),
                                                     attention_mask=batch["attention_mask"].to(self.device))
                rows.append(self._features(feats).float().cpu().numpy())
        dim = self.model.config.projection_dim
        return l2_normalise(np.concatenate(rows) if rows else np.zeros((0, dim), np.float32))


class OpenClipMatcher(ImageTextMatcher):
    """An open_clip model (optional extra: pip install open_clip_torch) with weights from a local file."""

    def __init__(self, model_name: str, weights: str | Path, device: str = "cpu") -> None:
        try:
            import open_clip
        except ImportError as exc:
            raise MatcherError("the open-clip matcher needs the optional package open_clip "
                               f"(pip install open_clip_torch; it also needs a working torchvision): {exc}") from None
        import torch

        weights = Path(weights)
        if not weights.is_file():
            raise MatcherError(f"open-clip weights file {weights} does not exist")
        model, _, preprocess = open_clip.create_model_and_transforms(model_name, pretrained=str(weights), device=device)
        self.model = model.eval()
        self.preprocess = preprocess
        self.tokenizer = open_clip.get_tokenizer(model_name)
        self.device = device
        self._torch = torch
        self.matcher_id = f"open-clip-{model_name}-{file_digest([weights])}"

    def encode_images(self, images: Sequence[np.ndarray]) -> np.ndarray:
        from PIL import Image

        check_images(images)
        rows = []
        with self._torch.inference_mode():
            for i in range(0, len(images), _BATCH):
                x = self._torch.stack([self.preprocess(Image.fromarray(np.asarray(im))) for im in images[i:i + _BATCH]])
                rows.append(self.model.encode_image(x.to(self.device)).float().cpu().numpy())
        return l2_normalise(np.concatenate(rows))

    def encode_texts(self, texts: Sequence[str]) -> np.ndarray:
        with self._torch.inference_mode():
            feats = self.model.encode_text(self.tokenizer(list(texts)).to(self.device))
        return l2_normalise(feats.float().cpu().numpy())
