"""The numeric variables of a MATLAB .mat file, by name, as ``rubdx.recordings`` picks a signal among them.

- v4 to v7.2 files: ``scipy.io.loadmat``.
- v7.3 files (HDF5 behind a 512-byte MATLAB header: ``save -v7.3``, MATLAB's choice for variables
  over 2 GB and the default of some setups): ``h5py``. Each array is transposed back to MATLAB's
  shape, since HDF5 stores MATLAB's column-major arrays with their axes reversed.
- A 1x1 struct's fields are variables of their own, named ``struct.field`` (nested:
  ``rec.daq.accel``), as a DAQ toolbox or a lab's script saves a recording with its metadata.
- A sampling rate saved beside the signal (``rec.fs`` beside ``rec.accel``, ``fs`` beside ``acc``;
  RATE_NAMES) is the file's rate, which a given ``fs_hz`` must then agree with (``mat_rate``).
- What is no signal is left out and said why (``MatVariables.skipped``): an empty array, complex,
  logical, text, a cell array, a struct array of several elements, a sparse matrix, a MATLAB
  object (``string``, ``datetime``, ``table``) or a function handle.
"""
from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rubdx.errors import RecordingError

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"  # the HDF5 format signature (HDF5 File Format Specification, "Superblock")
MAT73_USERBLOCK = 512  # a v7.3 MAT file's MATLAB header precedes the HDF5 superblock at byte 512
NUMERIC_CLASSES = {"double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"}


@dataclass
class MatVariables:
    """A MAT file's numeric arrays by name (``arrays``; read from a v7.3 file: the one asked for,
    ``mat_variables``'s ``only``), the names of all of them (``numeric``) and why each other
    variable is none (``skipped``)."""

    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    numeric: list[str] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)


# names a lab's script gives the sampling rate (Hz) it saves beside a signal
RATE_NAMES = ("fs", "Fs", "FS", "fs_hz", "sample_rate", "SampleRate", "sampling_rate", "samplerate", "srate")


def rate_names(signal: str) -> list[str]:
    """The RATE_NAMES beside the variable ``signal`` (``rec.accel``: ``rec.fs``...; ``acc``: ``fs``...)."""
    prefix = signal.rpartition(".")[0]
    return [f"{prefix}.{n}" if prefix else n for n in RATE_NAMES]


def mat_rate(found: "MatVariables", signal: str) -> float | None:
    """The sampling rate (Hz) saved beside ``signal`` (``rate_names``: the first a positive finite
    scalar), or None."""
    for name in rate_names(signal):
        v = found.arrays.get(name)
        if v is not None and v.size == 1 and np.isfinite(v).all() and float(v.ravel()[0]) > 0:
            return float(v.ravel()[0])
    return None


def _why_not_numeric(value: np.ndarray) -> str | None:
    """Why a plain array of ``loadmat`` or ``h5py`` is no signal, or None for a numeric one."""
    kind = value.dtype.kind
    if kind == "c" or (value.dtype.names is not None and set(value.dtype.names) == {"real", "imag"}):
        return "is complex"
    if kind == "b":
        return "is logical"
    if kind in "US":
        return "is text"
    if kind == "O":
        return "is a cell array"
    if kind not in "iuf":
        return f"is of type {value.dtype}"
    if value.size == 0:
        return "is empty"
    return None


def _flatten_v5(name: str, value, out: MatVariables) -> None:
    """``loadmat``'s ``value`` under ``name``: a 1x1 struct's fields as ``name.field`` (recursively)."""
    from scipy.sparse import issparse

    if issparse(value):
        out.skipped[name] = "is a sparse matrix"
    elif type(value) is not np.ndarray:  # scipy's MatlabObject, MatlabFunction, MatlabOpaque subclass ndarray
        out.skipped[name] = "is a MATLAB object or function handle"
    elif value.dtype.names:
        if value.size != 1:
            out.skipped[name] = f"is a struct array of {value.size} elements"
            return
        record = value.reshape(-1)[0]
        out.skipped[name] = "is a struct: its fields are " + ", ".join(f"{name}.{f}" for f in value.dtype.names)
        for f in value.dtype.names:
            _flatten_v5(f"{name}.{f}", record[f], out)
    elif _why_not_numeric(value):
        out.skipped[name] = _why_not_numeric(value)
    else:
        out.arrays[name] = value
        out.numeric.append(name)


def _is_mat73(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            f.seek(MAT73_USERBLOCK)
            return f.read(len(HDF5_SIGNATURE)) == HDF5_SIGNATURE
    except OSError:
        return False


def _hdf5_variables(path: Path, only: Collection[str] | None = None) -> MatVariables:
    """The numeric arrays of a v7.3 file in MATLAB's shape, structs (HDF5 groups) as ``struct.field``;
    with ``only``, those variables' data alone are read (v7.3 holds variables over 2 GB)."""
    import h5py

    out = MatVariables()

    def walk(group, prefix: str) -> None:
        for key, item in group.items():
            if key.startswith("#"):  # #refs# (cell contents), #subsystem# (objects)
                continue
            name = f"{prefix}{key}"
            cls = item.attrs.get("MATLAB_class", b"")
            cls = cls.decode() if isinstance(cls, bytes) else str(cls)
            if isinstance(item, h5py.Group):
                if "MATLAB_sparse" in item.attrs:
                    out.skipped[name] = "is a sparse matrix"
                elif cls in ("", "struct"):
                    out.skipped[name] = "is a struct: its fields are " + ", ".join(
                        f"{name}.{k}" for k in item if not k.startswith("#"))
                    walk(item, name + ".")
                else:
                    out.skipped[name] = f"is of MATLAB class {cls}"
            elif item.attrs.get("MATLAB_empty", 0):
                out.skipped[name] = "is empty"
            elif cls == "logical":
                out.skipped[name] = "is logical"
            elif cls == "char":
                out.skipped[name] = "is text"
            elif cls == "cell":
                out.skipped[name] = "is a cell array"
            elif cls in NUMERIC_CLASSES:
                why = _why_not_numeric(np.empty(0 if item.size == 0 else 1, item.dtype))
                if why:
                    out.skipped[name] = why
                else:
                    out.numeric.append(name)
                    if only is None or name in only:
                        out.arrays[name] = np.asarray(item[()]).T
            else:  # string, datetime, function_handle...: MATLAB objects behind #subsystem#
                out.skipped[name] = "is a MATLAB object or function handle"

    try:
        with h5py.File(path, "r") as f:
            walk(f, "")
    except (OSError, ValueError, KeyError) as exc:
        raise RecordingError(path, f"not a readable MATLAB v7.3 (HDF5) file ({type(exc).__name__}: {exc})") from None
    return out


def mat_variables(path: Path, only: Collection[str] | None = None) -> MatVariables:
    """Every numeric variable of the .mat file ``path`` (any version) by name, struct fields as
    ``struct.field``, and why each other variable is none; ``only``: of the arrays, those alone are
    read from a v7.3 file. A damaged file raises ``RecordingError`` naming it."""
    path = Path(path)
    if _is_mat73(path):
        return _hdf5_variables(path, only)
    from scipy.io import loadmat

    try:
        raw = loadmat(path)
    except NotImplementedError:  # a v7.3 header whose HDF5 part is missing or damaged
        raise RecordingError(path, "MATLAB v7.3 file without a readable HDF5 part") from None
    except Exception as exc:  # OSError, ValueError, IndexError... on a damaged file
        raise RecordingError(path, f"not a readable MAT file ({type(exc).__name__}: {exc})") from None
    out = MatVariables()
    for name, value in raw.items():
        if not name.startswith("__"):
            _flatten_v5(name, value, out)
    return out
