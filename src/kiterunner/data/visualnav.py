"""Read and write datasets in the visualnav (GNM / ViNT / NoMaD) layout.

The layout is the one used by github.com/robodhruv/visualnav-transformer for RECON, SCAND,
GoStanford2 and SACSoN::

    ROOT/<traj_name>/0.jpg ... (T-1).jpg
    ROOT/<traj_name>/traj_data.pkl        {"position": float [T,2] metres, "yaw": float [T] radians}
    ROOT/<traj_name>/kiterunner.json      kiterunner's extras (absent in public datasets)
    ROOT/data_splits/<dataset>/{train,test}/traj_names.txt
    ROOT/data_config.yaml                 {<dataset>: {"metric_waypoint_spacing": ...}, "action_stats": ...}

Safety: ``traj_data.pkl`` is a pickle because the upstream format requires it, and a plain pickle load
runs whatever code the file names. It is therefore read with `load_trajectory_pickle`, a restricted
unpickler that admits only numpy arrays, numpy scalars and dtypes and builtin containers, and refuses any
other global by name, so a dataset from anyone can be read without running its code.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import pickle
import shutil
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from PIL import Image

from kiterunner.errors import ConfigError, DatasetError

__all__ = [
    "Trajectory",
    "TrajectoryRecord",
    "VisualNavDataset",
    "UnsafePickleError",
    "check_dataset_name",
    "is_complete",
    "load_trajectory_pickle",
    "read_data_config",
    "split_datasets",
    "split_names",
    "split_with_test",
    "write_dataset_files",
    "in_manoeuvre",
    "write_data_config",
    "write_splits",
    "write_trajectory",
]

TRAJ_DATA = "traj_data.pkl"
SIDE_FILE = "kiterunner.json"
SPLITS_DIRNAME = "data_splits"
# Folders of a dataset root that are not trajectories: the splits, and kiterunner's maps of the areas driven.
MAPS_DIRNAME = "maps"
RESERVED_DIRNAMES = (SPLITS_DIRNAME, MAPS_DIRNAME)
DATA_CONFIG = "data_config.yaml"
PARTIAL_PREFIX = ".partial-"
SPLITS = ("train", "test")
MOVING_OBSTACLES = "moving_obstacles"  # the agents near each frame (kiterunner.data.moving)
# Per-frame keys of the side file: when present they must have one entry per frame.
PER_FRAME_EXTRAS = ("timestamps", "gps", "heading", MOVING_OBSTACLES)


# ----------------------------------------------------------------------------- safe pickle reading

# The only globals a trajectory pickle may name: what numpy arrays, scalars and dtypes pickle to (numpy 2 names
# and the numpy 1 names that public datasets were written with), and a few harmless builtin containers.
_SAFE_GLOBALS = {
    **{(m, n): ("numpy._core.multiarray", n) for m in ("numpy.core.multiarray", "numpy._core.multiarray")
       for n in ("_reconstruct", "scalar")},
    **{(m, "_frombuffer"): ("numpy._core.numeric", "_frombuffer") for m in ("numpy.core.numeric", "numpy._core.numeric")},
    ("numpy", "ndarray"): ("numpy", "ndarray"),
    ("numpy", "dtype"): ("numpy", "dtype"),
    **{("builtins", n): ("builtins", n) for n in ("set", "frozenset", "complex", "bytearray", "slice")},
    ("collections", "OrderedDict"): ("collections", "OrderedDict"),
    ("_codecs", "encode"): ("_codecs", "encode"),  # how protocols 0-2 write bytes (a string -> bytes, no effect)
}
_NUMPY_DTYPE_MODULE = "numpy.dtypes"  # numpy 2 pickles dtypes of some kinds as numpy.dtypes.<Name>DType


class UnsafePickleError(DatasetError):
    """A pickle names a global that a trajectory file has no reason to contain (possibly hostile code)."""


class _TrajectoryUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        import importlib

        target = _SAFE_GLOBALS.get((module, name))
        if target is None and module == _NUMPY_DTYPE_MODULE and name.endswith("DType"):
            target = (module, name)
        if target is None:
            raise UnsafePickleError(f"refused to load {module}.{name}: a trajectory pickle may only hold numpy "
                                    f"arrays, numbers and builtin containers")
        module_name, attr = target
        if module_name.startswith("numpy._core") and not hasattr(np, "_core"):
            module_name = module_name.replace("numpy._core", "numpy.core")  # numpy 1.x
        return getattr(importlib.import_module(module_name), attr)

    def persistent_load(self, pid):  # noqa: ARG002 - nothing in a trajectory pickle is a persistent reference
        raise UnsafePickleError("refused a pickle with persistent references")


def load_trajectory_pickle(path: str | os.PathLike) -> Any:
    """Read a pickle (`traj_data.pkl`) without running code: only numpy arrays, scalars, dtypes and builtin
    containers are admitted; anything else raises UnsafePickleError naming it."""
    with open(path, "rb") as f:
        return _TrajectoryUnpickler(f).load()


# ----------------------------------------------------------------------------- helpers


def _check_name(name: object, what: str = "trajectory name") -> str:
    if not isinstance(name, str) or not name:
        raise DatasetError(f"invalid {what} {name!r}: must be a non-empty string")
    if "/" in name or "\\" in name or (os.altsep and os.altsep in name) or "\0" in name:
        raise DatasetError(f"invalid {what} {name!r}: must not contain path separators")
    if name.startswith("."):
        raise DatasetError(f"invalid {what} {name!r}: must not start with '.'")
    if name != name.strip():
        raise DatasetError(f"invalid {what} {name!r}: must not start or end with whitespace")
    if what == "trajectory name" and name in RESERVED_DIRNAMES:
        raise DatasetError(f"invalid {what} {name!r}: reserved for the dataset's splits and maps folders")
    return name


def check_dataset_name(name: object) -> str:
    """`name` if it can name a dataset in splits and data_config.yaml, else DatasetError saying why."""
    if name == "action_stats":
        raise DatasetError("dataset name 'action_stats' is reserved in data_config.yaml")
    return _check_name(name, "dataset name")


def _float_array(values: Any, what: str) -> np.ndarray:
    try:
        return np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be an array of numbers") from None


def _check_finite(arr: np.ndarray, what: str) -> np.ndarray:
    bad = ~np.isfinite(arr)
    if bad.any():
        rows = np.flatnonzero(bad.reshape(len(arr), -1).any(axis=1))
        raise ValueError(f"{what} must be finite: {len(rows)} of {len(arr)} frames hold NaN or infinite values "
                         f"(first at frame {rows[0]})")
    return arr


def _normalise_positions(positions: Any) -> np.ndarray:
    arr = _float_array(positions, "positions")
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"positions must have shape [T,2], got {list(arr.shape)}")
    return _check_finite(arr, "positions")


def _normalise_yaws(yaws: Any) -> np.ndarray:
    arr = _float_array(yaws, "yaw")
    if arr.ndim == 2 and arr.shape[1] == 1:
        arr = arr[:, 0]
    if arr.ndim != 1:
        raise ValueError(f"yaw must have shape [T] or [T,1], got {list(arr.shape)}")
    return _check_finite(np.ascontiguousarray(arr), "yaw")


def _to_jsonable(obj: Any) -> Any:
    """Numpy arrays/scalars to lists/Python numbers; non-finite floats to None (JSON null)."""
    if isinstance(obj, np.ndarray):
        return _to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return _to_jsonable(obj.item())
    if isinstance(obj, dict):
        return {str(k): _to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_to_jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _check_extras_lengths(extras: dict | None, n: int) -> str | None:
    if not extras:
        return None
    for key in PER_FRAME_EXTRAS:
        value = extras.get(key)
        if value is not None and len(value) != n:
            return f"extras[{key!r}] has {len(value)} entries, expected {n}"
    return None


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


# ----------------------------------------------------------------------------- writing


@dataclass
class Trajectory:
    """One trajectory to write: T positions [T,2] (m), T yaws [T] (rad), T RGB uint8 images."""

    name: str
    positions: np.ndarray
    yaws: np.ndarray
    images: Sequence[np.ndarray]
    extras: dict | None = None

    def __post_init__(self) -> None:
        _check_name(self.name)
        try:
            self.positions = _normalise_positions(self.positions)
            self.yaws = _normalise_yaws(self.yaws)
        except ValueError as exc:
            raise DatasetError(f"trajectory {self.name!r}: {exc}") from None
        n = len(self.positions)
        if len(self.yaws) != n or len(self.images) != n:
            raise DatasetError(
                f"trajectory {self.name!r}: lengths disagree: {n} positions, "
                f"{len(self.yaws)} yaws, {len(self.images)} images"
            )
        if n < 2:
            raise DatasetError(f"trajectory {self.name!r}: needs at least 2 frames, got {n}")
        if self.extras is not None and not isinstance(self.extras, dict):
            raise DatasetError(f"trajectory {self.name!r}: extras must be a dict or None")
        problem = _check_extras_lengths(self.extras, n)
        if problem:
            raise DatasetError(f"trajectory {self.name!r}: {problem}")


def write_trajectory(root: str | os.PathLike, traj: Trajectory, *, jpeg_quality: int = 95) -> Path:
    """Write ``traj`` to ``ROOT/<name>/`` atomically (via ``ROOT/.partial-<name>/``); return its path.

    Raises DatasetError if ``ROOT/<name>`` already exists. A leftover ``.partial-`` folder from
    an interrupted write of the same name is replaced.
    """
    if not 1 <= int(jpeg_quality) <= 100:
        raise ConfigError(f"jpeg_quality must be in 1..100, got {jpeg_quality}")
    root = Path(root)
    name = _check_name(traj.name)
    final = root / name
    if final.exists():
        raise DatasetError(f"trajectory {name!r} already exists at {final}; refusing to overwrite")
    root.mkdir(parents=True, exist_ok=True)
    partial = root / f"{PARTIAL_PREFIX}{name}"
    if partial.exists():
        shutil.rmtree(partial)
    partial.mkdir()
    try:
        _fill_partial(partial, traj, int(jpeg_quality))
    except Exception:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    try:
        os.rename(partial, final)
    except OSError as exc:
        raise DatasetError(f"trajectory {name!r}: could not move into place at {final}: {exc}") from None
    return final


def _fill_partial(partial: Path, traj: Trajectory, jpeg_quality: int) -> None:
    name = traj.name
    for t, img in enumerate(traj.images):
        arr = np.asarray(img)
        if arr.dtype != np.uint8 or arr.ndim != 3 or arr.shape[2] != 3:
            raise DatasetError(
                f"trajectory {name!r}: image {t} must be HxWx3 uint8, "
                f"got shape {list(arr.shape)} dtype {arr.dtype}"
            )
        Image.fromarray(arr).save(partial / f"{t}.jpg", format="JPEG", quality=jpeg_quality)

    if traj.extras is not None:
        try:
            text = json.dumps(_to_jsonable(traj.extras), allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise DatasetError(f"trajectory {name!r}: extras are not JSON-serialisable: {exc}") from None
        (partial / SIDE_FILE).write_text(text, encoding="utf-8")

    data = {"position": traj.positions.astype(np.float64), "yaw": traj.yaws.astype(np.float64)}
    with open(partial / TRAJ_DATA, "wb") as f:
        pickle.dump(data, f, protocol=4)


def is_complete(root: str | os.PathLike, name: str) -> bool:
    """True if ``ROOT/<name>/traj_data.pkl`` exists (a finished, non-partial write)."""
    if not isinstance(name, str) or not name or name.startswith(".") or "/" in name or "\\" in name:
        return False
    return (Path(root) / name / TRAJ_DATA).is_file()


def write_splits(root: str | os.PathLike, dataset_name: str, train: Sequence[str], test: Sequence[str]) -> None:
    """Write ``ROOT/data_splits/<dataset_name>/{train,test}/traj_names.txt``."""
    _check_name(dataset_name, "dataset name")
    train = [_check_name(n) for n in train]
    test = [_check_name(n) for n in test]
    overlap = sorted(set(train) & set(test))
    if overlap:
        raise DatasetError(f"dataset {dataset_name!r}: trajectories in both train and test: {overlap[:5]}")
    base = Path(root) / SPLITS_DIRNAME / dataset_name
    for split, names in (("train", train), ("test", test)):
        folder = base / split
        folder.mkdir(parents=True, exist_ok=True)
        _atomic_write_text(folder / "traj_names.txt", "".join(f"{n}\n" for n in names))


def _read_yaml(path: Path) -> dict:
    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
    except (OSError, yaml.YAMLError) as exc:
        raise DatasetError(f"cannot read {path}: {exc}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise DatasetError(f"{path} must hold a mapping, got {type(data).__name__}")
    return data


def read_data_config(path: str | os.PathLike) -> dict:
    """A data_config.yaml as a mapping (yaml.safe_load; DatasetError naming the file if unreadable)."""
    return _read_yaml(Path(path))


def write_data_config(
    root: str | os.PathLike,
    dataset_name: str,
    metric_waypoint_spacing: float,
    action_stats: dict | None = None,
    **extra: Any,
) -> None:
    """Set ``dataset_name``'s entry (and optionally ``action_stats``) in ``ROOT/data_config.yaml``.

    Other datasets' entries, and other keys of this dataset's entry, are kept.
    """
    _check_name(dataset_name, "dataset name")
    if dataset_name == "action_stats":
        raise DatasetError("dataset name 'action_stats' is reserved in data_config.yaml")
    spacing = float(metric_waypoint_spacing)
    if not math.isfinite(spacing) or spacing <= 0:
        raise ConfigError(f"metric_waypoint_spacing must be a positive number, got {metric_waypoint_spacing}")
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    path = root / DATA_CONFIG
    config = _read_yaml(path) if path.exists() else {}
    entry = dict(config.get(dataset_name) or {})
    entry["metric_waypoint_spacing"] = spacing
    entry.update(_to_jsonable(extra))
    config[dataset_name] = entry
    if action_stats is not None:
        if set(action_stats) != {"min", "max"}:
            raise ConfigError(f"action_stats must have exactly the keys 'min' and 'max', got {sorted(action_stats)}")
        config["action_stats"] = {k: [float(v) for v in np.asarray(action_stats[k]).ravel()] for k in ("min", "max")}
    _atomic_write_text(path, yaml.safe_dump(config, sort_keys=False))


# ----------------------------------------------------------------------------- reading


@dataclass
class TrajectoryRecord:
    """One trajectory as read from disk; images are loaded on demand."""

    name: str
    path: Path
    positions: np.ndarray
    yaws: np.ndarray
    extras: dict | None
    dataset: str | None = None  # the dataset of the split it was read from (None: read without splits)

    @property
    def num_frames(self) -> int:
        """Number of frames T (= number of positions)."""
        return len(self.positions)

    def frame_path(self, t: int) -> Path:
        """Path of frame ``t`` (negative indices count from the end)."""
        n = self.num_frames
        if not -n <= t < n:
            raise IndexError(f"trajectory {self.name!r}: frame {t} out of range 0..{n - 1}")
        return self.path / f"{t % n}.jpg"

    def load_image(self, t: int) -> np.ndarray:
        """Frame ``t`` as HxWx3 uint8 RGB; DatasetError if the file is missing or unreadable."""
        path = self.frame_path(t)
        try:
            with Image.open(path) as im:
                return np.asarray(im.convert("RGB"), dtype=np.uint8)
        except FileNotFoundError:
            raise DatasetError(f"trajectory {self.name!r}: frame {t} missing ({path})") from None
        except OSError as exc:
            raise DatasetError(f"trajectory {self.name!r}: frame {t} unreadable ({path}): {exc}") from None

    def load_images(self, ts: Sequence[int] | None = None) -> list[np.ndarray]:
        """Frames ``ts`` (default: all) as a list of HxWx3 uint8 arrays."""
        if ts is None:
            ts = range(self.num_frames)
        return [self.load_image(int(t)) for t in ts]


def _load_record(root: Path, name: str, dataset: str | None = None) -> TrajectoryRecord:
    """Load and cheaply validate one trajectory; raise ValueError describing the problem."""
    folder = root / name
    if not folder.is_dir():
        raise ValueError(f"folder {folder} does not exist")
    try:
        files = set(os.listdir(folder))
    except OSError as exc:
        raise ValueError(f"cannot list {folder}: {exc}") from None
    if TRAJ_DATA not in files:
        raise ValueError(f"{TRAJ_DATA} missing")
    try:
        data = load_trajectory_pickle(folder / TRAJ_DATA)
    except UnsafePickleError as exc:
        raise ValueError(f"unsafe {TRAJ_DATA}: {exc}") from None
    except Exception as exc:  # a broken pickle can raise almost anything
        raise ValueError(f"unreadable {TRAJ_DATA}: {type(exc).__name__}: {exc}") from None
    if not isinstance(data, dict) or "position" not in data or "yaw" not in data:
        raise ValueError(f"{TRAJ_DATA} must be a dict with keys 'position' and 'yaw'")
    positions = _normalise_positions(data["position"])
    yaws = _normalise_yaws(data["yaw"])
    n = len(positions)
    if len(yaws) != n:
        raise ValueError(f"mismatched lengths: {n} positions, {len(yaws)} yaws")
    if n < 1:
        raise ValueError("no frames")
    missing = [t for t in range(n) if f"{t}.jpg" not in files]
    if missing:
        shown = ", ".join(f"{t}.jpg" for t in missing[:5]) + (", ..." if len(missing) > 5 else "")
        raise ValueError(f"{len(missing)} of {n} frames missing: {shown}")
    extras = None
    if SIDE_FILE in files:
        try:
            extras = json.loads((folder / SIDE_FILE).read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ValueError(f"unreadable {SIDE_FILE}: {exc}") from None
        if not isinstance(extras, dict):
            raise ValueError(f"{SIDE_FILE} must hold a JSON object")
        try:
            problem = _check_extras_lengths(extras, n)
        except TypeError:
            problem = f"{SIDE_FILE} has a per-frame entry that is not a list"
        events = extras.get("events")
        if events is not None and not (isinstance(events, list) and all(isinstance(e, dict) for e in events)):
            problem = f"{SIDE_FILE}: 'events' must be a list of objects, got {type(events).__name__}"
        if problem:
            raise ValueError(problem)
    return TrajectoryRecord(name=name, path=folder, positions=positions, yaws=yaws, extras=extras, dataset=dataset)


def in_manoeuvre(record: TrajectoryRecord) -> np.ndarray:
    """bool [num_frames]: frames inside a bump manoeuvre listed in the side file (none for other datasets)."""
    extras = record.extras or {}
    spans = extras.get("manoeuvres") or []
    out = np.zeros(record.num_frames, dtype=bool)
    if not spans:
        return out
    if "timestamps" not in extras:  # the reader checks their count when they are present
        raise DatasetError(f"trajectory {record.name!r} lists manoeuvres but no timestamps, so they cannot be placed")
    t = np.asarray(extras["timestamps"], float)
    try:
        bounds = np.asarray(spans, dtype=float).reshape(len(spans), 2)
    except (TypeError, ValueError):
        raise DatasetError(f"trajectory {record.name!r}: the side file's manoeuvres must be [start, end] pairs of "
                           "seconds") from None
    for a, b in bounds:
        out |= (t >= a) & (t <= b)
    return out


def split_datasets(splits_dir: str | os.PathLike) -> list[tuple[Path, str]]:
    """(splits_dir argument of VisualNavDataset, dataset name) of each dataset in a splits folder laid out as the
    peer's data_split.py writes it: `<dataset>/{train,test}/traj_names.txt`, or one dataset's
    `{train,test}/traj_names.txt` (the dataset named by the folder)."""
    splits_dir = Path(splits_dir)
    if not splits_dir.is_dir():
        raise DatasetError(f"splits folder {splits_dir} does not exist")
    if any((splits_dir / s / "traj_names.txt").is_file() for s in SPLITS):
        return [(splits_dir.parent, splits_dir.name)]
    found = sorted(p.name for p in splits_dir.iterdir()
                   if p.is_dir() and any((p / s / "traj_names.txt").is_file() for s in SPLITS))
    if not found:
        raise DatasetError(f"splits folder {splits_dir} holds no {{train,test}}/traj_names.txt, neither directly "
                           "nor in a folder per dataset")
    return [(splits_dir, name) for name in found]


class VisualNavDataset:
    """A visualnav-layout dataset folder, validated at construction.

    ``split=None`` takes every trajectory folder under ``root``; ``"train"``/``"test"`` reads
    ``<splits_dir>/<dataset_name>/<split>/traj_names.txt`` (``splits_dir`` defaults to
    ``ROOT/data_splits``). ``on_error="raise"`` raises DatasetError on the first bad trajectory;
    ``"skip"`` warns, leaves it out and records it in :attr:`skipped`.
    """

    def __init__(
        self,
        root: str | os.PathLike,
        *,
        dataset_name: str | None = None,
        split: str | None = None,
        splits_dir: str | os.PathLike | None = None,
        on_error: str = "raise",
    ) -> None:
        if split not in (None, *SPLITS):
            raise ConfigError(f"split must be None, 'train' or 'test', got {split!r}")
        if on_error not in ("raise", "skip"):
            raise ConfigError(f"on_error must be 'raise' or 'skip', got {on_error!r}")
        self.root = Path(root)
        if not self.root.is_dir():
            raise DatasetError(f"dataset folder {self.root} does not exist")
        self.splits_dir = Path(splits_dir) if splits_dir is not None else self.root / SPLITS_DIRNAME
        self.split = split
        self.on_error = on_error
        config_path = self.root / DATA_CONFIG
        self._data_config = _read_yaml(config_path) if config_path.is_file() else {}

        if split is not None and dataset_name is None:
            dataset_name = self._only_split_dataset()
        self.dataset_name = dataset_name

        if split is None:
            candidates = sorted(
                e.name
                for e in os.scandir(self.root)
                if e.is_dir() and not e.name.startswith(".") and e.name not in RESERVED_DIRNAMES
            )
        else:
            candidates = self._read_split_file()

        self.skipped: list[tuple[str, str]] = []
        self._records: dict[str, TrajectoryRecord] = {}
        for name in candidates:
            try:
                _check_name(name)
                record = _load_record(self.root, name, dataset_name if split is not None else None)
            except (ValueError, TypeError, DatasetError) as exc:
                reason = str(exc)
                if on_error == "raise":
                    raise DatasetError(f"trajectory {name!r} in {self.root}: {reason}") from None
                warnings.warn(f"skipping trajectory {name!r} in {self.root}: {reason}", stacklevel=2)
                self.skipped.append((name, reason))
                continue
            self._records[name] = record
        self._names = list(self._records)

    def _only_split_dataset(self) -> str:
        if not self.splits_dir.is_dir():
            raise DatasetError(f"splits folder {self.splits_dir} does not exist")
        found = sorted(e.name for e in os.scandir(self.splits_dir) if e.is_dir() and not e.name.startswith("."))
        if len(found) != 1:
            raise DatasetError(
                f"dataset_name not given and {self.splits_dir} holds {len(found)} datasets {found}; pass dataset_name"
            )
        return found[0]

    def _read_split_file(self) -> list[str]:
        path = self.splits_dir / str(self.dataset_name) / str(self.split) / "traj_names.txt"
        try:
            lines = path.read_text(encoding="utf-8").splitlines()
        except FileNotFoundError:
            raise DatasetError(f"split file {path} does not exist") from None
        except OSError as exc:
            raise DatasetError(f"cannot read split file {path}: {exc}") from None
        # Upstream writes one name a line; tolerate blank lines and duplicates.
        return list(dict.fromkeys(line.strip() for line in lines if line.strip()))

    @property
    def names(self) -> list[str]:
        """Names of the (valid) trajectories, in order."""
        return list(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __getitem__(self, key: int | str) -> TrajectoryRecord:
        if isinstance(key, str):
            try:
                return self._records[key]
            except KeyError:
                raise KeyError(f"no trajectory {key!r} in {self.root}") from None
        return self._records[self._names[key]]

    def __iter__(self) -> Iterator[TrajectoryRecord]:
        return (self._records[n] for n in self._names)

    @property
    def data_config(self) -> dict:
        """Contents of ``ROOT/data_config.yaml`` (empty dict if absent)."""
        return self._data_config

    @property
    def metric_waypoint_spacing(self) -> float | None:
        """``metric_waypoint_spacing`` of ``dataset_name`` (or of the only dataset in the config)."""
        name = self.dataset_name
        if name is None:
            datasets = [k for k, v in self._data_config.items() if k != "action_stats" and isinstance(v, dict)]
            if len(datasets) != 1:
                return None
            name = datasets[0]
        entry = self._data_config.get(name)
        if not isinstance(entry, dict) or entry.get("metric_waypoint_spacing") is None:
            return None
        return float(entry["metric_waypoint_spacing"])


# ----------------------------------------------------------------------------- splitting


def split_names(names: Sequence[str], test_fraction: float = 0.1, seed: int = 0) -> tuple[list[str], list[str]]:
    """Split ``names`` into (train, test) by hashing each name; adding names never moves old ones."""
    if not 0.0 <= test_fraction <= 1.0:
        raise ConfigError(f"test_fraction must be in [0, 1], got {test_fraction}")
    train: list[str] = []
    test: list[str] = []
    for name in dict.fromkeys(names):
        (test if _hash_fraction(name, seed) < test_fraction else train).append(name)
    return train, test


def _hash_fraction(name: str, seed: int) -> float:
    digest = hashlib.sha1(f"{seed}:{name}".encode()).digest()
    return int.from_bytes(digest[:8], "big") / 2.0**64


def split_with_test(groups: dict[str, Sequence[str]], test_fraction: float = 0.1, seed: int = 0
                    ) -> tuple[list[str], list[str]]:
    """Split trajectories into (train, test) by whole groups (e.g. the pieces of one drive stay together), hashing
    each group's key as `split_names` does, but never leaving either split empty when there are two or more
    trajectories: the peer's training script fails on an empty test split. The group hashed nearest the
    boundary moves over; a single group gives its last trajectory to the test split."""
    keys = list(dict.fromkeys(groups))
    train_keys, test_keys = split_names(keys, test_fraction, seed)
    total = sum(len(groups[k]) for k in keys)
    if total >= 2 and len(keys) >= 2 and (not train_keys or not test_keys):
        side = test_keys if test_keys else train_keys
        # into the empty split: the test group hashed highest, or the train group hashed lowest
        move = (max if side is test_keys else min)(side, key=lambda k: _hash_fraction(k, seed))
        side.remove(move)
        (train_keys if side is test_keys else test_keys).append(move)
    train = [n for k in train_keys for n in groups[k]]
    test = [n for k in test_keys for n in groups[k]]
    if total >= 2 and len(keys) == 1:
        names = list(groups[keys[0]])
        train, test = names[:-1], names[-1:]
    return train, test


@dataclass(frozen=True)
class DatasetFiles:
    """What `write_dataset_files` wrote: the split, the dataset's spacing and its action_stats (peer definition)."""

    train: list[str]
    test: list[str]
    metric_waypoint_spacing: float
    action_stats: dict | None  # None when no trajectory is longer than the peer's horizon

    def peer_entry(self, dataset_name: str) -> str:
        """The data_config.yaml entry a user adds to the peer's package for this dataset."""
        from kiterunner.data.peer import peer_config_entry

        return peer_config_entry(dataset_name, self.metric_waypoint_spacing, self.action_stats)


def write_dataset_files(root: str | os.PathLike, dataset_name: str, groups: dict[str, Sequence[str]],
                        test_fraction: float = 0.1, seed: int = 0) -> DatasetFiles:
    """(Re)write the splits of `dataset_name` (trajectories grouped as `split_with_test` takes them) and its
    data_config.yaml entry: the mean moving step as metric_waypoint_spacing, and action_stats as the peer defines
    them, kept per dataset (`dataset_action_stats`) and, at the top level, widened over every dataset of the file."""
    from kiterunner.data.peer import peer_action_stats

    root = Path(root)
    names = [n for members in groups.values() for n in members]
    train, test = split_with_test(groups, test_fraction, seed)
    if len(names) == 1:
        warnings.warn(f"dataset {dataset_name!r} has one trajectory, so its test split is empty; GNM/ViNT/NoMaD "
                      "training needs at least one test trajectory", stacklevel=2)
    write_splits(root, dataset_name, train, test)
    records = [_load_record(root, n) for n in names]
    steps = np.concatenate([np.linalg.norm(np.diff(r.positions, axis=0), axis=1) for r in records])
    moving = steps[steps > 1e-3]
    spacing = max(float(moving.mean()), 1e-3) if len(moving) else 0.25
    try:
        stats = peer_action_stats([(r.positions, r.yaws) for r in records], spacing)
    except ConfigError as exc:
        warnings.warn(f"dataset {dataset_name!r}: {exc}", stacklevel=2)
        stats = None
    path = root / DATA_CONFIG
    config = _read_yaml(path) if path.exists() else {}
    everything = [v["dataset_action_stats"] for k, v in config.items()
                  if k != dataset_name and isinstance(v, dict) and isinstance(v.get("dataset_action_stats"), dict)]
    everything += [stats] if stats else []
    shared = ({"min": np.min([s["min"] for s in everything], axis=0),
               "max": np.max([s["max"] for s in everything], axis=0)} if everything else None)
    write_data_config(root, dataset_name, spacing, action_stats=shared, dataset_action_stats=stats)
    return DatasetFiles(train, test, spacing, stats)
