"""Atomic file writes: an interrupted job never leaves a half-written file that looks whole.

Every writer goes through ``write_atomic``: the content is written to a temporary sibling
(``.NAME.tmp-PID``), fsynced, then renamed onto the target (``os.replace`` is atomic on POSIX).
"""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd

TMP_MARK = ".tmp-"


def write_atomic(path: Path, write: Callable[[Path], None]) -> None:
    """Write through ``write(tmp)`` to a temporary sibling, fsync it, then rename onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}{TMP_MARK}{os.getpid()}")
    try:
        write(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def unwritable(path: Path) -> str | None:
    """Why ``write_atomic`` could not write ``path``, or None: a folder there, an ancestor that is
    a file, or a folder that refuses a file (probed: a temporary sibling created and removed in the
    nearest folder that exists, since write_atomic makes the missing ones)."""
    path = Path(path)
    if path.is_dir():
        return f"{path} is a folder"
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        return f"{folder} is a file, not a folder"
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}{TMP_MARK}probe-", dir=folder)
    except OSError as exc:
        return f"cannot write in {folder} ({exc.strerror or exc})"
    os.close(fd)
    os.unlink(probe)
    return None


def save_npy_atomic(path: Path, array: np.ndarray) -> None:
    """A plain ``.npy`` file (no pickle)."""
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.save(fh, array, allow_pickle=False)

    write_atomic(path, write)


def save_parquet_atomic(path: Path, frame: pd.DataFrame) -> None:
    write_atomic(path, lambda tmp: frame.to_parquet(tmp, index=False))


def save_json_atomic(path: Path, obj: Any) -> None:
    """Indented, key-sorted JSON; numpy scalars and arrays are converted."""
    def write(tmp: Path) -> None:
        tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=json_default) + "\n")

    write_atomic(path, write)


def save_text_atomic(path: Path, text: str) -> None:
    write_atomic(path, lambda tmp: tmp.write_text(text))


def save_bytes_atomic(path: Path, data: bytes) -> None:
    write_atomic(path, lambda tmp: tmp.write_bytes(data))


def json_default(obj: Any) -> Any:
    """``json.dumps`` fallback for numpy scalars and arrays."""
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating,)):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
