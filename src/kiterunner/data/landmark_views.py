"""A dataset of first-person views paired with what is in them, for training the image-text matcher.

For each training park, views are rendered looking at each landmark from free positions 2-12 m away (with a
heading jitter, so the landmark is not always centred), from random free poses, and optionally from far away
(`far_views_per_landmark`, 16-30 m). A segmentation render says which object covers most pixels: the view is
labelled with that landmark (its catalogue names and attributes), else with the most prominent prop, else with the
ground in front of the camera. With `name_distance_m` > 0 a landmark names a view only when the camera is that
close to it, so the matcher learns "at the landmark", not "the landmark is somewhere in sight": a route to a
landmark must reach it, and a large landmark is seen whole best from 20 m. The labels are ground truth of
the simulator; the wording of captions is varied at training time (kiterunner.language.matching).

Layout of the output folder:
  dataset.json            the LandmarkViewsConfig used and the list of parks
  parks/<kind>_sNNNN.npz  images: uint8 [N, H, W, 3]
  parks/<kind>_sNNNN.jsonl one label per image, in order
A park's two files are written last-file-atomically, so an interrupted run resumes at the first missing park.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from kiterunner.errors import ConfigError, DatasetError
from kiterunner.outputs import atomic_write_bytes, prepare_output_dir
from kiterunner.world import ParkConfig, ParkRenderer, Surface, generate_park, traversability_map
from kiterunner.catalogue import KINDS, landmark_types

# Phrases for views without a landmark; the matcher learns to put them away from landmark texts.
PROP_PHRASES: dict[str, tuple[str, ...]] = {
    "tree": ("trees on a lawn", "a tree", "some trees", "a leafy tree"),
    "bench": ("a bench by the path", "a park bench", "a wooden bench"),
    "light_pole": ("a lamp post", "a street light", "a light pole"),
    "trash_can": ("a bin", "a trash can", "a litter bin"),
    "bollard": ("a grey bollard", "small grey posts", "a short concrete post"),
    "bush": ("a bush", "shrubs", "some bushes"),
    "rock": ("a rock", "a boulder", "some stones"),
    "fence": ("an orange fence", "a construction fence", "a temporary fence"),
    "barrier": ("an orange barrier", "a road barrier", "a construction barrier"),
    "container": ("a blue container", "a shipping container", "a site container"),
}
GROUND_PHRASES: dict[int, tuple[str, ...]] = {
    Surface.LAWN: ("an open lawn", "grass", "a lawn"),
    Surface.PAVED: ("a paved path", "a footpath", "a paved walkway"),
    Surface.ROAD: ("a road", "an asphalt road", "the street"),
    Surface.DIRT: ("a dirt trail", "a dirt track", "a gravel path"),
    Surface.MEADOW: ("a meadow", "tall grass", "an open field"),
    Surface.WATER: ("a pond", "water", "a lake"),
    Surface.WORKS: ("a construction site", "a building site", "earthworks"),
    Surface.DITCH: ("a ditch", "a drainage ditch", "a muddy ditch"),
}


@dataclass(frozen=True)
class LandmarkViewsConfig:
    kinds: tuple[str, ...] = KINDS
    seeds: tuple[int, ...] = tuple(range(60))
    size_m: float = 200.0
    image_size: int = 96
    views_per_landmark: int = 16
    background_views: int = 80
    min_distance_m: float = 2.0
    max_distance_m: float = 12.0
    heading_jitter_deg: float = 28.0
    # A landmark must cover this many pixels to name the view; props likewise.
    min_landmark_pixels: int = 30
    min_prop_pixels: int = 150
    far_views_per_landmark: int = 0
    far_min_distance_m: float = 16.0
    far_max_distance_m: float = 30.0
    # 0: any landmark in view can name it (the first datasets were made so).
    name_distance_m: float = 0.0

    def __post_init__(self) -> None:
        if not self.kinds or any(k not in KINDS for k in self.kinds):
            raise ConfigError(f"kinds must be a non-empty subset of {KINDS}, got {self.kinds}")
        if not self.seeds or any(s < 0 for s in self.seeds):
            raise ConfigError("seeds must be a non-empty list of non-negative park seeds")
        if any(s >= 1000 for s in self.seeds):
            raise ConfigError("park seeds >= 1000 are held out for evaluation; train on seeds 0-999")
        if self.image_size < 16:
            raise ConfigError(f"image_size must be at least 16, got {self.image_size}")
        if self.views_per_landmark < 0 or self.background_views < 0 or self.far_views_per_landmark < 0:
            raise ConfigError("views_per_landmark, far_views_per_landmark and background_views must be >= 0")
        if self.views_per_landmark + self.background_views + self.far_views_per_landmark == 0:
            raise ConfigError("the configuration renders no view")
        if not self.max_distance_m <= self.far_min_distance_m < self.far_max_distance_m:
            raise ConfigError("need max_distance_m <= far_min_distance_m < far_max_distance_m")
        if not 0.0 <= self.name_distance_m <= self.far_min_distance_m:
            raise ConfigError("name_distance_m must be within 0 (no limit) and far_min_distance_m")
        if not 0.5 <= self.min_distance_m < self.max_distance_m:
            raise ConfigError("need 0.5 <= min_distance_m < max_distance_m")
        if self.min_landmark_pixels < 1 or self.min_prop_pixels < 1:
            raise ConfigError("pixel thresholds must be >= 1")


def park_name(kind: str, seed: int) -> str:
    return f"{kind}_s{seed:04d}"


def label_view(park, object_ids: np.ndarray, ground_surface: int, cfg: LandmarkViewsConfig,
               camera: tuple[float, float] | None = None) -> dict:
    """The label of one view: the most prominent landmark (within name_distance_m of the camera, when set), else
    prop, else the ground ahead."""
    ids, counts = np.unique(object_ids[object_ids >= 0], return_counts=True)
    best_landmark, best_prop = (None, 0), (None, 0)
    for i, n in zip(ids.tolist(), counts.tolist()):
        o = park.objects[i]
        if (o.category == "landmark" and cfg.name_distance_m > 0 and camera is not None
                and math.hypot(o.x - camera[0], o.y - camera[1]) > cfg.name_distance_m):
            continue
        slot = best_landmark if o.category == "landmark" else best_prop
        if n > slot[1]:
            if o.category == "landmark":
                best_landmark = (o, n)
            else:
                best_prop = (o, n)
    o, n = best_landmark
    if o is not None and n >= cfg.min_landmark_pixels:
        t = landmark_types()[o.type]
        label = {"category": "landmark", "type": o.type, "names": [t.name, *t.synonyms], "colour": o.colour,
                 "size": o.size, "description": o.description, "pixels": n, "object": park.objects.index(o)}
        if camera is not None:
            label["distance_m"] = round(math.hypot(o.x - camera[0], o.y - camera[1]), 2)
        return label
    o, n = best_prop
    if o is not None and n >= cfg.min_prop_pixels and o.type in PROP_PHRASES:
        return {"category": "background", "type": o.type, "phrases": list(PROP_PHRASES[o.type]), "pixels": n}
    surface = Surface(int(ground_surface))
    return {"category": "background", "type": surface.name.lower(), "phrases": list(GROUND_PHRASES[surface]),
            "pixels": 0}


def _free_pose_near(tmap, rng: np.random.Generator, target: np.ndarray, cfg: LandmarkViewsConfig,
                    distance_m: tuple[float, float], tries: int = 60) -> tuple[float, float, float] | None:
    for _ in range(tries):
        d = rng.uniform(*distance_m)
        a = rng.uniform(-math.pi, math.pi)
        p = target + d * np.array([math.cos(a), math.sin(a)])
        if tmap.is_free(p[0], p[1]):
            look = math.atan2(target[1] - p[1], target[0] - p[0])
            return float(p[0]), float(p[1]), look + math.radians(rng.uniform(-cfg.heading_jitter_deg, cfg.heading_jitter_deg))
    return None


def _free_pose(tmap, rng: np.random.Generator, size_m: float, tries: int = 200) -> tuple[float, float, float] | None:
    for _ in range(tries):
        p = rng.uniform(0, size_m, 2)
        if tmap.is_free(p[0], p[1]):
            return float(p[0]), float(p[1]), float(rng.uniform(-math.pi, math.pi))
    return None


def render_park_views(kind: str, seed: int, cfg: LandmarkViewsConfig) -> tuple[np.ndarray, list[dict]]:
    """Images [N, H, W, 3] and their labels for one park."""
    park = generate_park(ParkConfig(kind=kind, seed=seed, size_m=cfg.size_m))
    tmap = traversability_map(park)
    rng = np.random.default_rng([seed, KINDS.index(kind), 4242])
    poses: list[tuple[float, float, float]] = []
    for lm in park.landmarks:
        for _ in range(cfg.views_per_landmark):
            pose = _free_pose_near(tmap, rng, np.array([lm.x, lm.y]), cfg, (cfg.min_distance_m, cfg.max_distance_m))
            if pose is not None:
                poses.append(pose)
    for _ in range(cfg.background_views):
        pose = _free_pose(tmap, rng, cfg.size_m)
        if pose is not None:
            poses.append(pose)
    for lm in park.landmarks:
        for _ in range(cfg.far_views_per_landmark):
            pose = _free_pose_near(tmap, rng, np.array([lm.x, lm.y]), cfg,
                                   (cfg.far_min_distance_m, cfg.far_max_distance_m))
            if pose is not None:
                poses.append(pose)
    images, labels = [], []
    with ParkRenderer(park, cfg.image_size, cfg.image_size) as renderer:
        for x, y, yaw in poses:
            images.append(renderer.fpv(x, y, yaw))
            ids = renderer.fpv_object_ids(x, y, yaw)
            ahead = park.surface_at(x + 3.0 * math.cos(yaw), y + 3.0 * math.sin(yaw))
            label = label_view(park, ids, int(ahead), cfg, (x, y))
            label.update({"park": park_name(kind, seed), "x": round(x, 2), "y": round(y, 2), "yaw": round(yaw, 4)})
            labels.append(label)
    return np.stack(images), labels


def write_landmark_views(cfg: LandmarkViewsConfig, out: str | Path, *, progress: bool = True) -> Path:
    """Render the dataset into `out` (resumable: parks already written are kept)."""
    out = prepare_output_dir(out, "landmark views")
    meta_path = out / "dataset.json"
    meta = {"format": "kiterunner-landmark-views", "version": 1, "config": asdict(cfg),
            "parks": [park_name(k, s) for k in cfg.kinds for s in cfg.seeds]}
    if meta_path.exists():
        old = json.loads(meta_path.read_text())
        # Options added later are absent from older folders: those were made with the options' defaults.
        defaults = json.loads(json.dumps(asdict(LandmarkViewsConfig())))
        if {**defaults, **old.get("config", {})} != json.loads(json.dumps(asdict(cfg))):
            raise DatasetError(f"{out} holds landmark views made with another configuration; use a new folder")
    atomic_write_bytes(meta_path, json.dumps(meta, indent=1).encode())
    (out / "parks").mkdir(exist_ok=True)
    jobs = [(k, s) for k in cfg.kinds for s in cfg.seeds]
    for kind, seed in tqdm(jobs, desc="landmark views", unit="park", disable=not progress):
        name = park_name(kind, seed)
        if (out / "parks" / f"{name}.jsonl").exists():
            continue
        images, labels = render_park_views(kind, seed, cfg)
        buf = io.BytesIO()
        np.savez_compressed(buf, images=images)
        atomic_write_bytes(out / "parks" / f"{name}.npz", buf.getvalue())
        # The label file is written last: its presence marks the park complete.
        atomic_write_bytes(out / "parks" / f"{name}.jsonl", "".join(json.dumps(l) + "\n" for l in labels).encode())
    return out
