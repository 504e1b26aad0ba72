"""The DATASET layout (docs/contract.md, "Dataset layout"): its names, checks and reader.

```
DATASET/
  manifest.json            format version, rubdx version, creation time, resolved config, seed,
                           class counts, fs_hz, n_samples, and which parts are complete
  records.parquet          one row per record
  signals/part-00000.npy   float32 (rows, n_samples) in m/s^2, plain .npy
  records/part-00000.parquet   the rows of records.parquet that belong to part 0 (for resuming)
```
Every file of it is written through ``rubdx.atomic`` (a temporary name in its final folder,
renamed into place), so an interrupted writer never leaves a file that looks whole.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path


import numpy as np
import pandas as pd

from rubdx.atomic import TMP_MARK, json_default
from rubdx.errors import DatasetError

FORMAT_VERSION = 1
MANIFEST = "manifest.json"
RECORDS = "records.parquet"
SIGNALS_DIR = "signals"
PART_RECORDS_DIR = "records"


def part_name(index: int) -> str:
    return f"part-{index:05d}"


def remove_stale_temporaries(root: Path) -> int:
    """Delete temporary files an interrupted writer left behind; return how many."""
    n = 0
    for p in Path(root).rglob(f".*{TMP_MARK}*"):
        p.unlink(missing_ok=True)
        n += 1
    return n


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def config_hash(config: dict) -> str:
    """Stable hash of a resolved config (sorted JSON)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=json_default).encode()).hexdigest()


def config_differences(a: dict, b: dict, prefix: str = "") -> list[str]:
    """The dotted keys where two (nested) configs differ, sorted."""
    keys = []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k), b.get(k)
        if isinstance(va, dict) and isinstance(vb, dict):
            keys += config_differences(va, vb, f"{prefix}{k}.")
        elif va != vb:
            keys.append(f"{prefix}{k}")
    return keys


def read_manifest(root: Path) -> dict:
    path = Path(root) / MANIFEST
    if not Path(root).exists():
        raise DatasetError(f"{root}: does not exist (rubdx generate out={root} makes a DATASET there)")
    if not path.is_file():
        raise DatasetError(f"{root}: no {MANIFEST}; not a rubdx DATASET")
    try:
        manifest = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: not valid JSON ({exc})") from exc
    if manifest.get("format_version") != FORMAT_VERSION:
        raise DatasetError(f"{root}: dataset format version {manifest.get('format_version')!r}, "
                           f"this rubdx reads version {FORMAT_VERSION}")
    return manifest


def signals_path(root: Path, part: int) -> Path:
    return Path(root) / SIGNALS_DIR / f"{part_name(part)}.npy"


def part_records_path(root: Path, part: int) -> Path:
    return Path(root) / PART_RECORDS_DIR / f"{part_name(part)}.parquet"


def part_is_complete(root: Path, entry: dict | None) -> bool:
    """Whether the part of manifest ``entry`` lies in ``root`` with the signals and records it names
    (their sha256)."""
    if not entry:
        return False
    sig, rec = signals_path(root, entry["part"]), part_records_path(root, entry["part"])
    return (sig.is_file() and rec.is_file() and file_sha256(sig) == entry["signals_sha256"]
            and file_sha256(rec) == entry["records_sha256"])


class Dataset:
    """A complete DATASET opened for reading; signals are memory-mapped, never loaded whole."""

    def __init__(self, root: Path | str):
        self.root = Path(root)
        self.manifest = read_manifest(self.root)
        if not self.manifest.get("complete"):
            raise DatasetError(f"{self.root}: dataset is incomplete (re-run `rubdx generate` with the "
                               "same arguments to finish it)")
        self.records = pd.read_parquet(self.root / RECORDS)
        self._parts: dict[int, np.ndarray] = {}

    def identity(self) -> dict:
        """What names this dataset in a tracking store: path, manifest hash, size."""
        return {"path": str(self.root.resolve()), "manifest_sha256": file_sha256(self.root / MANIFEST),
                "records_sha256": self.manifest.get("records_sha256"), "n_records": len(self.records),
                "config_sha256": self.manifest.get("config_sha256")}

    @property
    def fs_hz(self) -> float:
        return float(self.manifest["fs_hz"])

    @property
    def n_samples(self) -> int:
        return int(self.manifest["n_samples"])

    def part(self, index: int) -> np.ndarray:
        """Memory-mapped float32 array (rows, n_samples) of one part."""
        if index not in self._parts:
            arr = np.load(signals_path(self.root, index), mmap_mode="r", allow_pickle=False)
            if arr.dtype != np.float32 or arr.ndim != 2 or arr.shape[1] != self.n_samples:
                raise DatasetError(f"{signals_path(self.root, index)}: expected float32 (rows, "
                                   f"{self.n_samples}), found {arr.dtype} {arr.shape}")
            self._parts[index] = arr
        return self._parts[index]

    def signal(self, record_id: str) -> np.ndarray:
        row = self.records.loc[self.records["record_id"] == record_id]
        if row.empty:
            raise KeyError(f"{self.root}: no record {record_id!r}")
        return np.asarray(self.part(int(row["part"].iloc[0]))[int(row["row"].iloc[0])])

    def frame(self, rows: pd.DataFrame | None = None) -> pd.DataFrame:
        """The model input of ``rows`` (default all): columns signal, fs_hz, speed_hz, n_blades
        (``features.transformer.CasingFeatures``'s input), indexed like ``rows``."""
        rows = self.records if rows is None else rows
        sig = self.signals(rows)
        return pd.DataFrame({"signal": list(sig), "fs_hz": rows["fs_hz"].to_numpy(float),
                             "speed_hz": rows["speed_hz"].to_numpy(float),
                             "n_blades": rows["n_blades"].to_numpy(float)}, index=rows.index)

    def signals(self, rows: pd.DataFrame | None = None) -> np.ndarray:
        """Signals of ``rows`` (default: all records) in their order, as one float32 array."""
        rows = self.records if rows is None else rows
        out = np.empty((len(rows), self.n_samples), dtype=np.float32)
        for i, (part, row) in enumerate(zip(rows["part"].to_numpy(), rows["row"].to_numpy())):
            out[i] = self.part(int(part))[int(row)]
        return out
