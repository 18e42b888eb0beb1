"""Atomic file writes and (gzipped) JSON helpers shared by every layer.

Contract: a file written through these helpers is either absent, the old version, or the
complete new version; never a partial write (temp file in the same directory, fsync, rename).
"""

from __future__ import annotations

import gzip
import json
import os
import tempfile
from pathlib import Path
from typing import Any


class DataFileError(ValueError):
    """A file exists but cannot be read as what it claims to be; the message names the file."""


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` atomically (parent directories are created)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike, obj: Any, indent: int | None = None) -> Path:
    """Write JSON atomically; gzip-compressed when the name ends in `.gz`."""
    data = json.dumps(obj, indent=indent).encode("utf-8")
    if str(path).endswith(".gz"):
        data = gzip.compress(data, compresslevel=6, mtime=0)
    return atomic_write_bytes(path, data)


def read_json(path: str | os.PathLike) -> Any:
    """Read JSON (gzipped when the name ends in `.gz`); errors name the file."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: file not found")
    try:
        raw = path.read_bytes()
        if str(path).endswith(".gz"):
            raw = gzip.decompress(raw)
        return json.loads(raw.decode("utf-8"))
    except (OSError, EOFError, UnicodeDecodeError, json.JSONDecodeError, gzip.BadGzipFile) as e:
        raise DataFileError(f"{path}: not valid {'gzipped ' if str(path).endswith('.gz') else ''}JSON ({e})") from e
