"""Classifying recordings with a trained model: the library behind ``rubdx predict``.

A recording is read, scaled to m/s^2, resampled to the model's rate and cut into windows of the
model's record length (``prepare_file``); ``classify`` turns prepared recordings into rows of the
predictions table (docs/contract.md, "Command line"). A record longer than one window gives one
probability vector per window; the recording's probabilities are the normalised mean of the
windows' log-probabilities (a product of experts: every window must agree for a confident label),
except where a run of rub windows would be outvoted by confident healthy ones: a recording that
rubs in part is read from its rubbing windows (``pooling.read_windows``). A recording whose windows
do not all read its label says so (``window_labels``, ``windows_disagree``), and the timeline
(``windows=true``) shows where. A given speed is checked against the signal's own estimate
(``row_flags.check_given_speed``): a wrong speed moves every order line and silently changes the label.
The command (``rubdx.commands.predict``) streams files through a process pool and writes the table.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.signal import resample_poly

from rubdx import dataset as ds
from rubdx.classes import CLASSES, RUB_CLASSES
from rubdx.errors import ConfigError, RecordingError
from rubdx.features.speed import record_speed_confidence
from rubdx.models.domain import TrainingDomain
from rubdx.models.batch_read import read_isolating_failures
from rubdx.models.loading import LoadedModel
from rubdx.models.pooling import pool_proba, read_windows
from rubdx.models.prepared import Prepared
from rubdx.models.row_flags import (check_given_speed, clip_flags, clipping, estimate_speed, speed_flags,
                                    unit_flags, unit_text, unread_unit)
from rubdx.models.severity import RUB_IDS, consistent_rub_work, consistent_severity
from rubdx.models.signatures import contact_flags, evidence
from rubdx.recordings import DEFAULT_N_BLADES, RecordingMeta, read_meta_recording

WINDOW_COLUMNS = ["file", "record_id", "window", "start_s", "label", *[f"p_{c}" for c in CLASSES],
                  "est_contact_fraction", "est_blades_in_contact", "est_rub_work_j_per_rev"]
MIN_REVOLUTIONS = 8  # docs/contract.md: a recording shorter than the training records needs 8 revolutions
COLUMNS = ["file", "status", "error", "label", *[f"p_{c}" for c in CLASSES], "speed_hz", "speed_source",
           "speed_confidence", "n_windows", "window_labels", "windows_disagree", "out_of_domain", "ood_reasons",
           "est_contact_fraction", "est_blades_in_contact", "est_rub_work_j_per_rev", "evidence", "fs_hz", "scaling",
           "record_id"]
ENSEMBLE_COLUMNS = ["member_labels", "models_disagree"]  # an ensemble's rows also say what each model read
MAX_RESAMPLE_DENOMINATOR = 1000  # rational approximation of the rate ratio for resample_poly


@dataclass(frozen=True)
class Defaults:
    """Per-file settings from the command line: every setting of a file without a metadata row,
    and the cells a row leaves empty (``resolve_meta``)."""

    fs_hz: float | None
    speed_hz: float | None
    n_blades: int
    channel: str | None
    scale: float | None  # None: not given, the raw values read as m/s^2 (a column naming another unit is flagged)
    check_speed: bool = True  # a given speed checked against the signal's own (check_given_speed)

    @classmethod
    def from_config(cls, cfg: dict) -> "Defaults":
        """The command line's ``fs_hz``, ``speed_hz`` (numbers > 0 or null), ``n_blades`` (a whole
        number >= 1; null: DEFAULT_N_BLADES), ``channel``, ``scale`` (finite, non-zero; null: not given, read as 1) and
        ``speed_check``, checked as a
        metadata CSV's cells are (``rubdx.recordings``): a bad value is refused before any work."""
        def positive_or_none(key: str) -> float | None:
            v = cfg.get(key)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)
                                  or v <= 0):
                raise ConfigError(f"{key}: must be a number > 0 or null, got {v!r}")
            return None if v is None else float(v)

        blades, scale = cfg.get("n_blades"), cfg.get("scale")
        blades = DEFAULT_N_BLADES if blades is None else blades  # as a metadata CSV's empty cell
        if (isinstance(blades, bool) or not isinstance(blades, (int, float)) or not math.isfinite(blades)
                or blades != int(blades) or blades < 1):
            raise ConfigError(f"n_blades: must be a whole number >= 1, got {blades!r}")
        if scale is not None and (isinstance(scale, bool) or not isinstance(scale, (int, float))
                                  or not math.isfinite(scale) or scale == 0):
            raise ConfigError(f"scale: must be a finite, non-zero number or null, got {scale!r}")
        channel = cfg.get("channel")
        return cls(positive_or_none("fs_hz"), positive_or_none("speed_hz"), int(blades),
                   None if channel is None else str(channel), None if scale is None else float(scale),
                   bool(cfg.get("speed_check", True)))


def resolve_meta(path: Path, meta: RecordingMeta | None, defaults: Defaults) -> RecordingMeta:
    """How to read ``path``: its metadata row when it has one, the command-line ``defaults``
    filling every cell it leaves empty (speed_hz, n_blades, channel, scale; fs_hz only where the
    file carries no rate: ``RecordingMeta.fs_default``), else the
    ``defaults``; read it with ``rubdx.recordings.read_meta_recording``. ``rubdx predict``,
    ``rubdx report`` and ``rubdx adapt`` share it."""
    if meta is None:
        meta = RecordingMeta(file=Path(path))

    def filled(cell, given):
        return given if cell is None else cell

    return replace(meta, file=Path(path), fs_default=defaults.fs_hz,  # a file's own rate before the command line's
                   speed_hz=filled(meta.speed_hz, defaults.speed_hz), n_blades=filled(meta.n_blades, defaults.n_blades),
                   channel=filled(meta.channel, defaults.channel), scale=filled(meta.scale, defaults.scale))


@dataclass(frozen=True)
class DomainMargins:
    """How far outside the training domain a recording may lie before it is flagged: ``speed``
    as a share of the trained speed range, ``level_decades`` in decades of RMS (conf/apply/predict.yaml)."""

    speed: float
    level_decades: float


def _resample(x: np.ndarray, fs_in: float, fs_out: float) -> np.ndarray:
    """Polyphase, anti-aliased resampling from fs_in to fs_out (Hz)."""
    if abs(fs_in - fs_out) <= 1e-9 * fs_out:
        return x
    ratio = Fraction(fs_out / fs_in).limit_denominator(MAX_RESAMPLE_DENOMINATOR)
    return resample_poly(x, ratio.numerator, ratio.denominator)


TAIL_SHARE = 0.5  # a tail of at least half a window is read by one more window (below)


def _windows(x: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``x`` cut into windows of ``n`` samples (float32), and each one's first sample. A tail of at
    least TAIL_SHARE of a window after the last whole one is read too, by one more window ending
    where ``x`` ends: a rub in a recording's last part-second is not lost, and the window it shares
    with the one before is at most half its own (a misread there does not make a run of two rub
    windows, ``pooling.read_windows``, of one window's samples). A shorter tail is not read."""
    k = x.size // n
    starts = np.arange(k) * n
    if x.size - k * n >= TAIL_SHARE * n:
        starts = np.append(starts, x.size - n)
    out = np.empty((starts.size, n), np.float32)
    for i, s in enumerate(starts):
        out[i] = x[s: s + n]
    return out, starts


def fit_to_model(prep: Prepared, samples: np.ndarray, fs_hz: float, domain: TrainingDomain) -> Prepared:
    """Resample ``samples`` (m/s^2 at ``fs_hz``) to the model's rate into ``prep.windows``: cut into
    the model's record length when longer (a tail after the last whole window read by one more,
    ending with the recording: ``_windows``), else kept whole as one shorter window (features do not
    depend on the record length beyond their resolution); ``prep.error`` when it is too short for
    the model at all (``domain.min_samples``). ``check_revolutions`` applies the 8-revolution rule
    once the speed is known."""
    prep.fs_hz = fs_hz
    x = _resample(samples, fs_hz, domain.fs_hz)
    n = domain.n_samples
    if x.size >= n:
        prep.windows, prep.window_starts = _windows(x, n)
    elif x.size >= domain.min_samples:
        prep.windows = np.ascontiguousarray(x[None, :], dtype=np.float32)
    else:
        prep.error = (f"{samples.size} samples ({samples.size / fs_hz:.3g} s) is shorter than the "
                      f"{domain.min_samples / domain.fs_hz:.3g} s the model needs")
        prep.windows = None
    return prep


def check_revolutions(prep: Prepared, domain: TrainingDomain) -> str:
    """Why ``prep`` is too short to classify (fewer than MIN_REVOLUTIONS shaft revolutions in a
    recording shorter than the model's records, docs/contract.md), or ''."""
    if prep.windows is None or prep.speed_hz is None or prep.windows.shape[1] >= domain.n_samples:
        return ""
    revs = prep.windows.shape[1] / domain.fs_hz * prep.speed_hz
    if revs < MIN_REVOLUTIONS:
        return (f"{prep.windows.shape[1] / domain.fs_hz:.3g} s holds {revs:.1f} shaft revolutions at "
                f"{prep.speed_hz:.3g} Hz; a recording shorter than the model's records needs {MIN_REVOLUTIONS}")
    return ""


def too_short_for_any_speed(prep: Prepared, domain: TrainingDomain) -> str:
    """Why ``prep`` (no speed given) could not be classified at any speed the model searches for
    (fewer than MIN_REVOLUTIONS at the top of ``domain.speed_search_hz()`` in a recording shorter
    than the model's records), or '': the cause to name where no speed could be estimated."""
    top = domain.speed_search_hz()[1]
    if prep.windows is None or prep.windows.shape[1] >= domain.n_samples:
        return ""
    seconds = prep.windows.shape[1] / domain.fs_hz
    if seconds * top >= MIN_REVOLUTIONS:
        return ""
    return (f"{seconds:.3g} s is too short: it holds {seconds * top:.1f} shaft revolutions at {top:.3g} Hz, the "
            f"fastest speed searched for, and a recording shorter than the model's records needs {MIN_REVOLUTIONS}")


def prepare_file(path: Path, meta: RecordingMeta | None, defaults: Defaults, domain: TrainingDomain,
                 meta_given: bool) -> Prepared:
    """Read one file and bring it to what the model was trained on (runs in a worker)."""
    how = resolve_meta(path, meta, defaults)
    prep = Prepared(file=str(path), n_blades=how.n_blades)
    try:
        rec = read_meta_recording(how)  # a file that cannot be read says why before what its row lacks
        prep.scaling = rec.scaling
        prep.stated_unit = unread_unit(rec, how)
        prep.clipped = clipping(rec.samples)
        if rec.fs_hz is None and meta is None and meta_given:
            raise RecordingError(path, "no row in the metadata CSV (its file cells resolve against the CSV's own "
                                        "folder), and its format carries no sampling rate: add its row to the CSV, "
                                        "or give fs_hz=")
        if rec.fs_hz is None:
            raise RecordingError(path, "no sampling rate: give fs_hz in the metadata CSV or fs_hz="
                                 + (f" ({rec.fs_note})" if rec.fs_note else ""))
        speed = how.speed_hz
        fit_to_model(prep, rec.samples, rec.fs_hz, domain)
        if prep.error:
            raise RecordingError(path, prep.error)
        if speed is not None:
            prep.speed_hz, prep.speed_source = float(speed), "given"
            if defaults.check_speed:
                check_given_speed(prep, domain)
        elif not estimate_speed(prep, domain):
            raise RecordingError(path, too_short_for_any_speed(prep, domain)
                                 or "no shaft speed given and none could be estimated from the signal")
        short = check_revolutions(prep, domain)
        if short:
            raise RecordingError(path, short)
    except RecordingError as exc:
        prep.error = exc.reason
        prep.windows = None
    except Exception as exc:  # a reader library failing in a way no check foresaw: still one row
        prep.error = f"{type(exc).__name__}: {exc}"
        prep.windows = None
    return prep


def prepare_dataset_rows(root: Path, domain: TrainingDomain, speed: str = "given") -> list[Prepared]:
    """The records of a DATASET brought to the model, with their ``speed="given"`` speed, or with
    the speed estimated from the signal as for a recording without one (``speed="estimated"``)."""
    if speed not in ("given", "estimated"):
        raise ValueError(f"speed: 'given' or 'estimated', got {speed!r}")
    data = ds.Dataset(root)
    out = []
    for _, r in data.records.iterrows():
        sig = data.part(int(r["part"]))[int(r["row"])].astype(np.float64)
        # the record's own drawn speed (docs/contract.md): given, and not checked against the signal
        p = Prepared(file=r["record_id"], record_id=r["record_id"], fs_hz=float(r["fs_hz"]),
                     speed_hz=float(r["speed_hz"]), speed_source="given", n_blades=int(r["n_blades"]),
                     scaling="none")
        fit_to_model(p, sig, p.fs_hz, domain)
        if speed == "estimated" and p.windows is not None and not estimate_speed(p, domain):
            p.error, p.windows = "no shaft speed could be estimated from the signal", None
        short = check_revolutions(p, domain)
        if short:
            p.error, p.windows = short, None
        out.append(p)
    return out


def _bounded(label_id: int, raw: np.ndarray, n_blades: int) -> tuple[float, float, float]:
    """(contact fraction, blades in contact, rub work in J per revolution) from the raw severity
    ``raw`` (3,), bounded by the label (``severity.consistent_severity``, ``consistent_rub_work``)."""
    fraction, blades = consistent_severity(label_id, raw[0], raw[1], n_blades)
    return fraction, blades, consistent_rub_work(label_id, raw[2])


def _window_rows(p: Prepared, proba: np.ndarray, severity: np.ndarray | None, domain: TrainingDomain) -> list[dict]:
    """One timeline row per window of ``p`` (start time in s of the recording at the model's rate)."""
    rows = []
    for w, pr in enumerate(proba):
        label_id = int(np.argmax(pr))
        fraction, blades, work = (np.nan,) * 3 if severity is None else _bounded(label_id, severity[w], p.n_blades)
        rows.append({"file": p.file, "record_id": p.record_id, "window": w,
                     "start_s": p.window_start_s(w, domain.fs_hz), "label": CLASSES[label_id],
                     **{f"p_{c}": float(v) for c, v in zip(CLASSES, pr)},
                     "est_contact_fraction": fraction, "est_blades_in_contact": blades, "est_rub_work_j_per_rev": work})
    return rows


def classify(model: LoadedModel, preps: list[Prepared], margins: DomainMargins,
             timeline: list | None = None) -> pd.DataFrame:
    """Rows of the predictions table for ``preps`` (in their order): label and probabilities (the
    normalised mean of the windows' log-probabilities, over the windows ``pooling.read_windows``
    picks: all, or a rub's own), the domain flags, the severity estimates
    (mean over the windows, the count read from that mean fraction by the model's count rule where
    it has one; bounded by the label: ``severity.consistent_severity``) and the
    evidence (median features over the windows: ``signatures.evidence``). With a ``timeline`` list,
    one row per window is appended to it as well (``WINDOW_COLUMNS``: start time, label,
    probabilities, severity), so a long recording shows a rub's onset and growth."""
    domain = model.domain
    ok = [p for p in preps if p.windows is not None]
    per_file: dict[int, tuple] = {}
    members = getattr(model, "predict_members", None)  # an ensemble (rubdx.models.ensemble)
    rule = getattr(model, "count_rule", None)
    per_member: dict[int, list[str]] = {}
    if ok:
        ok, (proba, features, severity, member_proba) = read_isolating_failures(model, ok)
    if ok:
        start = 0
        for p in ok:
            k = len(p.windows)
            p.read_at = read_windows(proba[start: start + k], RUB_IDS)  # all, or a rub's own windows
            at = start + p.read_at
            feats = None if features is None else features.iloc[at].median().to_dict()
            sev = None if severity is None else severity[at].mean(axis=0)
            if sev is not None and rule is not None and len(at) > 1:  # the count of the recording's fraction,
                sev[1] = rule.count(sev[:1], p.n_blades)[0]                 # not a mean of counts (one window: its own)
            per_file[id(p)] = (_record_proba(proba[at]), feats, sev,
                               [CLASSES[i] for i in np.argmax(proba[start: start + k], axis=1)])
            if members is not None:
                per_member[id(p)] = [CLASSES[int(np.argmax(_record_proba(mk[read_windows(mk, RUB_IDS)])))]
                                     for mk in (m[start: start + k] for m in member_proba)]  # each as read alone
            if timeline is not None:
                timeline.extend(_window_rows(p, proba[start: start + k], None if severity is None
                                             else severity[start: start + k], domain))
            start += k
    rows = []
    for p in preps:
        if p.speed_source == "estimated" and p.windows is not None and np.isnan(p.speed_confidence):
            # a caller that estimated the speed itself (rubdx report): cross-check it here
            p.speed_confidence = record_speed_confidence(p.windows, domain.fs_hz, domain.speed_search_hz(), p.speed_hz)
        row = {"file": p.file, "record_id": p.record_id, "speed_hz": p.speed_hz, "speed_source": p.speed_source,
               "speed_confidence": p.speed_confidence, "fs_hz": p.fs_hz, "scaling": p.scaling,
               "n_windows": 0 if p.windows is None else len(p.windows)}
        if p.windows is None:
            row.update(status="error", error=p.error, label=None, window_labels="", windows_disagree=None,
                       out_of_domain=None, ood_reasons="",
                       est_contact_fraction=np.nan, est_blades_in_contact=np.nan, est_rub_work_j_per_rev=np.nan,
                       evidence="")
            row.update({f"p_{c}": np.nan for c in CLASSES})
        else:
            pr, feats, sev, labels = per_file[id(p)]
            label_id = int(np.argmax(pr))
            split = window_labels(labels, CLASSES[label_id])
            flags = domain.flags(p.windows, p.fs_hz, p.speed_hz, p.n_blades, margins.speed, margins.level_decades,
                                 unit_hints=unit_text(p.stated_unit) is None)  # its unit flag names the scale=
            flags += speed_flags(p) + unit_flags(p) + clip_flags(p)
            if feats is not None and p.record_id is None:  # a recording: a DATASET's records are m/s^2 by the contract
                rubbing = sum(w in RUB_CLASSES for w in labels)
                flags += contact_flags(feats, p.n_blades, CLASSES[label_id], (rubbing, len(labels)))
            fraction, blades, work = (np.nan,) * 3 if sev is None else _bounded(label_id, sev, p.n_blades)
            row.update(status="ok", error="", label=CLASSES[label_id], window_labels=split,
                       windows_disagree=bool(split), out_of_domain=bool(flags),
                       ood_reasons="; ".join(flags), est_contact_fraction=fraction, est_blades_in_contact=blades,
                       est_rub_work_j_per_rev=work,
                       evidence="" if feats is None else evidence(feats, p.n_blades))
            row.update({f"p_{c}": float(v) for c, v in zip(CLASSES, pr)})
        if members is not None:
            labels = per_member.get(id(p))
            row["member_labels"] = "" if labels is None else "; ".join(
                f"{name}: {label}" for name, label in zip(model.names, labels))
            row["models_disagree"] = None if labels is None else len(set(labels)) > 1
        rows.append(row)
    return pd.DataFrame(rows, columns=COLUMNS + (ENSEMBLE_COLUMNS if members is not None else []))


def window_labels(labels: list[str], label: str) -> str:
    """'' when every window's label is ``label`` (the recording's), else the windows' labels with
    their counts in class order (``normal: 10; severe_rub: 10``)."""
    if all(w == label for w in labels):
        return ""
    return "; ".join(f"{c}: {labels.count(c)}" for c in CLASSES if c in labels)


def _record_proba(window_proba: np.ndarray) -> np.ndarray:
    """A recording's probabilities from its windows' (``pooling.pool_proba``)."""
    return pool_proba(window_proba, axis=0)
