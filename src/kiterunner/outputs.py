"""Output folders: refuse to write into a folder that holds someone else's files; write files atomically."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from kiterunner.errors import KiterunnerError

MARKER = ".kiterunner-output"


class OutputDirError(KiterunnerError):
    """The output folder holds content that kiterunner did not write for this purpose."""


def prepare_output_dir(path: str | Path, purpose: str) -> Path:
    """Create `path`, or accept it if it is empty or was made by kiterunner for the same `purpose`.

    A marker file records the purpose, so re-running a command (or resuming it) reuses its folder, while a folder
    with unrelated files is refused before anything in it is touched."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputDirError(f"output path {path} exists and is not a folder")
    marker = path / MARKER
    if path.exists() and any(path.iterdir()):
        if not marker.exists():
            raise OutputDirError(f"output folder {path} already holds other content; choose an empty or new folder")
        found = json.loads(marker.read_text()).get("purpose")
        if found != purpose:
            raise OutputDirError(f"output folder {path} holds output of '{found}', not '{purpose}'; choose another folder")
    path.mkdir(parents=True, exist_ok=True)
    if not marker.exists():
        marker.write_text(json.dumps({"purpose": purpose}))
    return path


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o644)  # mkstemp makes files private; outputs are ordinary files
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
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

    from kiterunner.errors import CheckpointError

    try:
        state = torch.load(Path(path), map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated, random or hostile bytes raise many kinds of errors
        raise CheckpointError(f"cannot resume {what}: {path} is corrupt or not a kiterunner resume state "
                              f"({type(exc).__name__}); delete it to start anew") from None
    if not isinstance(state, dict):
        raise CheckpointError(f"cannot resume {what}: {path} does not hold a resume state")
    return state
