"""The dataset generation job behind ``rubdx generate`` (docs/contract.md layout, ``rubdx.dataset``).

The dataset is cut into parts of ``records_per_part`` records; a part is the unit of storage and of
resumption. The unit of parallel work is a chunk of ``batch_size`` records of a part (finer than a
part, so that the workers' loads even out although the redraws fall unevenly): a worker simulates
the chunk's records (redrawing those whose outcome misses their class) and returns them; the main
process writes a part's signals and records atomically once all its chunks are back, then
``manifest.json``. A killed job restarted with the
same command skips the complete parts and ends with the same bytes as an uninterrupted run.
A part's records are simulated in lock-step batches of ``batch_size`` (an execution setting, like
``workers``: a record's bytes depend neither on it nor on the records it is batched with). A local
pool of ``workers > 1`` is forked (where the platform can) after this process has loaded the
simulator's kernels, so its start-up is paid once, not once per worker.

A draw is redrawn (next attempt) when its outcome misses its class, when the simulation ran away,
when the bearing unloaded completely at some instant (a rattling ring is a simulator defect, never
an ``unbalance`` record: docs/contract.md, Classes), or when a blade penetrated the block deeper than
``interference_cap_m``; with ``rub_visibility_min`` > 0 (default 0: off), also a rub record whose
rub no sensor could record (``datagen.visibility``: a twin without contact is simulated).

A dataset takes each record's shaft speed from the top-level ``speed_hz`` and its blade count from
``n_blades``; the rig preset's own ``speed_hz`` and ``n_blades`` (its operating point for a single
simulation, ``rig_params``) and the rig values drawn per record (``randomize``, ``classes``, the tip
errors) do not apply, so ``manifest.json`` does not record them (``unapplied_rig_keys``) and
``rubdx generate`` refuses a command line that sets one.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

import rubdx
from rubdx.datagen.draw import DrawSpec, Range, RecordDraw, draw_outcome, draw_record
from rubdx.datagen.executor import JobExecutor
from rubdx.datagen.simulate import (DEFAULT_BATCH_SIZE, MAX_TRANSIENT_S, TRANSIENT_TIME_CONSTANTS, dataset_simulate_kwargs,
                                    integration_factor, simulate_rig)
from rubdx.datagen.sensor import AA_PASSBAND
from rubdx.datagen.visibility import BAND_LOW_HZ, rub_visibility
from rubdx import dataset as ds
from rubdx.atomic import save_json_atomic, save_npy_atomic, save_parquet_atomic
from rubdx.classes import CLASS_ID, CLASSES
from rubdx.errors import ConfigError

# do not change the dataset's bytes
EXECUTION_KEYS = ("out", "workers", "executor", "dask_address", "batch_size")
# rig keys a dataset sets otherwise -> where (every key of `randomize` as well: unapplied_rig_keys)
RIG_SET_ELSEWHERE = {
    "speed_hz": "every record's speed is drawn from the top-level speed_hz (one value or [low, high])",
    "n_blades": "every record has the top-level n_blades",
    "unbalance_grade_mm_s": "it is drawn per class from classes.CLASS.unbalance_grade_mm_s",
    "blade_clearance_m": "it is drawn per class from classes.CLASS.clearance_scale (times the predicted tip excursion)",
    "tip_errors_m": "they are drawn per record with std tip_error_std_m",
    "tip_seed": "the tip errors are drawn from the record's own stream (seed, index, attempt)",
}


def unapplied_rig_keys(cfg: dict) -> dict[str, str]:
    """``rig`` keys that do not apply to the dataset of ``cfg`` -> what sets them instead."""
    drawn = {k: f"it is drawn per record from randomize.{k}" for k in cfg.get("randomize") or {}}
    return {**RIG_SET_ELSEWHERE, **drawn}


@dataclass(frozen=True)
class GenerateSpec:
    """A validated generation job."""

    out: Path
    seed: int
    n_per_class: int
    workers: int
    executor: str
    dask_address: str | None
    records_per_part: int
    max_attempts: int
    fs_hz: float
    duration_s: float
    transient_s: float
    oversample: int
    draw: DrawSpec
    config: dict  # the resolved config that defines the dataset's content
    transient_time_constants: float = TRANSIENT_TIME_CONSTANTS
    max_transient_s: float = MAX_TRANSIENT_S
    batch_size: int = DEFAULT_BATCH_SIZE  # records per lock-step batch of the simulator (bytes do not depend on it)
    rub_visibility_min: float = 0.0  # least rub / background power in the casing band (datagen.visibility); 0: off

    @property
    def n_records(self) -> int:
        return self.n_per_class * len(CLASSES)

    @property
    def n_parts(self) -> int:
        return -(-self.n_records // self.records_per_part)

    @property
    def n_samples(self) -> int:
        return int(round(self.duration_s * self.fs_hz))

    def simulate_kwargs(self) -> dict:
        """The ``simulate_rig`` arguments of every record of the job, but its parameters and noise:
        those its dataset's manifest gives (``dataset_simulate_kwargs``) and the job's execution."""
        return {**dataset_simulate_kwargs(self.config, self.fs_hz, self.duration_s), "raise_on_divergence": False,
                "batch_size": self.batch_size}

    def part_indices(self, part: int) -> range:
        start = part * self.records_per_part
        return range(start, min(start + self.records_per_part, self.n_records))

    @staticmethod
    def from_config(cfg: dict) -> "GenerateSpec":
        """Validate every key before anything runs; errors name the key."""
        cfg = dict(cfg)
        if cfg.get("out") in (None, "", "???"):
            raise ConfigError("out: give the output directory, e.g. out=data/smoke")

        def whole(key: str, low: int, default=None) -> int:
            v = cfg.get(key, default)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ConfigError(f"{key}: must be a whole number >= {low}, got {v!r}")
            return int(v)

        def number(key: str, low: float, what: str, default=None, strict: bool = False) -> float:
            v = cfg.get(key, default)
            if (isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v)
                    or not (v > low if strict else v >= low)):
                raise ConfigError(f"{key}: must be a finite number {what}, got {v!r}")
            return float(v)

        seed, n_per_class, workers = whole("seed", 0), whole("n_per_class", 1), whole("workers", 1)
        records_per_part, max_attempts = whole("records_per_part", 1), whole("max_attempts", 1)
        fs_hz, duration_s = number("fs_hz", 0, "> 0", strict=True), number("duration_s", 0, "> 0", strict=True)
        oversample = integration_factor(fs_hz, whole("oversample", 1), number("integration_rate_hz", 0, ">= 0", 0.0))
        transient = number("transient_s", 0, ">= 0")
        n_tau = number("transient_time_constants", 0, ">= 0", TRANSIENT_TIME_CONSTANTS)
        max_tr = number("max_transient_s", transient, ">= transient_s", MAX_TRANSIENT_S)
        executor = cfg.get("executor")
        if executor not in ("local", "dask"):
            raise ConfigError(f"executor: local or dask, got {executor!r}")
        if cfg.get("dask_address") and executor != "dask":
            raise ConfigError("dask_address: only used with executor=dask")
        if duration_s * fs_hz < 64:
            raise ConfigError(f"duration_s: {duration_s} s at {fs_hz} Hz is under 64 samples")
        rig = dict(cfg.get("rig") or {})
        if rig.get("speed_hz") is None:  # a rig without an operating point: any valid one checks it
            rig["speed_hz"] = Range.parse("speed_hz", cfg.get("speed_hz")).low
        draw = DrawSpec.from_config(rig, cfg.get("speed_hz"), cfg.get("n_blades"), cfg.get("randomize") or {},
                                    cfg.get("classes") or {}, cfg.get("interference_cap_m", 1.0e-4))
        visibility_min = number("rub_visibility_min", 0, ">= 0", 0.0)
        if visibility_min > 0 and AA_PASSBAND * fs_hz <= BAND_LOW_HZ:
            raise ConfigError(f"rub_visibility_min: the casing band starts at {BAND_LOW_HZ:g} Hz, above 0.45 fs "
                              f"at fs_hz={fs_hz:g}")
        # off, the key is left out of the dataset's config: the datasets made before it keep their hash
        content = {k: v for k, v in cfg.items() if k not in EXECUTION_KEYS and k != "hydra"
                   and not (k == "rub_visibility_min" and visibility_min == 0)}
        content["rig"] = {k: v for k, v in (cfg.get("rig") or {}).items() if k not in unapplied_rig_keys(cfg)}
        return GenerateSpec(Path(cfg["out"]), seed, n_per_class, workers, executor, cfg.get("dask_address"),
                            records_per_part, max_attempts, fs_hz, duration_s, transient, oversample, draw,
                            content, n_tau, max_tr, whole("batch_size", 1, DEFAULT_BATCH_SIZE),
                            visibility_min)


def _record_row(d: RecordDraw, spec: GenerateSpec, part: int, row: int, label: str,
                contact: np.ndarray, fraction: float, peak: float, extra: dict) -> dict:
    p = d.params
    out = {
        "record_id": f"s{spec.seed}-r{d.index:07d}",
        "part": part,
        "row": row,
        "label": label,
        "label_id": CLASS_ID[label],
        "fs_hz": spec.fs_hz,
        "duration_s": spec.duration_s,
        "contact_fraction": fraction,
        "n_contact_passes": int(contact.sum()),
        "n_passes": int(contact.size),
        "peak_contact_force_n": peak,
        "seed": spec.seed,
        "record_index": d.index,
        "draw_attempts": d.attempt + 1,
        "clearance_scale": d.clearance_scale,
        "tip_error_std_m": d.tip_error_std_m,
        "eccentricity_m": p.eccentricity_m,
        "noise_seed": d.noise_seed,
    }
    out.update(extra)
    out.update(p.as_columns())
    return out


def simulate_records(spec: GenerateSpec, part: int, indices: list[int]) -> tuple[np.ndarray, list[dict], int]:
    """Signals (len(indices), n_samples) float32 and record rows of records ``indices`` of ``part``
    (a task: all or a chunk of a part; a record's outcome does not depend on which), and the number
    of redraws made."""
    first = spec.part_indices(part).start
    accepted: dict[int, tuple] = {}
    attempts = {i: 0 for i in indices}
    redraws = 0
    while len(accepted) < len(indices):
        pending = [i for i in indices if i not in accepted]
        draws = [draw_record(spec.draw, spec.seed, i, attempts[i]) for i in pending]
        for d in [d for d in draws if not d.feasible]:  # redrawn without simulating
            _count_miss(spec, d, attempts, "its capped clearance cannot give the class", 0.0)
            redraws += 1
        draws = [d for d in draws if d.feasible]
        if not draws:
            continue
        kwargs = spec.simulate_kwargs()
        res = simulate_rig([d.params for d in draws], rngs=[np.random.default_rng(d.noise_seed) for d in draws],
                           **kwargs)
        labels = [draw_outcome(d, res, j, spec.draw.interference_cap_m) for j, d in enumerate(draws)]
        visibility = rub_visibility(draws, labels, res, kwargs) if spec.rub_visibility_min > 0 else {}
        for j, d in enumerate(draws):
            label = labels[j]
            if j in visibility and not visibility[j] >= spec.rub_visibility_min:  # a diverged twin (NaN) too
                label = (f"a rub {visibility[j]:.3g} of the background's power in the casing band, under "
                         "rub_visibility_min")
            if label == d.target:
                extra = {
                    "n_revolutions": int(res.n_revolutions[j]),
                    "blades_in_contact": int(res.blades_in_contact[j]),
                    "max_interference_m": float(res.max_interference_m[j]),
                    "rub_work_j_per_rev": float(res.rub_work_j_per_rev[j]),
                    "bearing_min_loaded_balls": int(res.min_loaded_balls[j]),
                    "transient_s": float(res.transient_s[j]),
                }
                if spec.rub_visibility_min > 0:
                    extra["rub_band_ratio"] = visibility.get(j, float("nan"))
                accepted[d.index] = (d, res.acceleration_m_s2[j], res.contact_passes[j],
                                     float(res.contact_fraction[j]), float(res.peak_contact_force_n[j]), extra)
                continue
            _count_miss(spec, d, attempts, label, float(res.contact_fraction[j]))
            redraws += 1
    signals = np.empty((len(indices), spec.n_samples), dtype=np.float32)
    rows = []
    for k, i in enumerate(indices):
        d, sig, contact, fraction, peak, extra = accepted[i]
        signals[k] = sig
        rows.append(_record_row(d, spec, part, i - first, d.target, contact, fraction, peak, extra))
    return signals, rows, redraws


def simulate_part(spec: GenerateSpec, part: int) -> tuple[np.ndarray, pd.DataFrame, int]:
    """Signals (rows, n_samples) float32 and records of one part; the number of redraws made."""
    signals, rows, redraws = simulate_records(spec, part, list(spec.part_indices(part)))
    return signals, pd.DataFrame(rows), redraws


def part_tasks(spec: GenerateSpec, part: int) -> list[tuple[int, int, int]]:
    """The units of parallel work of a part: (part, first, stop) chunks of ``batch_size`` records
    (finer than parts, so that the workers' loads even out although redraws fall unevenly)."""
    r = spec.part_indices(part)
    return [(part, a, min(a + spec.batch_size, r.stop)) for a in range(r.start, r.stop, spec.batch_size)]


def simulate_task(spec: GenerateSpec, task: tuple[int, int, int]) -> tuple[tuple, np.ndarray, list[dict], int]:
    """Run one ``part_tasks`` task (in a worker): the task, its signals, record rows and redraws."""
    part, first, stop = task
    return (task, *simulate_records(spec, part, list(range(first, stop))))


def _count_miss(spec: GenerateSpec, d: RecordDraw, attempts: dict, outcome, fraction: float) -> None:
    attempts[d.index] += 1
    if attempts[d.index] >= spec.max_attempts:
        raise RuntimeError(
            f"record {d.index}: {spec.max_attempts} draws for class {d.target!r} all missed it "
            f"(last outcome {outcome!r}, contact fraction {fraction:.3f}); widen "
            f"classes.{d.target}.clearance_scale")


def write_part(spec: GenerateSpec, part: int) -> dict:
    """Simulate and atomically write one part; return its manifest entry."""
    return save_part(spec, part, *simulate_part(spec, part))


def save_part(spec: GenerateSpec, part: int, signals: np.ndarray, records: pd.DataFrame, redraws: int) -> dict:
    """Atomically write one part's signals and records; return its manifest entry."""
    sig_path = ds.signals_path(spec.out, part)
    rec_path = ds.part_records_path(spec.out, part)
    save_npy_atomic(sig_path, signals)
    save_parquet_atomic(rec_path, records)
    return {
        "part": part,
        "records": len(records),
        "redraws": redraws,
        "class_counts": {c: int((records["label"] == c).sum()) for c in CLASSES},
        "signals_sha256": ds.file_sha256(sig_path),
        "records_sha256": ds.file_sha256(rec_path),
    }


def _new_manifest(spec: GenerateSpec) -> dict:
    return {
        "format_version": ds.FORMAT_VERSION,
        "rubdx_version": rubdx.__version__,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "config": spec.config,
        "config_sha256": ds.config_hash(spec.config),
        "seed": spec.seed,
        "n_per_class": spec.n_per_class,
        "n_records": spec.n_records,
        "fs_hz": spec.fs_hz,
        "n_samples": spec.n_samples,
        "duration_s": spec.duration_s,
        "classes": list(CLASSES),
        "class_counts": {c: 0 for c in CLASSES},
        "records_per_part": spec.records_per_part,
        "n_parts": spec.n_parts,
        "parts": {},
        "complete": False,
    }


def open_output(spec: GenerateSpec) -> dict:
    """The manifest to continue from: new, or the existing one when its config is the same;
    ``ConfigError`` for an ``out`` of another config. Writes nothing (``rubdx adapt`` checks first)."""
    out = spec.out
    if out.exists() and not out.is_dir():
        raise ConfigError(f"out: {out} exists and is not a directory")
    if (out / ds.MANIFEST).is_file():
        manifest = ds.read_manifest(out)
        if manifest.get("config_sha256") != ds.config_hash(spec.config):
            keys = ds.config_differences(manifest.get("config", {}), spec.config)
            raise ConfigError(f"out: {out} holds a dataset made with another config (differs in "
                              f"{', '.join(keys) or 'its hash'}); choose a new out= or delete it")
        return manifest
    if out.is_dir() and any(out.iterdir()):
        raise ConfigError(f"out: {out} is not empty and holds no {ds.MANIFEST}; refusing to write into it")
    return _new_manifest(spec)


def _warm_up(spec: GenerateSpec) -> None:
    """Load (or compile) the simulator's kernels in this process: a few steps of the job's first
    record (nothing is written; the result is discarded)."""
    d = draw_record(spec.draw, spec.seed, 0, 0)
    simulate_rig([d.params], fs_hz=spec.fs_hz, duration_s=64 / spec.fs_hz, transient_s=0.0,
                 oversample=spec.oversample, raise_on_divergence=False, transient_time_constants=0.0,
                 batch_size=spec.batch_size)


def _finish(spec: GenerateSpec, manifest: dict) -> None:
    frames = [pd.read_parquet(ds.part_records_path(spec.out, k)) for k in range(spec.n_parts)]
    records = pd.concat(frames, ignore_index=True)
    if records["record_id"].duplicated().any():
        raise RuntimeError(f"{spec.out}: duplicate record_id across parts")
    save_parquet_atomic(spec.out / ds.RECORDS, records)
    manifest["class_counts"] = {c: int((records["label"] == c).sum()) for c in CLASSES}
    manifest["records_sha256"] = ds.file_sha256(spec.out / ds.RECORDS)
    manifest["complete"] = True
    save_json_atomic(spec.out / ds.MANIFEST, manifest)


def run_generation(spec: GenerateSpec, log: Callable[[str], None] = print) -> Path:
    """Run (or finish) the generation job ``spec``; return the DATASET path."""
    manifest = open_output(spec)
    spec.out.mkdir(parents=True, exist_ok=True)
    ds.remove_stale_temporaries(spec.out)
    if manifest.get("complete") and (spec.out / ds.RECORDS).is_file():
        log(f"{spec.out}: dataset already complete ({spec.n_records} records); nothing to do")
        return spec.out
    todo = [k for k in range(spec.n_parts) if not ds.part_is_complete(spec.out, manifest["parts"].get(ds.part_name(k)))]
    done = spec.n_parts - len(todo)
    if done:
        log(f"{spec.out}: resuming, {done} of {spec.n_parts} parts already complete")
    save_json_atomic(spec.out / ds.MANIFEST, manifest)
    from tqdm import tqdm

    started = time.perf_counter()
    n_todo = sum(len(spec.part_indices(k)) for k in todo)
    tasks = [t for k in todo for t in part_tasks(spec, k)]
    waiting = {k: len(part_tasks(spec, k)) for k in todo}
    pieces: dict[int, list] = {k: [] for k in todo}
    with JobExecutor(spec.executor, spec.workers, spec.dask_address, lambda: _warm_up(spec)) as ex, tqdm(total=n_todo, unit="rec", desc="generate", file=sys.stderr,
                                     disable=None) as bar:
        for (part, first, _), signals, rows, redraws in ex.map_unordered(spec, simulate_task, tasks):
            pieces[part].append((first, signals, rows, redraws))
            bar.update(len(rows))
            waiting[part] -= 1
            if waiting[part]:
                continue
            done_pieces = sorted(pieces.pop(part), key=lambda piece: piece[0])
            entry = save_part(spec, part, np.concatenate([piece[1] for piece in done_pieces]),
                              pd.DataFrame([row for piece in done_pieces for row in piece[2]]),
                              sum(piece[3] for piece in done_pieces))
            manifest["parts"][ds.part_name(part)] = entry
            save_json_atomic(spec.out / ds.MANIFEST, manifest)
    _finish(spec, manifest)
    elapsed = time.perf_counter() - started
    log(f"{spec.out}: {spec.n_records} records ({n_todo} simulated in {elapsed:.1f} s), "
        f"classes {manifest['class_counts']}")
    return spec.out
