"""`kiterunner data export --for visualnav`: a copy of a kiterunner collection for trainers that learn from every
frame (GNM / ViNT / NoMaD).

kiterunner's collections keep the expert's deliberate bumps, their reversing recoveries and accidental collisions
(the Global Planner learns its negatives from them; the Local Planner leaves them out using the side file's
`manoeuvres`). A trainer that imitates every frame would learn to bump and back up, so the export cuts each drive at
the manoeuvre boundaries, at collision events and at any reversing step, and keeps the clean stretches as
trajectories `<drive>_<k>`. Frames are cropped to the output's aspect and resized (nothing is stretched). The export
resumes: finished pieces are kept, and a re-run with other settings is refused.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from kiterunner.data.peer import PEER_HORIZON, PEER_IMAGE_SIZE, fit_frame
from kiterunner.data.visualnav import PER_FRAME_EXTRAS, DatasetFiles, Trajectory, TrajectoryRecord, \
    VisualNavDataset, check_dataset_name, in_manoeuvre, is_complete, write_dataset_files, write_trajectory
from kiterunner.errors import ConfigError, DatasetError
from kiterunner.outputs import atomic_write_bytes, check_output_dir, prepare_output_dir

PURPOSE = "visualnav export"
SETTINGS_FILE = "export.json"


@dataclass(frozen=True)
class ExportConfig:
    image_size: tuple[int, int] = PEER_IMAGE_SIZE  # (width, height) of the exported frames
    # Shorter clean stretches are left out: NoMaD draws a sample only with 3 context frames before it and 8
    # waypoints after it.
    min_frames: int = 12
    dataset_name: str = "kiterunner"
    test_fraction: float = 0.1

    def __post_init__(self) -> None:
        if self.min_frames < 2:
            raise ConfigError(f"min_frames must be at least 2, got {self.min_frames}")
        if not 0.0 < self.test_fraction < 1.0:
            raise ConfigError(f"test_fraction must be in (0, 1), got {self.test_fraction}")
        check_dataset_name(self.dataset_name)

    def settings(self, source: Path) -> dict:
        return {"for": "visualnav", "source": str(source.resolve()), "image_size": list(self.image_size),
                "min_frames": self.min_frames}


def step_progress(positions: np.ndarray, yaws: np.ndarray) -> np.ndarray:
    """[T-1]: each step's displacement along the heading of its first frame (m; negative when reversing)."""
    d = np.diff(np.asarray(positions, float), axis=0)
    yaws = np.asarray(yaws, float)
    return d[:, 0] * np.cos(yaws[:-1]) + d[:, 1] * np.sin(yaws[:-1])


def forward_runs(positions: np.ndarray, yaws: np.ndarray, usable: np.ndarray, min_step_m: float,
                 min_frames: int) -> list[tuple[int, int]]:
    """Maximal [start, end) runs of usable frames in which every step moves forward by at least `min_step_m`
    (the step's displacement along the heading of its first frame, as the peer's bag processing measures it);
    runs shorter than `min_frames` are left out."""
    good_step = (step_progress(positions, yaws) >= min_step_m) & usable[:-1] & usable[1:]
    runs, start = [], None
    for i, ok in enumerate(good_step):
        if ok and start is None:
            start = i
        elif not ok and start is not None:
            runs.append((start, i + 1))
            start = None
    if start is not None:
        runs.append((start, len(positions)))
    return [(a, b) for a, b in runs if b - a >= min_frames]


def _usable_frames(record: TrajectoryRecord) -> np.ndarray:
    """False at frames inside a manoeuvre and at the frame nearest each bump event."""
    usable = ~in_manoeuvre(record)
    extras = record.extras or {}
    events = extras.get("events") or []
    if events and "timestamps" in extras:
        t = np.asarray(extras["timestamps"], float)
        for e in events:
            if e.get("type") in ("collision", "blocked") and isinstance(e.get("t"), (int, float)):
                usable[int(np.argmin(np.abs(t - float(e["t"]))))] = False
    return usable


def clean_pieces(record: TrajectoryRecord, min_frames: int) -> list[tuple[int, int]]:
    """The [start, end) frame ranges of a drive that an exporter keeps (see the module docstring)."""
    # A stop (waiting for a pedestrian) is kept: only reversing, i.e. negative progress, cuts.
    return forward_runs(record.positions, record.yaws, _usable_frames(record), -1e-3, min_frames)


def manoeuvre_share(records: Iterable[TrajectoryRecord], horizon: int = PEER_HORIZON) -> tuple[float, float]:
    """(share of frames inside manoeuvres, share of the samples a trainer of every frame draws whose `horizon`
    future frames overlap one) over the trajectories."""
    frames = samples = frames_in = samples_in = 0
    for record in records:
        inside = in_manoeuvre(record)
        frames += len(inside)
        frames_in += int(inside.sum())
        for t in range(len(inside) - horizon):
            samples += 1
            samples_in += bool(inside[t:t + horizon + 1].any())
    return frames_in / max(frames, 1), samples_in / max(samples, 1)


def piece_extras(extras: dict | None, start: int, end: int, source: str) -> dict:
    """The side file of frames [start, end) of a drive: per-frame entries sliced, no bump events or manoeuvres
    (none lie inside a piece), no map (the maps are not copied), and where the piece came from."""
    dropped = ("events", "manoeuvres", "goal", "reached_goal", "map")
    out = {k: v for k, v in (extras or {}).items() if k not in dropped}
    for key in PER_FRAME_EXTRAS:
        if key in out:
            out[key] = out[key][start:end]
    out["source"] = {"trajectory": source, "frames": [start, end]}
    return out


def export_visualnav(src: str | Path, out: str | Path, config: ExportConfig = ExportConfig(), *,
                     progress: bool = True) -> DatasetFiles:
    """Write the export of the collection in `src` to `out` (resumable); returns the splits and config written."""
    src, out = Path(src), Path(out)
    if out.resolve() == src.resolve() or src.resolve() in out.resolve().parents:
        raise ConfigError(f"--out {out} lies inside the source dataset {src}; export to another folder")
    check_output_dir(out, PURPOSE)
    settings = config.settings(src)
    if (out / SETTINGS_FILE).is_file():
        try:
            saved = json.loads((out / SETTINGS_FILE).read_text())
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise DatasetError(f"{out / SETTINGS_FILE} is unreadable ({exc}); export to a new folder") from None
        if saved != settings:
            raise DatasetError(f"{out} holds an export with other settings ({saved}); resume with the same ones or "
                               "export to a new folder")
    ds = VisualNavDataset(src, on_error="skip")  # warns naming each unreadable trajectory
    plan = {r.name: clean_pieces(r, config.min_frames) for r in ds}
    count = sum(len(p) for p in plan.values())
    if count < 2:
        raise DatasetError(f"{src}: {count} clean stretches of at least {config.min_frames} frames outside "
                           "manoeuvres; an export needs two or more (one for the test split the peer's training "
                           "needs)")
    out = prepare_output_dir(out, PURPOSE)
    atomic_write_bytes(out / SETTINGS_FILE, json.dumps(settings, indent=2).encode())
    groups: dict[str, list[str]] = {}
    bar = tqdm(total=count, desc="export visualnav", unit="traj", disable=not progress)
    for record in ds:
        for k, (a, b) in enumerate(plan[record.name]):
            name = f"{record.name}_{k}"
            groups.setdefault(record.name, []).append(name)
            if not is_complete(out, name):
                frames = [fit_frame(img, config.image_size) for img in record.load_images(range(a, b))]
                write_trajectory(out, Trajectory(name, record.positions[a:b], record.yaws[a:b], frames,
                                                 piece_extras(record.extras, a, b, record.name)))
            bar.update(1)
    bar.close()
    return write_dataset_files(out, config.dataset_name, groups, config.test_fraction)
