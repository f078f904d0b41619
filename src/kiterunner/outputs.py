"""Output folders: refuse to write into a folder that holds someone else's files; write files atomically."""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from kiterunner.errors import CheckpointError, ConfigError, KiterunnerError

MARKER = ".kiterunner-output"
# Every checkpoint folder (planners, baselines, matcher): the weights and the config beside them.
WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "config.json"


class OutputDirError(KiterunnerError):
    """The output folder holds content that kiterunner did not write for this purpose."""


def check_output_dir(path: str | Path, purpose: str) -> Path:
    """Refuse `path` as an output folder for `purpose` unless it is new, empty or was made by kiterunner for that
    purpose; creates nothing (prepare_output_dir does both)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputDirError(f"output path {path} exists and is not a folder")
    marker = path / MARKER
    if path.exists() and any(path.iterdir()):
        if not marker.exists():
            raise OutputDirError(f"output folder {path} already holds other content; choose an empty or new folder")
        try:
            found = json.loads(marker.read_text()).get("purpose")
        except (OSError, UnicodeDecodeError, ValueError, AttributeError):
            raise OutputDirError(f"output folder {path} has an unreadable {MARKER}; choose another folder") from None
        if found != purpose:
            raise OutputDirError(f"output folder {path} holds output of '{found}', not '{purpose}'; choose another folder")
    return path


def prepare_output_dir(path: str | Path, purpose: str) -> Path:
    """Create `path`, or accept it if it is empty or was made by kiterunner for the same `purpose`.

    A marker file records the purpose, so re-running a command (or resuming it) reuses its folder, while a folder
    with unrelated files is refused before anything in it is touched."""
    path = check_output_dir(path, purpose)
    marker = path / MARKER
    path.mkdir(parents=True, exist_ok=True)
    if not marker.exists():
        marker.write_text(json.dumps({"purpose": purpose}))
    return path


@contextlib.contextmanager
def atomic_output(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """A temp file beside `path` (same filesystem, so the final rename is atomic) for the caller to write; on
    success it gets mode 0644 (mkstemp makes files private; outputs are ordinary files) and replaces `path`, on
    any error it is removed and `path` is left as it was."""
    path = Path(path)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    path = Path(path)
    with atomic_output(path) as tmp:
        tmp.write_bytes(data)
    return path


def check_output_file(path: str | Path, *, overwrite: bool, inputs: tuple[str | Path, ...] = (),
                      option: str = "--out") -> Path:
    """Refuse an output file path before any work: one that is one of the `inputs` (however spelled), an existing
    folder, one under a missing folder, or (unless `overwrite`) an existing file."""
    path = Path(path)
    for src in inputs:
        if path.resolve() == Path(src).resolve():
            raise OutputDirError(f"{option} {path} is the input {src}; choose another output path")
    if path.is_dir():
        raise OutputDirError(f"{option} {path} is a folder; give a file path")
    if not path.parent.is_dir():
        raise OutputDirError(f"{option} {path}: folder {path.parent} does not exist")
    if path.exists() and not overwrite:
        raise OutputDirError(f"{option} {path} already exists; pass --overwrite to replace it")
    return path


def save_png(path: str | Path, image) -> Path:
    """Write an image (HxW or HxWx3 uint8 array, or a PIL image) as PNG, atomically."""
    import io

    from PIL import Image

    img = image if isinstance(image, Image.Image) else Image.fromarray(image)
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return atomic_write_bytes(path, buf.getvalue())


def read_resume_state(path: str | Path, what: str) -> dict:
    """A training run's resume state (written with torch.save), read with weights_only=True so that a planted
    file cannot run code; anything unreadable or not a mapping raises CheckpointError naming the file."""
    import torch

    try:
        state = torch.load(Path(path), map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated, random or hostile bytes raise many kinds of errors
        raise CheckpointError(f"cannot resume {what}: {path} is corrupt or not a kiterunner resume state "
                              f"({type(exc).__name__}); delete it to start anew") from None
    if not isinstance(state, dict):
        raise CheckpointError(f"cannot resume {what}: {path} does not hold a resume state")
    return state


def write_checkpoint(directory: str | Path, tensors: dict, metadata: dict[str, str], json_files: dict[str, object]
                     ) -> Path:
    """A checkpoint folder: WEIGHTS_FILE (safetensors with `metadata`) and the JSON side files (name -> value),
    each written atomically, so that a crash mid-save leaves every file whole (old or new)."""
    from safetensors.torch import save_file

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    with atomic_output(directory / WEIGHTS_FILE) as tmp:
        save_file({k: v.contiguous() for k, v in tensors.items()}, str(tmp), metadata=metadata)
    for name, value in json_files.items():
        atomic_write_bytes(directory / name, json.dumps(value, indent=2).encode())
    return directory


def read_checkpoint_json(directory: str | Path, names: tuple[str, ...], what: str,
                         error: type[KiterunnerError] = CheckpointError) -> list:
    """The parsed JSON side files of a checkpoint folder, in the order of `names`; `error` naming `what` and the
    file when the folder lacks WEIGHTS_FILE or one of them, or one is unreadable."""
    directory = Path(directory)
    for name in (WEIGHTS_FILE, *names):
        if not (directory / name).is_file():
            raise error(f"{what} {directory} lacks {name}")
    values = []
    for name in names:
        try:
            values.append(json.loads((directory / name).read_text()))
        except (OSError, ValueError) as exc:
            raise error(f"{what} {directory}: {name} is unreadable json ({exc})") from None
    return values


def read_model_checkpoint(directory: str | Path, config_class, side_files: tuple[str, ...], kind: str,
                          what: str) -> tuple[object, list, dict]:
    """(config, the other JSON side files' values, tensors) of a model's checkpoint folder: CONFIG_FILE read into
    `config_class` (its validation errors named after the folder), the weights checked finite and labelled `kind`
    (their metadata's "kind") by the model that wrote them, so that another part's folder is refused by name."""
    from safetensors import safe_open

    directory = Path(directory)
    config_dict, *side = read_checkpoint_json(directory, (CONFIG_FILE, *side_files), what)
    try:
        config = config_class.from_dict(config_dict)
    except ConfigError as exc:
        raise CheckpointError(f"{what} {directory}: {exc}") from None
    tensors = load_weights(directory / WEIGHTS_FILE)
    with safe_open(str(directory / WEIGHTS_FILE), "pt") as f:
        found = (f.metadata() or {}).get("kind")
    if found != kind:
        raise CheckpointError(f"{what} {directory} holds {found or 'unlabelled'} weights, not {kind}")
    return config, side, tensors


def shipped_weights(part: str) -> Path:
    """Folder of a part's checkpoint shipped in the package (kiterunner/weights/<part>), whichever part asks."""
    return Path(__file__).resolve().parent / "weights" / part


def load_weights(path: str | Path, error: type[KiterunnerError] = CheckpointError) -> dict:
    """The tensors of a safetensors weights file; `error` (naming the file) when it is unreadable or when a
    floating-point tensor holds NaN or infinite values (a diverged or tampered checkpoint would only give garbage)."""
    import torch
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    try:
        state = load_file(str(path))
    except (SafetensorError, OSError, ValueError) as exc:
        raise error(f"{path} is corrupt: not a readable safetensors file ({exc})") from None
    bad = sorted(k for k, v in state.items() if v.is_floating_point() and not bool(torch.isfinite(v).all()))
    if bad:
        raise error(f"{path} holds NaN or infinite weights ({len(bad)} tensor(s), e.g. {bad[0]}); the checkpoint "
                    "is unusable")
    return state


def load_into(model, tensors: dict, what: str, error: type[KiterunnerError] = CheckpointError):
    """Load checkpoint `tensors` into `model` (in float32, then eval mode) after checking they are exactly its
    parameters and buffers with their shapes; `error` names `what` and the first mismatches otherwise."""
    own = model.state_dict()
    missing = sorted(set(own) - set(tensors))
    unexpected = sorted(set(tensors) - set(own))
    wrong = [k for k in own if k in tensors and tensors[k].shape != own[k].shape]
    if missing or unexpected or wrong:
        raise error(f"{what} does not match its config.json: missing {missing[:3]}, unexpected {unexpected[:3]}, "
                    f"wrong shapes {wrong[:3]}")
    model.load_state_dict({k: v.float() for k, v in tensors.items()})
    return model.eval()
