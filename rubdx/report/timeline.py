"""A long recording as a timeline: the model's label and severity per window (issue 15).

The rows are ``rubdx predict``'s window rows (``rubdx.models.predict.classify`` with a
``timeline`` list, ``WINDOW_COLUMNS``: start time in s, label, class probabilities, the severity
estimates bounded by the label), so the report and ``predict windows=true`` read a recording
alike. ``plot_timeline`` draws label and estimated contact fraction against time, so a rub's
onset and growth are seen; ``onset_s`` is the start of the first window read as a rub.
"""
from __future__ import annotations

import html

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rubdx.classes import CLASSES, RUB_CLASSES, SEVERE_MIN_CONTACT_FRACTION
from rubdx.models.predict import WINDOW_COLUMNS
from rubdx.report.figures import FigureSettings, figure_grid

CLASS_COLOURS = {"normal": "tab:green", "unbalance": "tab:blue", "light_rub": "tab:orange", "severe_rub": "tab:red"}


def timeline_frame(rows: list[dict]) -> pd.DataFrame:
    """The window rows of one recording as a frame in ``WINDOW_COLUMNS`` order, by start time."""
    return pd.DataFrame(rows, columns=WINDOW_COLUMNS).sort_values("start_s", kind="stable").reset_index(drop=True)


def onset_s(frame: pd.DataFrame) -> float | None:
    """Start (s) of the first window read as a rub, or None when none is."""
    rub = frame.loc[frame["label"].isin(RUB_CLASSES), "start_s"]
    return None if rub.empty else float(rub.iloc[0])


def _steps(frame: pd.DataFrame, values: np.ndarray, window_s: float) -> tuple[np.ndarray, np.ndarray]:
    """x, y of a step line holding each window's value over [start, start + window_s)."""
    t = np.append(frame["start_s"].to_numpy(float), float(frame["start_s"].iloc[-1]) + window_s)
    return t, np.append(values, values[-1])


def plot_timeline(frame: pd.DataFrame, window_s: float, settings: FigureSettings) -> Figure:
    """The label per window (class on the y axis, coloured) and the estimated contact fraction and
    rub probability p(light) + p(severe) against time (s), each held over its ``window_s`` s
    window; the light/severe boundary (contact in half the passes) dashed."""
    fig, axes = figure_grid(settings, 2, height_per_row=2.4, sharex=True)
    ax0, ax1 = axes[:, 0]
    ids = frame["label"].map({c: i for i, c in enumerate(CLASSES)}).to_numpy(float)
    ax0.step(*_steps(frame, ids, window_s), where="post", color="0.3", lw=1.0)
    for c in CLASSES:
        on = (frame["label"] == c).to_numpy()
        if on.any():
            ax0.scatter(frame["start_s"][on] + window_s / 2, ids[on], color=CLASS_COLOURS[c], s=25, zorder=3, label=c)
    ax0.set(yticks=range(len(CLASSES)), yticklabels=CLASSES, ylim=(-0.5, len(CLASSES) - 0.5),
            title=f"Label per window ({len(frame)} windows of {window_s:.3g} s)")
    first = onset_s(frame)
    if first is not None:
        for ax in (ax0, ax1):
            ax.axvline(first, color="tab:red", ls="--", lw=0.8, label="first rub window" if ax is ax0 else None)
    ax0.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fraction = frame["est_contact_fraction"].to_numpy(float)
    p_rub = (frame["p_light_rub"] + frame["p_severe_rub"]).to_numpy(float)
    ax1.step(*_steps(frame, fraction, window_s), where="post", color="tab:red", lw=1.2, label="est. contact fraction")
    ax1.step(*_steps(frame, p_rub, window_s), where="post", color="tab:purple", lw=0.9, ls=":",
             label="p(light) + p(severe)")
    ax1.axhline(SEVERE_MIN_CONTACT_FRACTION, color="0.4", ls="--", lw=0.8, label="light / severe boundary")
    ax1.set(ylim=(-0.03, 1.03), xlabel="time in the recording (s)", ylabel="fraction of passes / probability",
            title="Severity per window", xlim=(float(frame["start_s"].iloc[0]), float(frame["start_s"].iloc[-1]) + window_s))
    ax1.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    return fig


def disagreement(window_labels: str, label: str) -> str:
    """'' when every window reads ``label`` (the recording's; ``window_labels`` empty), else a sentence
    with the windows' label counts (the predictions row's ``window_labels``,
    ``rubdx.models.predict.window_labels``): the recording's label is the normalised product of the
    windows' probabilities, or of a rub's own windows where two or more in a row read one
    (``models.pooling.read_windows``)."""
    if not window_labels:
        return ""
    return (f"The windows disagree ({window_labels}); the recording's label, {label}, is the normalised product "
            "of their probabilities, or of a rub's own where two or more in a row read one. Read the timeline.")


def timeline_html(frame: pd.DataFrame) -> str:
    """The window rows as a folded HTML table: start (s), label, rub probability, severity."""
    head = "<tr><th>start (s)</th><th>label</th><th>p(light)+p(severe)</th><th>est. contact fraction</th>" \
           "<th>est. blades in contact</th><th>est. rub work per revolution (J)</th></tr>"
    body = "\n".join(
        f"<tr><td>{r.start_s:.6g}</td><td>{html.escape(str(r.label))}</td><td>{r.p_light_rub + r.p_severe_rub:.3f}</td>"
        f"<td>{r.est_contact_fraction:.3g}</td><td>{r.est_blades_in_contact:.3g}</td>"
        f"<td>{r.est_rub_work_j_per_rev:.3g}</td></tr>"
        for r in frame.itertuples())
    return (f"<details><summary>The {len(frame)} windows (rubdx predict windows=true rows)</summary>"
            f'<table class="timeline">\n{head}\n{body}\n</table></details>')
