"""`kiterunner data collect`: drive the scripted expert through many parks and write a visualnav dataset.

Each park seed is one unit of work (a worker builds the park, its renderer and maps once, then drives all of that
park's trajectories). Trajectory i of park s always uses the same random seed, and finished trajectories are found
on disk and skipped, so an interrupted collection resumes where it stopped and gives the same data.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from kiterunner.data.visualnav import VisualNavDataset, is_complete, write_dataset_files, write_trajectory
from kiterunner.errors import ConfigError, DatasetError
from kiterunner.outputs import atomic_write_bytes, prepare_output_dir
from kiterunner.world.park import ParkConfig

PURPOSE = "visualnav dataset"
SETTINGS_FILE = "collection.json"


@dataclass(frozen=True)
class CollectConfig:
    kind: str
    seeds: tuple[int, ...]
    per_park: int = 8
    image_size: int | tuple[int, int] = 96  # a side (square frames), or (width, height)
    size_m: float = 200.0
    workers: int = 1
    test_fraction: float = 0.1
    # ExpertConfig fields to change (e.g. {"close_passes_per_drive": 0} for drives that keep their clearance)
    expert: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        ParkConfig(kind=self.kind)  # validates the kind
        self.expert_config()  # validates the overrides
        if not self.seeds:
            raise ConfigError("no park seeds to collect")
        if self.per_park < 1 or self.workers < 1:
            raise ConfigError("per_park and workers must be at least 1")
        width, height = self.frame_size
        if not (16 <= width <= 512 and 16 <= height <= 512):
            raise ConfigError(f"image size must be within 16-512 px a side, got {width}x{height}")

    @property
    def frame_size(self) -> tuple[int, int]:
        """(width, height) of the recorded frames."""
        size = self.image_size
        return (size, size) if isinstance(size, int) else (int(size[0]), int(size[1]))

    def settings(self) -> dict:
        """What shapes every trajectory of a collection of this kind, and so must not change when it is resumed.
        A folder may hold both park kinds (each its own dataset); they must share the park size and image size.
        Square frames are recorded as one side, as collections made before other sizes existed record them."""
        width, height = self.frame_size
        image_size = width if width == height else [width, height]
        settings = {"size_m": float(self.size_m), "image_size": image_size, "per_park": self.per_park}
        # Only when changed, so that collections made before the option existed resume as they were.
        return {**settings, "expert": dict(sorted(self.expert.items()))} if self.expert else settings

    def expert_config(self):
        """The scripted expert's configuration with this collection's overrides."""
        from kiterunner.data.expert import ExpertConfig
        from kiterunner.errors import checked_config_dict

        return ExpertConfig(**checked_config_dict(ExpertConfig, self.expert, "expert overrides"))

    @property
    def dataset_name(self) -> str:
        return f"kiterunner_{self.kind}"


MAX_SEEDS = 100_000  # more parks than any collection or evaluation needs; guards against typos like 0-400000000


def parse_seed_range(text: str) -> tuple[int, ...]:
    """'0-19' -> 0..19 inclusive, '5' -> (5,), '1,4,9-11' -> (1, 4, 9, 10, 11); at most MAX_SEEDS seeds."""
    spans: list[tuple[int, int]] = []
    for part in str(text).split(","):
        part = part.strip()
        try:
            a, b = (int(v) for v in part.split("-", 1)) if "-" in part else (int(part),) * 2
        except ValueError:
            raise ConfigError(f"bad seed range {text!r}: expected forms like 0-19, 7 or 1,4,9-11") from None
        if a > b:
            raise ConfigError(f"bad seed range {text!r}: {a} is greater than {b}")
        if a < 0:
            raise ConfigError(f"bad seed range {text!r}: seeds are non-negative")
        spans.append((a, b))
    count = sum(b - a + 1 for a, b in spans)
    if count > MAX_SEEDS:
        raise ConfigError(f"seed range {text!r} names {count} parks; at most {MAX_SEEDS} are allowed")
    return tuple(dict.fromkeys(s for a, b in spans for s in range(a, b + 1)))


def trajectory_name(kind: str, seed: int, index: int) -> str:
    return f"{kind}_s{seed:04d}_t{index:03d}"


def trajectory_seed(kind: str, seed: int, index: int) -> int:
    return int(np.random.SeedSequence([seed, index, 0 if kind == "structured" else 1, 99]).generate_state(1)[0])


def map_folder(kind: str, seed: int) -> str:
    """Where a park's maps live inside a dataset folder (relative path)."""
    return f"maps/{kind}_s{seed:04d}"


def write_park_maps(park, renderer, folder: Path, ortho_resolution_m: float = 0.1,
                    satellite_resolution_m: float = 0.5) -> None:
    """The park's UAV orthophoto and older satellite image as GeoTIFFs, as a survey of the area would give them.
    Trajectory positions are in the park's local frame; `geo_frame` in each side file maps them to the maps' CRS."""
    from kiterunner.geo import write_rgb_geotiff
    from kiterunner.world.render import degrade_to_satellite

    folder.mkdir(parents=True, exist_ok=True)
    for name, res, satellite in (("ortho.tif", ortho_resolution_m, False), ("satellite.tif", satellite_resolution_m, True)):
        if (folder / name).exists():
            continue
        img = renderer.orthophoto(res, satellite=satellite)
        if satellite:
            img = degrade_to_satellite(img, park.config.seed)
        write_rgb_geotiff(folder / name, img, park.frame, res)


def _collect_park(args: tuple[CollectConfig, int, str]) -> tuple[int, int, int]:
    """Worker: drive every missing trajectory of one park. Returns (seed, written, failed)."""
    cfg, seed, out = args
    todo = [i for i in range(cfg.per_park) if not is_complete(out, trajectory_name(cfg.kind, seed, i))]
    if not todo:
        return seed, 0, 0
    from kiterunner.data.expert import ScriptedExpert  # heavy imports only in workers that have work
    from kiterunner.world.generate import generate_park
    from kiterunner.world.render import ParkRenderer
    from kiterunner.world.traversability import terrain_blocked, traversability_map

    park = generate_park(ParkConfig(kind=cfg.kind, seed=seed, size_m=cfg.size_m))
    tmap = traversability_map(park)
    written = failed = 0
    with ParkRenderer(park, *cfg.frame_size) as renderer:
        write_park_maps(park, renderer, Path(out) / map_folder(cfg.kind, seed))
        expert = ScriptedExpert(park, tmap, renderer, config=cfg.expert_config(),
                                terrain_blocked=terrain_blocked(park))
        for i in todo:
            name = trajectory_name(cfg.kind, seed, i)
            traj = expert.drive(name, trajectory_seed(cfg.kind, seed, i))
            if traj is None:
                failed += 1
                continue
            traj.extras["geo_frame"] = park.frame.to_dict()
            traj.extras["map"] = f"{map_folder(cfg.kind, seed)}/ortho.tif"
            write_trajectory(out, traj)
            written += 1
    return seed, written, failed


def check_settings(cfg: CollectConfig, out: Path) -> None:
    """Refuse to resume a collection in `out` made with other settings (the trajectories would not mix)."""
    path = out / SETTINGS_FILE
    if not path.is_file():
        return
    try:
        saved = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DatasetError(f"{path} is unreadable ({exc}); it records how the dataset in {out} was "
                           "collected") from None
    if not isinstance(saved, dict) or not all(isinstance(v, dict) for v in saved.values()):
        raise DatasetError(f"{path} does not hold collection settings")
    want = cfg.settings()
    mine = saved.get(cfg.kind)
    # The kind's own settings, and the shared ones against the folder's other kind.
    others = [v for k, v in saved.items() if k != cfg.kind]
    diff = ([f"{k} {mine.get(k)!r} there, {v!r} now" for k, v in want.items() if mine.get(k) != v] if mine else [])
    diff += [f"{k} {o.get(k)!r} there, {want[k]!r} now" for o in others for k in ("size_m", "image_size")
             if o.get(k) != want[k]]
    if diff:
        raise DatasetError(f"{out} was collected with other settings ({'; '.join(diff)}); resume with the same "
                           "settings or collect into a new folder")


def collect(cfg: CollectConfig, out: str | Path, *, progress: bool = True) -> VisualNavDataset:
    """Collect (or resume collecting) the dataset and write its splits and data_config; returns the dataset.
    The first run records the settings that shape the data (SETTINGS_FILE); a resume must use the same ones."""
    check_settings(cfg, Path(out))
    out = prepare_output_dir(out, PURPOSE)
    saved = json.loads((out / SETTINGS_FILE).read_text()) if (out / SETTINGS_FILE).exists() else {}
    if cfg.kind not in saved:
        saved[cfg.kind] = cfg.settings()
        atomic_write_bytes(out / SETTINGS_FILE, json.dumps(saved, indent=2).encode())
    jobs = [(cfg, s, str(out)) for s in cfg.seeds]
    total = len(jobs) * cfg.per_park
    done = sum(is_complete(out, trajectory_name(cfg.kind, s, i)) for s in cfg.seeds for i in range(cfg.per_park))
    failed = 0
    bar = tqdm(total=total, initial=done, desc=f"collect {cfg.kind}", unit="traj", disable=not progress)
    if cfg.workers == 1:
        results = map(_collect_park, jobs)
    else:
        # spawn: every worker opens its own GL context; forking one that holds a context is unsafe.
        pool = mp.get_context("spawn").Pool(cfg.workers)
        results = pool.imap_unordered(_collect_park, jobs)
    try:
        for _, w, f in results:
            failed += f
            bar.update(w + f)
    finally:
        bar.close()
        if cfg.workers > 1:
            pool.close()
            pool.join()
    if failed:
        warnings.warn(f"{failed} trajectories had no path between their sampled start and goal and were skipped")
    return finalise_dataset(out, cfg.dataset_name, cfg.kind, cfg.test_fraction)


def finalise_dataset(out: Path, dataset_name: str, kind: str, test_fraction: float = 0.1) -> VisualNavDataset:
    """(Re)write the splits and data_config from every complete trajectory of `kind` in the folder."""
    ds = VisualNavDataset(out, on_error="skip")
    names = [n for n in ds.names if n.startswith(f"{kind}_")]
    write_dataset_files(out, dataset_name, {n: [n] for n in names}, test_fraction)
    return VisualNavDataset(out, dataset_name=dataset_name, split="train")
