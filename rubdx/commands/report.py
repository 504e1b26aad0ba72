"""``rubdx report``: the paper's figures for one recording, or one DATASET record, as PNGs + HTML.

``rubdx report input=PATH [record=ID] [meta=CSV] [model=URI] out=DIR`` (conf/apply/report.yaml)
writes into DIR the figures of ``rubdx.report.figures`` (``FIGURE_FILES``: waveform, spectrum,
cepstrum, spectrogram, autocorrelation, paper Figs 12-17, and ``blades.png``, the blade slots that
ring in the envelope averaged over the revolutions, ``rubdx.report.blades``; for a DATASET record also
``dynamics.png``, the record re-simulated, Figs 7-8) and ``index.html``, one self-contained page
(``rubdx.report.page``, the PNGs embedded) with the record's metadata table and the figures.

A file's fs_hz, speed, blade count, channel and scale come from its ``meta=`` CSV row or the
command line (``rubdx.models.predict.resolve_meta``, as for ``rubdx predict``); a DATASET record
carries its own. A missing speed is estimated by the one rule,
``rubdx.features.speed.estimate_record_speed``: with ``model=URI`` over the windows the model
sees, searched in its training domain's ``speed_search_hz()``, as ``rubdx predict`` does;
without a model over the whole record, in ``figures.speed_search_hz``. The page says so. With a
model the page adds its label, class probabilities and out-of-domain flags, an Evidence section
(the paper's signatures against their thresholds, ``rubdx.report.evidence``), a "What weighed
most" section (``rubdx.report.weights``: a baseline's features by occlusion; for the CNN
``weights.png``, its windows and the sectors of the revolution) and, for a
recording of several of the model's windows, ``timeline.png``: label and severity per window
(``rubdx.report.timeline``, from ``classify``'s window rows). Every file is
written under a temporary name and renamed into place (``rubdx.atomic``); docs/contract.md,
"Command line".
"""
from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rubdx import dataset as ds
from rubdx.atomic import save_bytes_atomic, save_text_atomic, unwritable
from rubdx.classes import CLASSES
from rubdx.commands.predict import EXIT_SOME_FAILED, margins
from rubdx.errors import DatasetError, RecordingError, UsageError
from rubdx.features.speed import SPEED_DISAGREEMENT, estimate_record_speed
from rubdx.models.loading import LoadedModel
from rubdx.models.predict import (Defaults, check_revolutions, classify, fit_to_model, resolve_meta,
                                  too_short_for_any_speed)
from rubdx.models.prepared import Prepared
from rubdx.models.row_flags import check_given_speed, clipping, unread_unit
from rubdx.recordings import meta_for, read_meta_recording, read_metadata
from rubdx.models.signatures import signatures
from rubdx.report.blades import BladeSlots, blade_slots, plot_blade_slots
from rubdx.report.evidence import evidence_html, recording_features
from rubdx.report.figures import (FigureSettings, figure_png, plot_autocorrelation, plot_cepstrum,
                                  plot_dynamics, plot_spectrogram, plot_spectrum, plot_waveform)
from rubdx.report.page import DYNAMICS_FILE, FIGURE_FILES, TIMELINE_FILE, WEIGHTS_FILE, fmt_value, render_html, signal_rows
from rubdx.report.timeline import disagreement, onset_s, plot_timeline, timeline_frame, timeline_html
from rubdx.report.weights import weights_section

if TYPE_CHECKING:
    from rubdx.datagen.simulate import RigBatchResult

__all__ = ["DYNAMICS_FILE", "FIGURE_FILES", "TIMELINE_FILE", "ReportInput", "load_input", "resimulate", "report"]

MIN_REPORT_SAMPLES = 64
DATASET_KEY_COLUMNS = ("record_id", "label", "label_id", "contact_fraction", "n_contact_passes", "n_passes",
                       "peak_contact_force_n", "unbalance_grade_mm_s", "eccentricity_m", "blade_clearance_m",
                       "clearance_scale", "friction_coefficient", "contact_stiffness_n_m", "seed", "noise_seed")


# --- inputs -------------------------------------------------------------------------------------

@dataclass
class ReportInput:
    """What a report is drawn from: the signal (m/s^2 at fs_hz, Hz) and its metadata (shaft speed
    in Hz, or None when it is to be estimated), with where each came from."""

    samples: np.ndarray
    fs_hz: float
    fs_source: str
    n_blades: int
    speed_hz: float | None
    speed_source: str | None
    title: str
    table: list[tuple[str, str]]
    parameters: dict[str, Any] = field(default_factory=dict)  # dataset row, for re-simulation
    dataset: ds.Dataset | None = None  # the DATASET a record came from
    stated_unit: str | None = None  # the unit its file states, where no scale= was given (row_flags.unread_unit)
    clipped: tuple | None = None  # of a clipped recording file, row_flags.clipping


def _dataset_input(root: Path, record: str | None, cfg: dict) -> ReportInput:
    if cfg.get("meta") is not None:
        raise UsageError("meta= describes recording files; a DATASET record carries its own metadata")
    data = ds.Dataset(root)
    records = data.records
    if records.empty:
        raise DatasetError(f"{root}: the dataset has no records")
    if record is None:
        row = records.iloc[0]
    else:
        match = records.loc[records["record_id"] == str(record)]
        if match.empty:
            raise UsageError(f"record={record}: no such record in {root} ({len(records)} records, "
                             f"e.g. {records['record_id'].iloc[0]})")
        row = match.iloc[0]
    rid = str(row["record_id"])
    samples = data.signal(rid).astype(np.float64)
    params = row.to_dict()
    table = [("source", f"DATASET {root}"), ("record_id", rid)]
    table += [(k, fmt_value(params[k])) for k in DATASET_KEY_COLUMNS[1:] if k in params]
    return ReportInput(samples=samples, fs_hz=float(row["fs_hz"]), fs_source="dataset",
                       n_blades=int(row["n_blades"]), speed_hz=float(row["speed_hz"]),
                       speed_source="dataset record", title=f"record {rid} ({row['label']})",
                       table=table, parameters=params, dataset=data)


def _file_input(path: Path, cfg: dict) -> ReportInput:
    if cfg.get("record") is not None:
        raise UsageError("record= selects a record of a DATASET directory; input is a file")
    defaults = Defaults.from_config(cfg)
    meta = None
    if cfg.get("meta") is not None:
        try:
            metadata = read_metadata(Path(cfg["meta"]))
        except RecordingError as exc:
            raise UsageError(str(exc)) from None
        if metadata.ignored:
            print(metadata.note(cfg["meta"]))
        meta = meta_for(metadata, path)
        if meta is None:
            raise UsageError(f"meta={cfg['meta']}: no row for {path.resolve()} "
                             f"(file cells resolve against the CSV's folder)")
    how = resolve_meta(path, meta, defaults)
    try:
        rec = read_meta_recording(how)
    except RecordingError as exc:
        raise UsageError(str(exc)) from None
    if rec.fs_hz is None:
        raise UsageError(f"{path}: no sampling rate; give fs_hz in the meta= CSV or fs_hz=HZ"
                         + (f" ({rec.fs_note})" if rec.fs_note else ""))
    source = "metadata CSV" if meta and meta.speed_hz else ("given (speed_hz=)" if how.speed_hz else None)
    table = [("source", str(path)), ("format", path.suffix.lower().lstrip(".")),
             ("channel", str(rec.channel) if rec.channel is not None else "(the only one)"),
             ("scale (raw to m/s²)", "1 (not given)" if how.scale is None else fmt_value(float(how.scale)))]
    if meta is not None:
        table.append(("metadata CSV", str(cfg["meta"])))
    return ReportInput(samples=rec.samples, fs_hz=float(rec.fs_hz),
                       fs_source={"file": "the file's own (header or time column)", "given": "given"}.get(rec.fs_source, "given"),
                       n_blades=int(how.n_blades), speed_hz=how.speed_hz, speed_source=source, title=path.name,
                       table=table, stated_unit=unread_unit(rec, how), clipped=clipping(rec.samples))


def load_input(cfg: dict) -> ReportInput:
    """The signal and metadata that ``cfg`` (input, record, meta, fs_hz, speed_hz...) points at."""
    raw = cfg.get("input")
    if raw in (None, "", "???"):
        raise UsageError("input: give a recording file or a DATASET directory, e.g. input=rec.wav")
    path = Path(str(raw))
    if path.is_dir():
        return _dataset_input(path, cfg.get("record"), cfg)
    if not path.exists():
        raise UsageError(f"input={path}: no such file or directory")
    return _file_input(path, cfg)


# --- re-simulation of a dataset record ----------------------------------------------------------

def resimulate(inp: ReportInput) -> RigBatchResult:
    """Re-run the simulator for a DATASET record from its records.parquet row (``RigParams``
    fields, fs_hz, duration_s, noise_seed) and the manifest's transient_s and RK4 rate; returns
    the ``RigBatchResult`` with the disk displacement (m)."""
    from rubdx.datagen.rig import rig_params, rig_values_of_row
    from rubdx.datagen.simulate import dataset_simulate_kwargs, simulate_rig

    row = inp.parameters
    values, missing = rig_values_of_row(row)
    missing += [n for n in ("noise_seed", "duration_s") if n not in row]
    if missing:
        raise DatasetError(f"records.parquet lacks column(s) {missing}; cannot re-simulate the record")
    config = inp.dataset.manifest.get("config", {})
    try:
        params = rig_params(values)
    except ValueError as exc:
        raise DatasetError(f"record {row.get('record_id')}: {exc}") from None
    return simulate_rig([params], **dataset_simulate_kwargs(config, float(row["fs_hz"]), float(row["duration_s"])),
                        rngs=[np.random.default_rng(int(row["noise_seed"]))], return_displacement=True)


# --- the speed and the model's prediction -------------------------------------------------------

def estimate_speed(inp: ReportInput, settings: FigureSettings,
                   prep: Prepared | None, model: LoadedModel | None) -> tuple[float | None, str]:
    """The shaft speed (Hz) the one rule (``estimate_record_speed``) reads from the signal, or None,
    and how it was read. With a model: over ``prep.windows`` (the model's rate and record length;
    the whole record when shorter than one) in ``model.domain.speed_search_hz()``, as ``rubdx
    predict``; without: over the whole record in ``settings.speed_search_hz``."""
    if model is None:
        search, where = settings.speed_search_hz, "figures.speed_search_hz"
    else:
        search, where = model.domain.speed_search_hz(), "the model's training domain"
    if prep is not None and prep.windows is not None:
        windows, fs_hz = prep.windows, model.domain.fs_hz
    else:
        windows, fs_hz = inp.samples[None, :], inp.fs_hz
    speed = estimate_record_speed(windows, fs_hz, search)
    how = (f"rubdx.features.speed.estimate_record_speed, median over {len(windows)} window(s), "
           f"searched in {search[0]:.4g}-{search[1]:.4g} Hz ({where})")
    return speed, how


def _speed(inp: ReportInput, settings: FigureSettings, prep: Prepared | None, model: LoadedModel | None,
           notes: list[str]) -> tuple[float, list[tuple[str, str]]]:
    """The shaft speed to draw with (Hz), and the table rows saying where it came from."""
    est, how = estimate_speed(inp, settings, prep, model)
    est_text = "none found" if est is None else f"{est:.5g} Hz by {how}"
    if inp.speed_hz is not None:
        rows = [("speed (Hz)", f"{inp.speed_hz:.6g} ({inp.speed_source})"),
                ("speed estimated from the signal, for comparison", est_text)]
        if est is not None and abs(est / inp.speed_hz - 1.0) > SPEED_DISAGREEMENT:
            notes.append(f"The given speed ({inp.speed_hz:.6g} Hz, {inp.speed_source}) and the one estimated from "
                         f"the signal ({est:.5g} Hz) differ by {abs(est / inp.speed_hz - 1.0):.0%}, more than the "
                         f"features' order search half-band ({SPEED_DISAGREEMENT:.0%}): check the speed. Markers, "
                         "zoom windows and the model's features rest on the given one.")
        return inp.speed_hz, rows
    short = "" if est is not None or prep is None else too_short_for_any_speed(prep, model.domain)
    if short:
        raise UsageError(f"{inp.title}: {short}")
    if est is None:
        raise UsageError(f"{inp.title}: no speed given and none could be estimated ({how}: no spectral "
                         "lines); give speed_hz in the meta= CSV or speed_hz=HZ")
    notes.append(f"The shaft speed was not given: it is ESTIMATED from the signal, {est_text}. "
                 "Markers and zoom windows rest on this estimate.")
    return est, [("speed (Hz)", f"{est:.6g} (estimated)")]


@dataclass
class ModelReading:
    """What the model says about the prepared signal: table rows, the predictions-table row
    (``classify``) or None when it could not classify, and its window rows (``WINDOW_COLUMNS``)."""

    rows: list[tuple[str, str]]
    row: dict | None = None
    windows: list[dict] = field(default_factory=list)


def prediction_rows(model: LoadedModel, prep: Prepared, cfg: dict, notes: list[str]) -> ModelReading:
    """The model's label, class probabilities, severity and out-of-domain flags for the prepared
    signal as table rows, with its window rows (the same preparation, aggregation and timeline as
    ``rubdx predict ... windows=true``)."""
    windows: list[dict] = []
    row = classify(model, [prep], margins(cfg), timeline=windows).iloc[0]
    rows = [("model", str(cfg["model"]))]
    if row["status"] != "ok":
        notes.append(f"The model could not classify this signal: {row['error']}")
        return ModelReading(rows + [("predicted class", "none (see notes)")])
    rows.append(("predicted class", f"{row['label']} ({int(row['n_windows'])} window(s), speed {prep.speed_source})"))
    rows += [(f"p({c})", f"{row[f'p_{c}']:.4f}") for c in CLASSES]
    rows += [("estimated contact fraction", fmt_value(row["est_contact_fraction"])),
             ("estimated blades in contact", fmt_value(row["est_blades_in_contact"])),
             ("estimated rub work per revolution (J)", fmt_value(row["est_rub_work_j_per_rev"]))]
    if row["out_of_domain"]:
        notes.append(f"Outside the model's training domain: {row['ood_reasons']}. Do not trust the label.")
    rows.append(("outside the training domain", row["ood_reasons"] if row["out_of_domain"] else "no"))
    return ModelReading(rows, row.to_dict(), windows)


def evidence_section(model: LoadedModel, prep: Prepared, reading: ModelReading, slots: BladeSlots) -> str:
    """The Evidence section's HTML: the signatures of the features the model read (median over the
    windows) and the blade slots ringing in the whole recording's envelope."""
    features = recording_features(model, prep)
    items = [] if features is None else signatures(features, prep.n_blades)
    return evidence_html(reading.row["evidence"] or "(none: the model reads no named features)",
                         items + [slots.signature()])


def timeline_section(reading: ModelReading, window_s: float, settings: FigureSettings,
                     notes: list[str]) -> tuple[bytes, str]:
    """``timeline.png`` and the folded table of the window rows; the rub's onset as a note."""
    frame = timeline_frame(reading.windows)
    first = onset_s(frame)
    notes.append(f"{len(frame)} windows of {window_s:.3g} s: " + (
        "none is read as a rub." if first is None else f"the first read as a rub starts at {first:.6g} s."))
    split = disagreement(str(reading.row["window_labels"] or ""), str(reading.row["label"]))
    if split:
        notes.append(split)
    return figure_png(plot_timeline(frame, window_s, settings), settings.dpi), timeline_html(frame)


# --- the command --------------------------------------------------------------------------------

def _out_dir(cfg: dict) -> Path:
    out = cfg.get("out")
    if out in (None, "", "???"):
        raise UsageError("out: give the output directory, e.g. out=reports/rec1")
    out = Path(str(out))
    if out.exists() and not out.is_dir():
        raise UsageError(f"out={out} exists and is not a directory")
    why = unwritable(out / "index.html")
    if why is not None:
        raise UsageError(f"out={out}: cannot write the report there: {why}")
    return out


def _dynamics_png(inp: ReportInput, speed: float, settings: FigureSettings, table: list[tuple[str, str]],
                  notes: list[str]) -> bytes:
    """The DATASET record re-simulated (Figs 7-8), with its agreement with the stored signal."""
    res = resimulate(inp)
    x = inp.samples
    diff = float(np.max(np.abs(res.acceleration_m_s2[0].astype(np.float64) - x)))
    scale = float(np.max(np.abs(x))) or 1.0
    table.append(("re-simulation vs stored signal, max |difference| (m/s²)", f"{diff:.3g}"))
    table.append(("re-simulated contact_fraction", fmt_value(float(res.contact_fraction[0]))))
    if diff > 1e-4 * scale:
        notes.append(f"The re-simulated signal differs from the stored one (max {diff:.3g} m/s²); the "
                     "dataset was made by another simulator version. Dynamics shown are the re-simulation's.")
    fig = plot_dynamics(res.displacement_m[0], inp.fs_hz, speed, inp.parameters.get("blade_clearance_m"), settings)
    return figure_png(fig, settings.dpi)


def main(cfg: dict) -> int:
    """``rubdx report``: draw the report (``report``); the exit code, 0, or EXIT_SOME_FAILED (3, as
    ``rubdx predict``'s) when a model was given and could not classify the signal (the page, with
    its figures and the reason in its notes, is still written)."""
    return 0 if draw(cfg)[1] else EXIT_SOME_FAILED


def report(cfg: dict) -> Path:
    """Draw the report that ``cfg`` describes (conf/apply/report.yaml); return the index.html path."""
    return draw(cfg)[0]


def draw(cfg: dict) -> tuple[Path, bool]:
    """Draw the report that ``cfg`` describes; (the index.html path, False where a model was given
    and could not classify the signal, else True)."""
    out = _out_dir(cfg)
    settings = FigureSettings.from_config(cfg.get("figures"))
    inp = load_input(cfg)
    x = inp.samples
    if x.size < MIN_REPORT_SAMPLES:
        raise UsageError(f"{inp.title}: {x.size} samples; a report needs at least {MIN_REPORT_SAMPLES}")
    notes: list[str] = []
    model, prep = None, None
    if cfg.get("model") is not None:  # loaded before any figure is drawn: a bad URI fails at once
        from rubdx.models.loading import load_model

        from rubdx.commands.evaluate import one_model

        model = load_model(one_model(cfg["model"], "rubdx report"), cfg.get("tracking_uri"))
        prep = fit_to_model(Prepared(file=inp.title, n_blades=inp.n_blades, stated_unit=inp.stated_unit,
                                     clipped=inp.clipped), x, inp.fs_hz, model.domain)
    speed, speed_rows = _speed(inp, settings, prep, model, notes)
    bpf = inp.n_blades * speed
    table = inp.table + [("sampling rate (Hz)", f"{inp.fs_hz:.6g} ({inp.fs_source})")] + speed_rows + [
        ("speed (rpm)", fmt_value(speed * 60)), ("blades", str(inp.n_blades)),
        ("blade-passing frequency BPF (Hz)", fmt_value(bpf))] + signal_rows(x, inp.fs_hz)
    if bpf > inp.fs_hz / 2:
        notes.append(f"BPF {bpf:.0f} Hz lies above the Nyquist frequency {inp.fs_hz / 2:.0f} Hz: not visible.")
    if x.size / inp.fs_hz * speed < 2:
        notes.append("The record holds fewer than two shaft revolutions; revolution-based figures are short.")
    fs, n = inp.fs_hz, inp.n_blades
    slots = blade_slots(x, fs, speed, n)
    drawn = [plot_waveform(x, fs, speed, settings), plot_spectrum(x, fs, speed, n, settings)[0],
             plot_cepstrum(x, fs, speed, n, settings)[0], plot_spectrogram(x, fs, speed, n, settings),
             plot_autocorrelation(x, fs, speed, settings), plot_blade_slots(slots, settings)]
    figures = [(name, figure_png(fig, settings.dpi)) for name, fig in zip(FIGURE_FILES, drawn)]
    table.append(("blade slots ringing (envelope)", slots.signature().measured))
    if inp.dataset is not None:
        figures.append((DYNAMICS_FILE, _dynamics_png(inp, speed, settings, table, notes)))
    sections: list[tuple[str, str]] = []
    if model is not None:
        prep.speed_hz, prep.speed_source = speed, inp.speed_source or "estimated"
        if inp.speed_source is not None and inp.dataset is None:  # a given speed, checked as rubdx predict does
            check_given_speed(prep, model.domain)
        short = check_revolutions(prep, model.domain)  # the rule rubdx predict refuses a short recording by
        if short:
            prep.error, prep.windows = short, None
        reading = prediction_rows(model, prep, cfg, notes)
        table += reading.rows
        if reading.row is not None:
            sections.append(("Evidence", evidence_section(model, prep, reading, slots)))
            body, fig = weights_section(model, prep, str(reading.row["label"]), slots, settings)
            sections.append(("What weighed most", body))
            if fig is not None:
                figures.insert(0, (WEIGHTS_FILE, figure_png(fig, settings.dpi)))
        if len(reading.windows) > 1:
            png, rows_html = timeline_section(reading, prep.windows.shape[1] / model.domain.fs_hz, settings, notes)
            figures.insert(0, (TIMELINE_FILE, png))
            sections.append(("Timeline", rows_html))
    out.mkdir(parents=True, exist_ok=True)
    for name, png in figures:
        save_bytes_atomic(out / name, png)
    index = out / "index.html"
    save_text_atomic(index, render_html(inp.title, table, notes, figures, inp.parameters or None, sections))
    print(index)
    if model is not None and reading.row is None:  # the page says why; so does the console
        print(next((n for n in notes if n.startswith("The model could not classify")),
                   "The model could not classify this signal"), file=sys.stderr)
    return index, model is None or reading.row is not None
