"""The numeric variables of a MATLAB .mat file, by name, as ``rubdx.recordings`` picks a signal among them.

- v4 to v7.2 files: ``scipy.io.loadmat``.
- v7.3 files (HDF5 behind a 512-byte MATLAB header: ``save -v7.3``, MATLAB's choice for variables
  over 2 GB and the default of some setups): ``h5py``. Each array is transposed back to MATLAB's
  shape, since HDF5 stores MATLAB's column-major arrays with their axes reversed.
- A struct's fields are variables of their own, named ``struct.field`` (nested:
  ``rec.daq.accel``), as a DAQ toolbox or a lab's script saves a recording with its metadata
  (``rec.accel``, ``rec.fs``). A struct array of more than one element, a cell array, a string and
  a MATLAB object are not signals and are left out.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rubdx.errors import RecordingError

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"  # the HDF5 format signature (HDF5 File Format Specification, "Superblock")
MAT73_USERBLOCK = 512  # a v7.3 MAT file's MATLAB header precedes the HDF5 superblock at byte 512
NUMERIC_CLASSES = {"double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"}


def _flatten_structs(name: str, value, out: dict[str, np.ndarray]) -> None:
    """``value`` of ``loadmat`` under ``name``, with a 1x1 struct's fields as ``name.field`` (recursively)."""
    if isinstance(value, np.ndarray) and value.dtype.names:
        if value.size == 1:
            record = value.reshape(-1)[0]
            for field in value.dtype.names:
                _flatten_structs(f"{name}.{field}", record[field], out)
        return
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        out[name] = value


def _is_mat73(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            f.seek(MAT73_USERBLOCK)
            return f.read(len(HDF5_SIGNATURE)) == HDF5_SIGNATURE
    except OSError:
        return False


def _hdf5_variables(path: Path) -> dict[str, np.ndarray]:
    """The numeric arrays of a v7.3 file, MATLAB's shape, structs (HDF5 groups) as ``struct.field``."""
    import h5py

    out: dict[str, np.ndarray] = {}

    def walk(group, prefix: str) -> None:
        for key, item in group.items():
            if key.startswith("#"):  # #refs# (cell contents), #subsystem# (objects)
                continue
            name = f"{prefix}{key}"
            cls = item.attrs.get("MATLAB_class", b"")
            cls = cls.decode() if isinstance(cls, bytes) else str(cls)
            if isinstance(item, h5py.Group):
                if cls in ("", "struct"):
                    walk(item, name + ".")
            elif cls in NUMERIC_CLASSES and not item.attrs.get("MATLAB_empty", 0) and item.dtype.kind in "iuf":
                out[name] = np.asarray(item[()]).T

    try:
        with h5py.File(path, "r") as f:
            walk(f, "")
    except (OSError, ValueError, KeyError) as exc:
        raise RecordingError(path, f"not a readable MATLAB v7.3 (HDF5) file ({type(exc).__name__}: {exc})") from None
    return out


def mat_variables(path: Path) -> dict[str, np.ndarray]:
    """Every numeric variable of the .mat file ``path`` (any version), by name; struct fields as
    ``struct.field``. A damaged file raises ``RecordingError`` naming it."""
    path = Path(path)
    if _is_mat73(path):
        return _hdf5_variables(path)
    from scipy.io import loadmat

    try:
        raw = loadmat(path)
    except NotImplementedError:  # a v7.3 header whose HDF5 part is missing or damaged
        raise RecordingError(path, "MATLAB v7.3 file without a readable HDF5 part") from None
    except Exception as exc:  # OSError, ValueError, IndexError... on a damaged file
        raise RecordingError(path, f"not a readable MAT file ({type(exc).__name__}: {exc})") from None
    out: dict[str, np.ndarray] = {}
    for name, value in raw.items():
        if not name.startswith("__"):
            _flatten_structs(name, value, out)
    return out
