"""The report's HTML page: one self-contained file, the figures embedded as PNG data URIs.

``render_html`` takes the metadata table, the notes and the figures' PNG bytes and returns the
page; it references no other file, so ``index.html`` can be mailed or moved alone (the PNGs are
written beside it too, for use elsewhere). Table values are formatted by ``fmt_value``
(docs/contract.md, "Command line").
"""
from __future__ import annotations

import base64
import html
import math
from typing import Any

import numpy as np

from rubdx.features.ring_slots import RING_ONSET_SD

FIGURE_FILES = ("waveform.png", "spectrum.png", "cepstrum.png", "spectrogram.png", "autocorrelation.png",
                "blades.png")
DYNAMICS_FILE = "dynamics.png"
TIMELINE_FILE = "timeline.png"
WEIGHTS_FILE = "weights.png"
FIGURE_CAPTIONS = {
    "waveform.png": "Time waveform, and a zoom on a few shaft revolutions around the largest impact "
                    "(paper Figs. 12-13).",
    "spectrum.png": "Amplitude spectrum: overview; blade-passing frequency BPF = N·f_r, its harmonics and "
                    "their ±k·f_r sidebands; low shaft orders 0.5X-3X; zoom on BPF (paper Figs. 12, 14, 15).",
    "cepstrum.png": "Real cepstrum: rahmonics of the shaft period 1/f_r (paper Fig. 16).",
    "spectrogram.png": "Spectrogram over the waveform (paper Figs. 12, 17).",
    "autocorrelation.png": "Autocorrelation, shaft periods marked.",
    "blades.png": "Which blades touch: the casing-mode band's envelope averaged over the whole recording's "
                  "revolutions, cut into one slot per blade; a slot rings (red) when its burst's onset stands over "
                  f"{RING_ONSET_SD:g} sd of the noise's (dotted circle: a false alarm in 1 % of healthy recordings). "
                  "Angles from "
                  "the first sample: the slots' separations, in blade pitches, say which blades relative to each "
                  "other.",
    TIMELINE_FILE: "The model's label and estimated contact fraction per window against time: onset and growth "
                   "(the rows of rubdx predict windows=true).",
    WEIGHTS_FILE: "What the CNN's reading leaned on: the label's log-probability per network window against "
                  "their mean, and its drop when each 10° sector of the shaft revolution is silenced in the whole "
                  "recording (occlusion; angles from the first sample, as on blades.png).",
    DYNAMICS_FILE: "The record re-simulated from its parameters: disk displacement, orbit, phase plane "
                   "portrait and Poincaré map sampled once per revolution (paper Figs. 7-8).",
}
STYLE = ("body{font-family:sans-serif;max-width:1000px;margin:1em auto;color:#222}"
         "table{border-collapse:collapse;margin:0.5em 0}th,td{border:1px solid #ccc;padding:2px 8px;"
         "text-align:left;font-size:90%}th{background:#f4f4f4}img{max-width:100%;border:1px solid #ddd}"
         ".note{background:#fff6d6;border-left:4px solid #e0b000;padding:4px 8px;margin:4px 0}"
         "figure{margin:1.2em 0}figcaption{font-size:90%;color:#444}tr.present td{background:#fde8e8}")


def fmt_value(value: Any) -> str:
    """A table cell: floats to 6 significant digits, arrays as their count and range."""
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return f"{v:.6g}" if math.isfinite(v) else str(v)
    if isinstance(value, (list, tuple, np.ndarray)):
        arr = np.asarray(value, dtype=float)
        return f"{arr.size} values, {arr.min():.3g} .. {arr.max():.3g}" if arr.size else "[]"
    return str(value)


def signal_rows(x: np.ndarray, fs_hz: float) -> list[tuple[str, str]]:
    """Table rows describing the signal ``x`` (m/s^2 at ``fs_hz`` Hz): samples, duration (s), RMS
    and peak about the mean (m/s^2), crest factor and kurtosis (dimensionless)."""
    d = x - x.mean()
    rms = float(np.sqrt(np.mean(d ** 2)))
    peak = float(np.max(np.abs(d)))
    kurt = float(np.mean(d ** 4) / rms**4) if rms > 0 else float("nan")
    return [("samples", str(x.size)), ("duration (s)", fmt_value(x.size / fs_hz)), ("RMS (m/s²)", fmt_value(rms)),
            ("peak (m/s²)", fmt_value(peak)), ("crest factor", fmt_value(peak / rms if rms else float("nan"))),
            ("kurtosis", fmt_value(kurt))]


def table_html(rows: list[tuple[str, str]]) -> str:
    """An HTML table of (heading, value) rows, both escaped."""
    body = "\n".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in rows)
    return f"<table>\n{body}\n</table>"


def png_data_uri(png: bytes) -> str:
    """``png`` as a ``data:image/png;base64,...`` URI (RFC 2397)."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def render_html(title: str, table: list[tuple[str, str]], notes: list[str], figures: list[tuple[str, bytes]],
                parameters: dict[str, Any] | None = None, sections: list[tuple[str, str]] = ()) -> str:
    """The self-contained report page: metadata table, notes, the record's parameters (folded),
    ``sections`` — (heading, HTML body) pairs, the body already escaped, e.g. the evidence — and
    ``figures`` — (file name, PNG bytes) pairs — embedded as data URIs, captioned by name."""
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>rubdx report: {html.escape(title)}</title><style>{STYLE}</style></head><body>",
             f"<h1>rubdx report: {html.escape(title)}</h1>", "<h2>Recording</h2>", table_html(table)]
    parts += [f'<p class="note">{html.escape(n)}</p>' for n in notes]
    if parameters:
        rows = [(k, fmt_value(v)) for k, v in parameters.items()]
        parts += ["<details><summary>All record parameters (records.parquet row)</summary>",
                  table_html(rows), "</details>"]
    for heading, body in sections:
        parts += [f"<h2>{html.escape(heading)}</h2>", body]
    parts.append("<h2>Figures</h2>")
    for name, png in figures:
        caption = f"{FIGURE_CAPTIONS.get(name, name)} ({name})"
        parts.append(f'<figure><img src="{png_data_uri(png)}" alt="{html.escape(name)}">'
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
