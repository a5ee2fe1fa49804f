"""Reading and writing files: text and mappings read with errors naming the file, outputs
written atomically with the umask's permissions, values made JSON-able, folders of outputs
that appear whole or not at all."""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np
import yaml

from swarmpath.errors import SwarmpathError


def read_text(path: str | os.PathLike, label: str | None = None) -> str:
    """A text file's content; SwarmpathError naming ``label`` (default: the path) on failure."""
    label = label or str(path)
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SwarmpathError(f"{label}: no such file") from None
    except IsADirectoryError:
        raise SwarmpathError(f"{label}: is a folder, not a file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SwarmpathError(f"{label}: cannot read ({exc.__class__.__name__}: {exc})") from None


def read_mapping(path: str | os.PathLike, label: str | None = None) -> Mapping[str, Any]:
    """Parse a YAML or JSON file into a mapping; SwarmpathError on any failure."""
    label = label or str(path)
    return parse_mapping(read_text(path, label), label, json_text=str(path).endswith(".json"))


def parse_mapping(text: str, label: str, *, json_text: bool = False) -> Mapping[str, Any]:
    """Parse YAML (or JSON) text into a mapping; SwarmpathError naming ``label`` on failure."""
    try:
        data = json.loads(text) if json_text else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else exc.__class__.__name__
        raise SwarmpathError(f"{label}: not valid {'JSON' if json_text else 'YAML'} ({first})") from None
    if not isinstance(data, Mapping):
        raise SwarmpathError(f"{label}: must hold a mapping at the top level (got {type(data).__name__})")
    return data


def jsonable(value: Any) -> Any:
    """Plain JSON values: arrays to lists, numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _umask() -> int:
    # os.umask can only be read by setting it; set it back at once.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_atomic(path: str | os.PathLike, text: str | bytes) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename,
    so a reader never sees a half-written file. The file gets the permissions an ordinary
    ``open`` would give it (``0o666`` less the umask), not the temporary file's ``0o600``."""
    path = Path(path)
    mode = "wb" if isinstance(text, bytes) else "w"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": "utf-8"})) as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def make_folder(path: str | os.PathLike) -> Path:
    """Create an output folder (and its parents); SwarmpathError naming it when that fails."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SwarmpathError(f"{path}: cannot create the output folder ({exc.strerror})") from None
    return path


def check_folder(path: str | os.PathLike) -> Path:
    """An output folder that can be made, without making it: a refused command leaves
    nothing behind, and a long one learns before it starts that it could not write.

    Raises
    ------
    SwarmpathError
        naming the folder, where it is a file, lies under a file, or cannot be written.
    """
    path = Path(path)
    existing = next(p for p in (path, *path.absolute().parents) if p.exists())
    if not existing.is_dir():
        problem = "is a file" if existing == path else f"{existing} is a file"
        raise SwarmpathError(f"{path}: cannot create the output folder ({problem})")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise SwarmpathError(f"{path}: cannot create the output folder ({existing} is not writable)")
    return path


@contextlib.contextmanager
def staged_folder(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary folder beside ``path`` to write a command's outputs into; on success its
    files move into ``path`` (created if missing), on any error it is removed with everything
    in it, and a ``path`` this call created is removed too: a refused command leaves nothing.
    """
    path = Path(path)
    created = not path.exists()
    make_folder(path)
    stage = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"))
    try:
        yield stage
        for item in sorted(stage.iterdir()):
            os.replace(item, path / item.name)
    except BaseException:
        if created:
            shutil.rmtree(path, ignore_errors=True)
        raise
    finally:
        shutil.rmtree(stage, ignore_errors=True)
