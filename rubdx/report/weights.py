"""The report's "What weighed most" section (issue 15): the attributions of ``rubdx.models.explain``
for the model's reading of this recording.

A baseline: a table of the features that moved the label's log-odds most when set to their
training median (for a rub label parted by the estimated fraction: the rub's, light plus severe). The CNN: ``weights.png``, the label's log-probability per network window against
time and the drop when each 10-degree sector of the shaft revolution is silenced, the ringing
blade slots marked on it, with the heaviest window and sector named in the text.
"""
from __future__ import annotations

import html

import numpy as np
from matplotlib.figure import Figure

from rubdx.classes import CLASSES
from rubdx.models.explain import (REVOLUTION_SECTORS, FeatureContribution, cnn_window_weights, feature_contributions,
                                  revolution_weights, window_frame)
from rubdx.models.loading import LoadedModel
from rubdx.models.prepared import Prepared
from rubdx.report.blades import BladeSlots, shade_ringing
from rubdx.report.figures import FigureSettings, figure_grid

TOP_FEATURES = 8  # rows of the baselines' table: the features a reader can weigh by eye


def features_html(items: list[FeatureContribution], label: str, top: int = TOP_FEATURES) -> str:
    """The ``top`` features by |weight|: value, training median, weight and its direction; escaped."""
    rows = "\n".join(
        f"<tr><th>{html.escape(c.name)}</th><td>{c.value:.4g}</td><td>{c.reference:.4g}</td><td>{c.weight:+.3f}</td>"
        f"<td>{'towards' if c.weight > 0 else 'away from'} {html.escape(label)}</td></tr>" for c in items[:top])
    head = ("<tr><th>feature</th><th>this recording</th><th>training median</th>"
            "<th>weight (log-odds)</th><th>pushed the reading</th></tr>")
    return (f"<p>Each feature set to its training median in every window, one at a time: the drop in the "
            f"log-odds of {html.escape(label)} (of a rub, light plus severe, where the estimated contact "
            f"fraction parts them) is its weight (occlusion; interactions are not split "
            f"out, so the weights rank what the reading leaned on rather than add up to it).</p>"
            f'<table class="weights">\n{head}\n{rows}\n</table>')


def plot_cnn_weights(t_s: np.ndarray, window_weight: np.ndarray, sector_weight: np.ndarray, slots: BladeSlots,
                     label: str, settings: FigureSettings) -> Figure:
    """Top: the label's log-probability per network window minus their mean, against its start
    time (s). Bottom: its drop per silenced sector of the revolution (deg from the first sample),
    the ringing blade slots shaded as on ``blades.png``."""
    fig, axes = figure_grid(settings, 2, height_per_row=2.6)
    ax_t, ax_r = axes[:, 0]
    width = float(np.min(np.diff(t_s))) if t_s.size > 1 else 0.1
    ax_t.bar(t_s, window_weight, width=0.9 * width, align="edge",
             color=np.where(window_weight >= 0, "tab:red", "tab:blue"))
    ax_t.axhline(0.0, color="0.3", lw=0.6)
    ax_t.set(title=f"Which windows weighed most: log p({label}) per network window, minus the mean",
             xlabel="window start (s)", ylabel="log-probability")
    pitch = 360.0 / sector_weight.size
    ax_r.bar(np.arange(sector_weight.size) * pitch, sector_weight, width=0.9 * pitch, align="edge",
             color=np.where(sector_weight >= 0, "tab:red", "tab:blue"))
    shade_ringing(ax_r, slots, alpha=0.12)
    ax_r.axhline(0.0, color="0.3", lw=0.6)
    ax_r.set(title=f"Which part of the revolution weighed most: drop of log p({label}), sector silenced "
                   "(shaded: ringing slots)",
             xlabel="shaft angle from the first sample (°)", ylabel="log-probability", xlim=(0, 360),
             xticks=np.arange(0, 361, 60))
    return fig


def weights_section(model: LoadedModel, prep: Prepared, label: str, slots: BladeSlots,
                    settings: FigureSettings) -> tuple[str, Figure | None]:
    """The section's HTML and, for the CNN, its figure (None otherwise)."""
    label_id = CLASSES.index(label)
    frame = window_frame(prep.windows_read, model.domain.fs_hz, prep.speed_hz, prep.n_blades)  # the row's windows
    items = feature_contributions(model, frame, label_id)
    if items is not None:
        return features_html(items, label), None
    windows = cnn_window_weights(model, frame, label_id)
    if windows is None:
        return ("<p>None: this model was logged without the training medians its features are weighed "
                "against (retrain it with this rubdx).</p>"), None
    t_s, w = windows
    sectors = revolution_weights(model, frame, label_id, REVOLUTION_SECTORS)
    pitch = 360.0 / sectors.size
    k = int(np.argmax(sectors))
    i = int(np.argmax(w))
    sector = (f"Silencing the sector {k * pitch:.0f}-{(k + 1) * pitch:.0f}° of the revolution (from the first "
              f"sample) lowered log p({html.escape(label)}) most, by {sectors[k]:.3f}" if sectors[k] > 0 else
              f"Silencing no sector of the revolution lowered log p({html.escape(label)})")
    part = "" if len(prep.windows_read) == len(prep.windows) else f" (of the recording's {len(prep.windows)}: a rub in part of it)"
    text = (f"<p>The network reads {len(w)} windows{part}; the recording's probabilities are the mean of their "
            f"log-probabilities. The window starting at {t_s[i]:.3g} s weighed most towards {html.escape(label)} "
            f"({w[i]:+.3f} against the mean). {sector}"
            + (f"; the ringing blade slots are at {', '.join(f'{a:.0f}°' for a in slots.ringing_deg)}"
               if slots.ringing.size else "") + ".</p>")
    return text, plot_cnn_weights(t_s, w, sectors, slots, label, settings)
