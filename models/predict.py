"""``rubdx predict``: classify recorded signals with a trained model (CONTRACT.md).

Inputs are streamed in chunks of ``chunk_files``: worker processes read and prepare each file
(read, scale to m/s^2, resample to the model's rate, cut into the model's record length), the
main process classifies the chunk and appends its rows to a temporary table, which is renamed
onto ``out`` at the end. A file that cannot be classified becomes an ``error`` row naming the
reason; every other file is still classified.

A record longer than the model's record length is cut into consecutive windows of that length;
the file's probabilities are the normalised mean of the windows' log-probabilities (a product of
experts: every window must agree for a confident label).
"""
from __future__ import annotations

import concurrent.futures as cf
import glob
import math
import multiprocessing
import os
import sys
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.signal import resample_poly

from models.loading import LoadedModel, load_model
from rubdx import dataset as ds
from rubdx.classes import CLASSES
from rubdx.errors import ConfigError
from rubdx.recordings import RecordingError, RecordingMeta, meta_for, read_metadata, read_recording

COLUMNS = ["file", "status", "error", "label", *[f"p_{c}" for c in CLASSES], "speed_hz", "speed_source",
           "n_windows", "out_of_domain", "fs_hz", "record_id"]
EXIT_SOME_FAILED = 3
MAX_RESAMPLE_DENOMINATOR = 1000  # rational approximation of the rate ratio for resample_poly


@dataclass(frozen=True)
class Defaults:
    """Per-file settings for files without a metadata row (from the command line)."""

    fs_hz: float | None
    speed_hz: float | None
    n_blades: int
    channel: str | None
    scale: float


@dataclass
class Prepared:
    """One input ready for the model, or the reason it is not."""

    file: str
    windows: np.ndarray | None = None  # (n_windows, n_samples) float32 at the model's rate
    fs_hz: float | None = None  # the recording's own rate
    speed_hz: float | None = None
    speed_source: str | None = None
    n_blades: int = 12
    error: str = ""
    out_of_domain: list[str] = field(default_factory=list)
    record_id: str | None = None


def expand_inputs(spec: str, exclude: Path | None = None) -> list[Path]:
    """Files named by ``spec``: a file, a directory (recursive, sorted), or a glob (sorted)."""
    path = Path(spec)
    if any(ch in spec for ch in "*?["):
        files = sorted(Path(p) for p in glob.glob(spec, recursive=True) if Path(p).is_file())
    elif path.is_dir():
        files = sorted(p for p in path.rglob("*") if p.is_file() and not p.name.startswith("."))
    elif path.exists() or path.is_symlink():
        files = [path]
    else:
        raise ConfigError(f"input: {spec} does not exist")
    if exclude is not None:
        files = [f for f in files if f.resolve() != exclude.resolve()]
    if not files:
        raise ConfigError(f"input: {spec} names no files")
    return files


def _resample(x: np.ndarray, fs_in: float, fs_out: float) -> np.ndarray:
    """Polyphase, anti-aliased resampling from fs_in to fs_out (Hz)."""
    if abs(fs_in - fs_out) <= 1e-9 * fs_out:
        return x
    ratio = Fraction(fs_out / fs_in).limit_denominator(MAX_RESAMPLE_DENOMINATOR)
    return resample_poly(x, ratio.numerator, ratio.denominator)


def _windows(x: np.ndarray, n: int) -> np.ndarray:
    k = x.size // n
    return np.ascontiguousarray(x[: k * n].reshape(k, n), dtype=np.float32)


def _domain_flags(prep: Prepared, domain: dict, speed_margin: float, level_margin: float) -> list[str]:
    flags = []
    lo, hi = domain["speed_hz"]
    if prep.speed_hz is not None and not lo * (1 - speed_margin) <= prep.speed_hz <= hi * (1 + speed_margin):
        flags.append(f"speed {prep.speed_hz:.3g} Hz outside {lo:.3g}-{hi:.3g}")
    if prep.fs_hz is not None and prep.fs_hz < domain["fs_hz"] * (1 - 1e-9):
        flags.append(f"fs {prep.fs_hz:g} Hz below the model's {domain['fs_hz']:g} Hz")
    if prep.n_blades not in domain["n_blades"]:
        flags.append(f"n_blades {prep.n_blades} not in {domain['n_blades']}")
    if prep.windows is not None:
        level = float(np.log10(max(np.sqrt(np.mean(prep.windows.astype(np.float64) ** 2)), 1e-12)))
        llo, lhi = domain["log_rms"]
        if not llo - level_margin <= level <= lhi + level_margin:
            flags.append(f"rms 10^{level:.2f} m/s^2 outside 10^{llo:.2f}-10^{lhi:.2f}")
    return flags


def fit_to_model(prep: Prepared, samples: np.ndarray, fs_hz: float, domain: dict) -> Prepared:
    """Resample ``samples`` (m/s^2 at ``fs_hz``) to the model's rate and cut them into its record
    length, into ``prep.windows``; or set ``prep.error`` when the signal is too short."""
    prep.fs_hz = fs_hz
    x = _resample(samples, fs_hz, domain["fs_hz"])
    n = int(domain["n_samples"])
    if x.size < n:
        prep.error = (f"{samples.size} samples ({samples.size / fs_hz:.3g} s) is shorter than one window "
                      f"of the model ({n / domain['fs_hz']:.3g} s)")
        prep.windows = None
    else:
        prep.windows = _windows(x, n)
    return prep


def prepare_file(path: Path, meta: RecordingMeta | None, defaults: Defaults, domain: dict,
                 meta_given: bool) -> Prepared:
    """Read one file and bring it to what the model was trained on (runs in a worker)."""
    prep = Prepared(file=str(path), n_blades=meta.n_blades if meta else defaults.n_blades)
    try:
        if meta is None and meta_given and defaults.fs_hz is None and path.suffix.lower() not in (".wav", ".tdms"):
            raise RecordingError(path, "no row in the metadata CSV, and its format carries no sampling rate")
        rec = read_recording(path, channel=meta.channel if meta else defaults.channel,
                             scale=meta.scale if meta else defaults.scale,
                             fs_hz=meta.fs_hz if meta and meta.fs_hz else defaults.fs_hz)
        if rec.fs_hz is None:
            raise RecordingError(path, "no sampling rate: give fs_hz in the metadata CSV or fs_hz=")
        speed = meta.speed_hz if meta and meta.speed_hz else defaults.speed_hz
        fit_to_model(prep, rec.samples, rec.fs_hz, domain)
        if prep.error:
            raise RecordingError(path, prep.error)
        if speed is not None:
            prep.speed_hz, prep.speed_source = float(speed), "given"
        elif not estimate_speed(prep, domain):
            raise RecordingError(path, "no shaft speed given and none could be estimated from the signal")
    except RecordingError as exc:
        prep.error = exc.reason
        prep.windows = None
    except Exception as exc:  # a reader library failing in a way no check foresaw: still one row
        prep.error = f"{type(exc).__name__}: {exc}"
        prep.windows = None
    return prep


def estimate_speed(prep: Prepared, domain: dict) -> bool:
    """Set ``prep.speed_hz`` to the median speed estimated over its windows, searched from 0.75 of
    the model's lowest to 1.25 of its highest training speed; False if none could be estimated."""
    from features.speed import estimate_speed_hz

    lo, hi = domain["speed_hz"]
    est = estimate_speed_hz(prep.windows, domain["fs_hz"], low_hz=0.75 * lo, high_hz=1.25 * hi)
    est = est[np.isfinite(est)]
    if est.size == 0:
        return False
    prep.speed_hz, prep.speed_source = float(np.median(est)), "estimated"
    return True


def prepare_dataset_rows(root: Path, domain: dict, speed: str = "given") -> list[Prepared]:
    """The records of a DATASET brought to the model, with their ``speed="given"`` speed, or with
    the speed estimated from the signal as for a recording without one (``speed="estimated"``)."""
    if speed not in ("given", "estimated"):
        raise ValueError(f"speed: 'given' or 'estimated', got {speed!r}")
    data = ds.Dataset(root)
    out = []
    for _, r in data.records.iterrows():
        sig = data.part(int(r["part"]))[int(r["row"])].astype(np.float64)
        p = Prepared(file=r["record_id"], record_id=r["record_id"], fs_hz=float(r["fs_hz"]),
                     speed_hz=float(r["speed_hz"]), speed_source="given", n_blades=int(r["n_blades"]))
        fit_to_model(p, sig, p.fs_hz, domain)
        if speed == "estimated" and p.windows is not None and not estimate_speed(p, domain):
            p.error, p.windows = "no shaft speed could be estimated from the signal", None
        out.append(p)
    return out


def classify(model: LoadedModel, preps: list[Prepared], cfg: dict) -> pd.DataFrame:
    """Rows of the predictions table for ``preps`` (in their order)."""
    domain = model.metadata["domain"]
    ok = [p for p in preps if p.windows is not None]
    proba_by_file: dict[int, np.ndarray] = {}
    if ok:
        frame = pd.DataFrame({
            "signal": [w for p in ok for w in p.windows],
            "fs_hz": [float(domain["fs_hz"]) for p in ok for _ in p.windows],
            "speed_hz": [p.speed_hz for p in ok for _ in p.windows],
            "n_blades": [p.n_blades for p in ok for _ in p.windows]})
        proba = model.predict_proba(frame)
        start = 0
        for p in ok:
            k = len(p.windows)
            logp = np.log(np.clip(proba[start: start + k], 1e-12, 1.0)).mean(axis=0)
            e = np.exp(logp - logp.max())
            proba_by_file[id(p)] = e / e.sum()
            start += k
    rows = []
    for p in preps:
        row = {"file": p.file, "record_id": p.record_id, "speed_hz": p.speed_hz, "speed_source": p.speed_source,
               "fs_hz": p.fs_hz, "n_windows": 0 if p.windows is None else len(p.windows)}
        if p.windows is None:
            row.update(status="error", error=p.error, label=None, out_of_domain="")
            row.update({f"p_{c}": np.nan for c in CLASSES})
        else:
            pr = proba_by_file[id(p)]
            flags = _domain_flags(p, domain, float(cfg["speed_margin"]), float(cfg["level_margin_decades"]))
            row.update(status="ok", error="", label=CLASSES[int(np.argmax(pr))], out_of_domain="; ".join(flags))
            row.update({f"p_{c}": float(v) for c, v in zip(CLASSES, pr)})
        rows.append(row)
    return pd.DataFrame(rows, columns=COLUMNS)


def _write_table(frame: pd.DataFrame, out: Path) -> None:
    if out.suffix.lower() == ".parquet":
        ds.save_parquet_atomic(out, frame)
    else:
        ds.save_text_atomic(out, frame.to_csv(index=False))


def predict(cfg: dict) -> int:
    """Run ``rubdx predict``; return the exit code (0 all ok, 3 some failed)."""
    out = Path(str(cfg["out"]))
    if out.suffix.lower() not in (".csv", ".parquet"):
        raise ConfigError(f"out: {out} must end in .csv or .parquet")
    for key in ("workers", "chunk_files"):
        if not isinstance(cfg[key], int) or cfg[key] < 1:
            raise ConfigError(f"{key}: a whole number >= 1, got {cfg[key]!r}")
    model = load_model(str(cfg["model"]), cfg.get("tracking_uri"))  # before any file is read
    return predict_with(model, cfg)


def predict_with(model: LoadedModel, cfg: dict) -> int:
    """``predict`` with a model already loaded (the benchmark times this part)."""
    out = Path(str(cfg["out"]))
    domain = model.metadata["domain"]
    defaults = Defaults(cfg.get("fs_hz"), cfg.get("speed_hz"), int(cfg["n_blades"]), cfg.get("channel"),
                        float(cfg["scale"]))
    source = Path(str(cfg["input"]))
    if (source / ds.MANIFEST).is_file():
        frame = classify(model, prepare_dataset_rows(source, domain), cfg)
        return _finish(frame, out)
    meta_path = Path(str(cfg["meta"])) if cfg.get("meta") else None
    try:
        metadata = read_metadata(meta_path) if meta_path else {}
    except RecordingError as exc:
        raise ConfigError(f"meta: {exc}") from None
    files = expand_inputs(str(cfg["input"]), exclude=meta_path)
    listed = {f.resolve() for f in files}
    missing = [m for m in metadata.values() if m.file not in listed and not m.file.is_file()]
    frames = []
    from tqdm import tqdm

    workers = int(cfg["workers"])
    chunks = [files[i: i + int(cfg["chunk_files"])] for i in range(0, len(files), int(cfg["chunk_files"]))]

    def job(chunk: list[Path]) -> list:
        return [(f, meta_for(metadata, f), defaults, domain, meta_path is not None) for f in chunk]

    pool = cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) if workers > 1 else None
    try:
        with tqdm(total=len(files), unit="file", desc="predict", file=sys.stderr, disable=None) as bar:
            if pool is None:
                for chunk in chunks:
                    frames.append(classify(model, [prepare_file(*a) for a in job(chunk)], cfg))
                    bar.update(len(chunk))
            else:
                # the workers read chunk k + 1 while this process classifies chunk k
                pending = _submit(pool, job(chunks[0]), workers)
                for k, chunk in enumerate(chunks):
                    preps = [p for fut in pending for p in fut.result()]
                    if k + 1 < len(chunks):
                        pending = _submit(pool, job(chunks[k + 1]), workers)
                    frames.append(classify(model, preps, cfg))
                    bar.update(len(chunk))
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    for m in missing:
        frames.append(pd.DataFrame([{"file": str(m.file), "status": "error",
                                     "error": "listed in the metadata CSV but the file does not exist",
                                     "n_windows": 0, "out_of_domain": ""}], columns=COLUMNS))
    return _finish(pd.concat(frames, ignore_index=True), out)


def _prepare_many(args: list[tuple]) -> list[Prepared]:
    return [prepare_file(*a) for a in args]


def _submit(pool: cf.ProcessPoolExecutor, args: list[tuple], workers: int) -> list[cf.Future]:
    """One task per slice of ``args``, a few slices per worker (in order)."""
    step = max(1, -(-len(args) // (4 * workers)))
    return [pool.submit(_prepare_many, args[i: i + step]) for i in range(0, len(args), step)]


def _finish(frame: pd.DataFrame, out: Path) -> int:
    _write_table(frame, out)
    ok = frame["status"] == "ok"
    counts = frame.loc[ok, "label"].value_counts()
    per_class = ", ".join(f"{c} {int(counts.get(c, 0))}" for c in CLASSES)
    flagged = int((frame.loc[ok, "out_of_domain"].fillna("") != "").sum())
    print(f"{out}: {int(ok.sum())} files ok, {int((~ok).sum())} failed, {flagged} out of the training domain; "
          f"{per_class}")
    for _, r in frame.loc[~ok].head(20).iterrows():
        print(f"  error: {r['file']}: {r['error']}", file=sys.stderr)
    code = 0 if ok.all() else EXIT_SOME_FAILED
    if code:
        raise SystemExit(code)
    return code
