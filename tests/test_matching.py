import io
import json
import math

import numpy as np
import pytest
import torch

from kiterunner.errors import ConfigError
from kiterunner.language.factory import default_matcher_dir, load_matcher
from kiterunner.language.matching import MatcherError
from kiterunner.language.matching_kite import KiteMatcher, KiteMatcherConfig
from kiterunner.language.matching_train import (TrainConfig, build_caption_bank, contrastive_loss, export_checkpoint,
                                                landmark_captions, positive_mask, train_matcher)


def _images(n, seed=0, size=32):
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 255, (size, size, 3), dtype=np.uint8) for _ in range(n)]


# --- hf-clip -------------------------------------------------------------------------------------------------

def _tiny_clip(folder):
    from transformers import CLIPConfig, CLIPImageProcessor, CLIPModel, CLIPProcessor, CLIPTokenizer
    from tokenizers.pre_tokenizers import ByteLevel

    chars = sorted(ByteLevel.alphabet())  # a character-level vocabulary: no merges needed
    vocab = {c: i for i, c in enumerate(["<|startoftext|>", "<|endoftext|>"] + chars + [c + "</w>" for c in chars])}
    tok = CLIPTokenizer(vocab=vocab, merges=[])
    proc = CLIPProcessor(image_processor=CLIPImageProcessor(size={"shortest_edge": 32}, crop_size={"height": 32, "width": 32}),
                         tokenizer=tok)
    cfg = CLIPConfig(text_config={"vocab_size": len(vocab), "hidden_size": 32, "intermediate_size": 64,
                                  "num_hidden_layers": 2, "num_attention_heads": 2, "max_position_embeddings": 64},
                     vision_config={"hidden_size": 32, "intermediate_size": 64, "num_hidden_layers": 2,
                                    "num_attention_heads": 2, "image_size": 32, "patch_size": 8},
                     projection_dim=16)
    torch.manual_seed(0)
    CLIPModel(cfg).save_pretrained(folder)
    proc.save_pretrained(folder)


def test_hf_clip_matcher_from_a_local_folder(tmp_path):
    _tiny_clip(tmp_path)
    m = load_matcher("hf-clip", tmp_path)
    ims = _images(3)
    img = m.encode_images(ims)
    txt = m.encode_texts(["a red road post", "a fountain"])
    assert img.shape == (3, 16) and txt.shape == (2, 16)
    np.testing.assert_allclose(np.linalg.norm(img, axis=1), 1, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(txt, axis=1), 1, atol=1e-5)
    # Batch composition does not change an embedding; different inputs give different ones.
    np.testing.assert_allclose(m.encode_images(ims[1:2])[0], img[1], atol=1e-5)
    assert not np.allclose(img[0], img[1])
    np.testing.assert_allclose(m.similarity(ims, ["a fountain"])[:, 0], img @ txt[1], atol=1e-5)
    assert m.matcher_id.startswith("hf-clip-") and m.matcher_id == load_matcher("hf-clip", tmp_path).matcher_id


def test_hf_clip_errors(tmp_path):
    with pytest.raises(MatcherError, match="not a CLIP model folder"):
        load_matcher("hf-clip", tmp_path)
    with pytest.raises(MatcherError, match="needs --matcher-path"):
        load_matcher("hf-clip")
    with pytest.raises(MatcherError, match="unknown matcher backend"):
        load_matcher("dall-e")


def test_open_clip_is_an_optional_extra(tmp_path):
    try:
        import open_clip  # noqa: F401
    except ImportError:
        with pytest.raises(MatcherError, match="optional package open_clip"):
            load_matcher("open-clip", tmp_path / "w.pt", model_name="ViT-B-32")
    else:
        with pytest.raises(MatcherError, match="does not exist"):
            load_matcher("open-clip", tmp_path / "missing.pt", model_name="ViT-B-32")


# --- kite matcher --------------------------------------------------------------------------------------------

TINY = KiteMatcherConfig(image_size=16, channels=(4, 8))


def test_kite_config_validation():
    for bad in (dict(image_size=8), dict(channels=()), dict(embed_dim=128), dict(text_encoder="bert"),
                dict(init_temperature=0.0)):
        with pytest.raises(ConfigError):
            KiteMatcherConfig(**bad)
    with pytest.raises(ConfigError):
        TrainConfig(steps=0)
    with pytest.raises(ConfigError):
        TrainConfig(val_fraction=0.7)


def test_kite_save_load_round_trip_and_bad_checkpoints(tmp_path):
    torch.manual_seed(0)
    m = KiteMatcher(TINY)
    for p in m.tower.parameters():  # fp16 storage: compare with fp16-representable weights
        p.data = p.data.half().float()
    m.save_pretrained(tmp_path / "a")
    n = KiteMatcher.from_pretrained(tmp_path / "a")
    ims = _images(4, size=24)
    np.testing.assert_allclose(n.encode_images(ims), m.encode_images(ims), atol=2e-3)
    assert n.encode_images(ims).shape == (4, 384)
    assert n.matcher_id.startswith("kite-") and n.matcher_id == KiteMatcher.from_pretrained(tmp_path / "a").matcher_id
    # Another configuration's weights are refused, naming the problem.
    KiteMatcher(KiteMatcherConfig(image_size=16, channels=(4, 16))).save_pretrained(tmp_path / "b")
    (tmp_path / "b" / "model.safetensors").replace(tmp_path / "a" / "model.safetensors")
    with pytest.raises(MatcherError, match="another matcher"):
        KiteMatcher.from_pretrained(tmp_path / "a")
    (tmp_path / "a" / "model.safetensors").write_bytes(b"garbage")
    with pytest.raises(MatcherError, match="safetensors"):
        KiteMatcher.from_pretrained(tmp_path / "a")
    with pytest.raises(MatcherError, match="kite matcher checkpoint .*empty lacks model.safetensors"):
        KiteMatcher.from_pretrained(tmp_path / "empty")
    m.save_pretrained(tmp_path / "c")
    cfg = json.loads((tmp_path / "c" / "config.json").read_text())
    (tmp_path / "c" / "config.json").write_text(json.dumps({**cfg, "depth": 3}))
    with pytest.raises(MatcherError, match="unknown keys"):
        KiteMatcher.from_pretrained(tmp_path / "c")
    with pytest.raises(MatcherError, match="uint8"):
        m.encode_images([np.zeros((16, 16, 3), np.float32)])


def _label(type_, colour="", size="", names=None):
    return {"category": "landmark", "type": type_, "names": names or [type_.replace("_", " ")], "colour": colour,
            "size": size, "description": " ".join(w for w in (size, colour, type_.replace("_", " ")) if w),
            "park": "p0"}


def test_captions_and_positive_mask():
    caps = landmark_captions(_label("solar_panel", "blue", "large", ["solar panel", "solar array"]))
    texts = {c for c, _, _ in caps}
    assert "a photo of the large blue solar panel" in texts and "the solar array near the path" in texts
    assert ("blue solar array", True, False) in caps and ("large solar panel", False, True) in caps
    labels = [_label("kiosk", "blue"), _label("kiosk", "red"), _label("gate", "black"),
              {"category": "background", "type": "tree", "phrases": ["a tree"], "park": "p0"}]
    bank = build_caption_bank(labels)
    t = {s: i for i, s in enumerate(bank.texts)}
    mask = positive_mask(bank, np.arange(4), np.array([t["a kiosk"], t["a blue kiosk"], t["the gate"], t["a tree"]]))
    assert mask.tolist() == [[True, True, False, False], [True, False, False, False],
                             [False, False, True, False], [False, False, False, True]]


def test_contrastive_loss_prefers_aligned_embeddings():
    torch.manual_seed(0)
    txt = torch.nn.functional.normalize(torch.randn(6, 8), dim=1)
    pos = torch.eye(6, dtype=torch.bool)
    scale = torch.tensor(math.log(10.0))
    aligned = contrastive_loss(txt.clone(), txt, pos, scale)
    shuffled = contrastive_loss(txt[torch.randperm(6)], txt, pos, scale)
    assert aligned < shuffled
    # With every pair positive there is nothing to contrast.
    assert contrastive_loss(txt, txt, torch.ones(6, 6, dtype=torch.bool), scale).abs() < 1e-5


def _tiny_views(folder):
    """A landmark-views folder with two visually distinct classes: red squares (road posts) and blue (kiosks)."""
    from kiterunner.outputs import prepare_output_dir

    prepare_output_dir(folder, "landmark views")
    (folder / "parks").mkdir()
    rng = np.random.default_rng(0)
    parks = []
    for p in range(3):
        ims, labels = [], []
        for k in range(24):
            im = rng.integers(60, 120, (24, 24, 3)).astype(np.uint8)
            red = k % 2 == 0
            im[6:18, 6:18] = (200, 20, 20) if red else (20, 40, 200)
            ims.append(im)
            labels.append(_label("red_road_post", "red", "", ["red road post", "red bollard"]) if red
                          else _label("kiosk", "blue", "", ["kiosk", "booth"]))
            labels[-1]["park"] = f"p{p}"
        buf = io.BytesIO()
        np.savez(buf, images=np.stack(ims))
        (folder / "parks" / f"p{p}.npz").write_bytes(buf.getvalue())
        (folder / "parks" / f"p{p}.jsonl").write_text("".join(json.dumps(l) + "\n" for l in labels))
        parks.append(f"p{p}")
    (folder / "dataset.json").write_text(json.dumps({"parks": parks}))


def test_training_learns_a_toy_task_and_resumes(tmp_path):
    _tiny_views(tmp_path / "views")
    cfg = TrainConfig(steps=40, batch_size=16, lr=5e-3, warmup_steps=5, eval_every=20, val_fraction=0.34)
    out = train_matcher(tmp_path / "views", tmp_path / "m", TINY, cfg, progress=False)
    info = json.loads((out / "training.json").read_text())
    assert info["evaluations"][-1]["val_landmark_top1"] == 1.0
    assert (out / "loss_curve.png").exists() and (out / "resume.pt").exists()
    m = KiteMatcher.from_pretrained(out)
    red = np.full((24, 24, 3), 90, np.uint8)
    red[6:18, 6:18] = (200, 20, 20)
    sims = m.similarity([red], ["red road post", "kiosk"])
    assert sims[0, 0] > sims[0, 1]
    export_checkpoint(tmp_path / "views", out)  # the last checkpoint is the finished model here
    assert json.loads((out / "training.json").read_text())["steps_done"] == 40
    np.testing.assert_allclose(KiteMatcher.from_pretrained(out).similarity([red], ["red road post"]), sims[:, :1], atol=1e-6)
    # Re-running finds the finished checkpoint and does no more steps; another config is refused.
    train_matcher(tmp_path / "views", tmp_path / "m", TINY, cfg, progress=False)
    assert json.loads((out / "training.json").read_text())["evaluations"] == info["evaluations"]
    with pytest.raises(ConfigError, match="another configuration"):
        train_matcher(tmp_path / "views", tmp_path / "m", TINY, TrainConfig(steps=41, batch_size=16), progress=False)


# --- the shipped matcher -------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["structured", "unstructured"])
def test_shipped_matcher_ranks_the_right_landmark_first(kind):
    """Views of every landmark of a held-out park, from 4 m in front: the right description ranks first."""
    from kiterunner.world import ParkConfig, ParkRenderer, generate_park, traversability_map

    m = load_matcher("kite", default_matcher_dir())
    park = generate_park(ParkConfig(kind=kind, seed=1000))
    tmap = traversability_map(park)
    descriptions = [o.description for o in park.landmarks]
    txt = m.encode_texts(descriptions)
    hits = []
    with ParkRenderer(park) as r:
        for j, o in enumerate(park.landmarks):
            views = []
            for a in np.linspace(0, 2 * np.pi, 12, endpoint=False):
                x, y = o.x + 4.5 * np.cos(a), o.y + 4.5 * np.sin(a)
                if tmap.is_free(x, y):
                    views.append(r.fpv(x, y, a + np.pi))
            sims = m.encode_images(views[:4]) @ txt.T
            hits.append(int(np.argmax(sims.max(axis=0))) == j)
    assert all(hits), [d for d, h in zip(descriptions, hits) if not h]


# --- the landmark-views dataset ------------------------------------------------------------------------------

def test_landmark_view_labels_name_only_near_landmarks():
    from types import SimpleNamespace

    from kiterunner.data.landmark_views import LandmarkViewsConfig, label_view
    from kiterunner.world import Surface

    kiosk = SimpleNamespace(category="landmark", type="kiosk", x=0.0, y=0.0, colour="red", size="",
                            description="red kiosk")
    tree = SimpleNamespace(category="prop", type="tree", x=30.0, y=5.0)
    park = SimpleNamespace(objects=[kiosk, tree])
    ids = np.full((20, 20), -1)
    ids[:10] = 0  # 200 pixels of the kiosk
    ids[10:19] = 1  # 180 pixels of the tree
    near_only = LandmarkViewsConfig(seeds=(0,), name_distance_m=14.0)
    label = label_view(park, ids, int(Surface.LAWN), near_only, camera=(5.0, 0.0))
    assert label["category"] == "landmark" and label["description"] == "red kiosk" and label["distance_m"] == 5.0
    far = label_view(park, ids, int(Surface.LAWN), near_only, camera=(20.0, 0.0))
    assert far["category"] == "background" and far["type"] == "tree"
    ids[10:19] = -1
    assert label_view(park, ids, int(Surface.LAWN), near_only, camera=(20.0, 0.0))["type"] == "lawn"
    # Without a naming distance (the first datasets), any landmark in view names it.
    assert label_view(park, ids, int(Surface.LAWN), LandmarkViewsConfig(seeds=(0,)), camera=(20.0, 0.0))["type"] == "kiosk"
    for bad in (dict(seeds=(1000,)), dict(views_per_landmark=0, background_views=0),
                dict(far_min_distance_m=8.0), dict(name_distance_m=20.0)):
        with pytest.raises(ConfigError):
            LandmarkViewsConfig(**{"seeds": (0,), **bad})


def test_landmark_views_folder_with_far_views(tmp_path):
    from kiterunner.data.landmark_views import LandmarkViewsConfig, write_landmark_views
    from kiterunner.errors import DatasetError
    from kiterunner.language.matching_train import load_landmark_views

    cfg = LandmarkViewsConfig(kinds=("structured",), seeds=(0,), size_m=60.0, image_size=16, views_per_landmark=1,
                              background_views=1, far_views_per_landmark=2, name_distance_m=14.0)
    out = write_landmark_views(cfg, tmp_path / "v", progress=False)
    images, labels = load_landmark_views(out)
    assert images.shape[1:] == (16, 16, 3) and len(images) == len(labels) > 2
    assert all(l["distance_m"] <= 14.0 for l in labels if l["category"] == "landmark")
    both, both_labels = load_landmark_views([out, out])  # several folders train together
    assert len(both) == 2 * len(images) and both_labels[len(labels):] == labels
    with pytest.raises(DatasetError, match="another configuration"):
        write_landmark_views(LandmarkViewsConfig(kinds=("structured",), seeds=(0,), size_m=60.0, image_size=16),
                             out, progress=False)
