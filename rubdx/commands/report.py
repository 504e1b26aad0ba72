"""``rubdx report``: the paper's figures for one recording, or one DATASET record, as PNGs + HTML.

``rubdx report input=PATH [record=ID] [meta=CSV] [model=URI] out=DIR`` writes into DIR:

| file               | what (paper figure)                                                         |
|--------------------|-----------------------------------------------------------------------------|
| waveform.png       | time waveform and a zoom on a few shaft revolutions around the largest impact (Figs 12-13) |
| spectrum.png       | amplitude spectrum: overview, BPF harmonics with +-k f_r sidebands, low orders 0.5X-3X, zoom on BPF (Figs 12, 14, 15) |
| cepstrum.png       | real cepstrum with the rahmonics k / f_r of the shaft period (Fig 16)       |
| spectrogram.png    | spectrogram over the waveform (Figs 12, 17)                                 |
| autocorrelation.png| normalised autocorrelation with the shaft periods marked                    |
| dynamics.png       | simulated DATASET records only: the record re-simulated, disk orbit, phase plane, Poincare map (Figs 7-8) |
| index.html         | one self-contained page: the record's metadata table and the figures        |

The shaft speed comes from the metadata CSV (or ``speed_hz=``), or the dataset row; when none
is given it is estimated from the signal (``features.speed.estimate_speed_hz``) and the page
says so. With ``model=URI`` the page adds the model's label, class probabilities and
out-of-domain flags, prepared exactly as ``rubdx predict`` does. Every file is written under a
temporary name and renamed into place.
"""
from __future__ import annotations

import html
import io
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from scipy.signal import correlate, spectrogram  # noqa: E402

from rubdx import dataset as ds  # noqa: E402
from rubdx.atomic import save_bytes_atomic, save_text_atomic  # noqa: E402
from rubdx.errors import ConfigError, DatasetError, RecordingError, UsageError  # noqa: E402
from rubdx.features.spectral import amplitude_spectrum, real_cepstrum  # noqa: E402
from rubdx.recordings import DEFAULT_N_BLADES, meta_for, read_metadata, read_recording  # noqa: E402

MIN_REPORT_SAMPLES = 64
FIGURE_FILES = ("waveform.png", "spectrum.png", "cepstrum.png", "spectrogram.png", "autocorrelation.png")
DYNAMICS_FILE = "dynamics.png"
MARKER_STYLE = {
    "shaft": dict(color="tab:green", linestyle="--", linewidth=0.9),
    "bpf": dict(color="tab:red", linestyle="-", linewidth=1.0),
    "sideband": dict(color="tab:orange", linestyle=":", linewidth=0.9),
    "rahmonic": dict(color="tab:red", linestyle="--", linewidth=0.9),
    "blade": dict(color="tab:purple", linestyle=":", linewidth=0.9),
}


# --- settings and marker frequencies ------------------------------------------------------------

@dataclass(frozen=True)
class FigureSettings:
    """Figure options (``figures:`` in conf/report.yaml); lengths in shaft revolutions or orders."""

    dpi: int = 90
    width_in: float = 10.0
    zoom_revolutions: float = 3.0
    spectrum_max_hz: float | None = None
    bpf_harmonics: int = 3
    sideband_orders: int = 3
    low_orders_max: float = 4.5
    bpf_zoom_orders: float = 5.0
    cepstrum_revolutions: float = 5.0
    rahmonics: int = 5
    spectrogram_window_s: float = 0.02
    spectrogram_overlap: float = 0.75
    autocorr_revolutions: float = 5.0
    dynamics_revolutions: float = 10.0
    speed_search_hz: tuple[float, float] = (15.0, 60.0)

    @staticmethod
    def from_config(cfg: dict | None) -> "FigureSettings":
        cfg = dict(cfg or {})
        known = {f.name for f in fields(FigureSettings)}
        unknown = sorted(set(cfg) - known)
        if unknown:
            raise ConfigError(f"figures: unknown key(s) {unknown}; known: {sorted(known)}")
        if "speed_search_hz" in cfg:
            lo_hi = cfg["speed_search_hz"]
            if not (isinstance(lo_hi, (list, tuple)) and len(lo_hi) == 2 and 0 < lo_hi[0] < lo_hi[1]):
                raise ConfigError(f"figures.speed_search_hz: [low, high] with 0 < low < high, got {lo_hi!r}")
            cfg["speed_search_hz"] = (float(lo_hi[0]), float(lo_hi[1]))
        s = FigureSettings(**cfg)
        for name in ("dpi", "width_in", "zoom_revolutions", "low_orders_max", "bpf_zoom_orders",
                     "cepstrum_revolutions", "spectrogram_window_s", "autocorr_revolutions",
                     "dynamics_revolutions"):
            v = getattr(s, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
                raise ConfigError(f"figures.{name}: must be a number > 0, got {v!r}")
        for name in ("bpf_harmonics", "sideband_orders", "rahmonics"):
            v = getattr(s, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigError(f"figures.{name}: must be a whole number >= 0, got {v!r}")
        if not 0 <= s.spectrogram_overlap < 1:
            raise ConfigError(f"figures.spectrogram_overlap: in [0, 1), got {s.spectrogram_overlap!r}")
        if s.spectrum_max_hz is not None and not s.spectrum_max_hz > 0:
            raise ConfigError(f"figures.spectrum_max_hz: null or > 0, got {s.spectrum_max_hz!r}")
        return s


@dataclass(frozen=True)
class SpectrumMarkers:
    """Frequencies (Hz) marked on the spectrum, each with its label.

    shaft: 0.5X, 1X, 2X, 3X; bpf: m * BPF for m = 1..bpf_harmonics (BPF = n_blades * f_r);
    sidebands: m * BPF +- k * f_r for k = 1..sideband_orders. Only those up to ``max_hz``.
    """

    speed_hz: float
    n_blades: int
    shaft: list[tuple[str, float]] = field(default_factory=list)
    bpf: list[tuple[str, float]] = field(default_factory=list)
    sidebands: list[tuple[str, float]] = field(default_factory=list)

    @property
    def bpf_hz(self) -> float:
        return self.n_blades * self.speed_hz

    def all_hz(self) -> list[float]:
        return [f for _, f in self.shaft + self.bpf + self.sidebands]


SHAFT_ORDERS = (0.5, 1.0, 2.0, 3.0)


def _order_label(order: float) -> str:
    return f"{order:g}X"


def marker_frequencies(speed_hz: float, n_blades: int, max_hz: float, bpf_harmonics: int = 3,
                       sideband_orders: int = 3) -> SpectrumMarkers:
    """Shaft orders, blade-passing frequency harmonics and their shaft-rate sidebands (Hz), all
    at or below ``max_hz`` (the paper's Sec. 4.2: impacts at BPF = n_blades f_r, modulated by f_r)."""
    if not (speed_hz > 0 and n_blades >= 1 and max_hz > 0):
        raise ValueError(f"need speed_hz > 0, n_blades >= 1, max_hz > 0; got {speed_hz}, {n_blades}, {max_hz}")
    shaft = [(_order_label(o), o * speed_hz) for o in SHAFT_ORDERS if o * speed_hz <= max_hz]
    bpf, sidebands = [], []
    for m in range(1, bpf_harmonics + 1):
        centre = m * n_blades * speed_hz
        name = "BPF" if m == 1 else f"{m}BPF"
        if centre <= max_hz:
            bpf.append((name, centre))
        for k in range(1, sideband_orders + 1):
            for sign in (-1, 1):
                f = centre + sign * k * speed_hz
                if 0 < f <= max_hz:
                    sidebands.append((f"{name}{'+' if sign > 0 else '-'}{k}X", f))
    return SpectrumMarkers(speed_hz, int(n_blades), shaft, bpf, sidebands)


def rahmonic_quefrencies(speed_hz: float, count: int) -> list[float]:
    """Quefrencies k / f_r (s), k = 1..count: the rahmonics of the shaft period."""
    return [k / speed_hz for k in range(1, count + 1)]


# --- figures ------------------------------------------------------------------------------------

def _figure(settings: FigureSettings, rows: int, cols: int = 1, height_per_row: float = 2.6,
            **kwargs) -> tuple[Figure, Any]:
    fig, axes = plt.subplots(rows, cols, figsize=(settings.width_in, height_per_row * rows),
                             layout="constrained", squeeze=False, **kwargs)
    return fig, axes


def _vlines(ax, items: list[tuple[str, float]], style: str, legend: str) -> None:
    """Vertical marker lines; one legend entry per kind."""
    for i, (_, f) in enumerate(items):
        ax.axvline(f, label=legend if i == 0 else None, **MARKER_STYLE[style])


def zoom_window(x: np.ndarray, fs_hz: float, length_s: float) -> tuple[int, int]:
    """Sample range [i0, i1) of ``length_s`` seconds centred on the largest |x - median|
    (the strongest impact), kept inside the record."""
    n = x.size
    width = min(n, max(2, int(round(length_s * fs_hz))))
    centre = int(np.argmax(np.abs(x - np.median(x))))
    i0 = min(max(0, centre - width // 2), n - width)
    return i0, i0 + width


def plot_waveform(x: np.ndarray, fs_hz: float, speed_hz: float, settings: FigureSettings) -> Figure:
    """Full time waveform and a zoom on ``zoom_revolutions`` shaft revolutions (Figs 12-13)."""
    t = np.arange(x.size) / fs_hz
    fig, axes = _figure(settings, 2, height_per_row=2.8)
    ax0, ax1 = axes[:, 0]
    ax0.plot(t, x, lw=0.5, color="tab:blue")
    i0, i1 = zoom_window(x, fs_hz, settings.zoom_revolutions / speed_hz)
    ax0.axvspan(t[i0], t[i1 - 1], color="tab:orange", alpha=0.25, label="zoom below")
    ax0.set(title="Casing acceleration, whole record", xlabel="time (s)", ylabel="acceleration (m/s²)",
            xlim=(t[0], t[-1]))
    ax0.legend(loc="upper right", fontsize=8)
    ax1.plot(t[i0:i1] * 1e3, x[i0:i1], lw=0.7, color="tab:blue")
    period = 1.0 / speed_hz
    first = math.ceil(t[i0] / period)
    revs = [k * period for k in range(first, int(t[i1 - 1] / period) + 1)]
    for j, tr in enumerate(revs):
        ax1.axvline(tr * 1e3, color="0.4", ls="--", lw=0.7, label="shaft revolution" if j == 0 else None)
    ax1.set(title=f"Zoom: {settings.zoom_revolutions:g} revolutions around the largest impact "
                  f"(f_r = {speed_hz:.2f} Hz)",
            xlabel="time (ms)", ylabel="acceleration (m/s²)", xlim=(t[i0] * 1e3, t[i1 - 1] * 1e3))
    if revs:
        ax1.legend(loc="upper right", fontsize=8)
    return fig


def _spectrum_panel(ax, freqs: np.ndarray, spec: np.ndarray, lo: float, hi: float, title: str,
                    markers: dict[str, list[tuple[str, float]]], label_lines: bool = False) -> None:
    sel = (freqs >= lo) & (freqs <= hi)
    ax.plot(freqs[sel], spec[sel], lw=0.6, color="tab:blue", label="amplitude")
    legends = {"shaft": "shaft orders 0.5X-3X", "bpf": "BPF harmonics", "sideband": "BPF ± k·f_r"}
    for kind, items in markers.items():
        items = [(n, f) for n, f in items if lo <= f <= hi]
        _vlines(ax, items, kind, legends[kind])
        if label_lines:
            top = ax.get_ylim()[1] if sel.any() else 1.0
            for name, f in items:
                ax.text(f, top, name, rotation=90, fontsize=7, ha="right", va="top", color="0.25")
    ax.set(title=title, xlabel="frequency (Hz)", ylabel="amplitude (m/s²)", xlim=(lo, hi))
    ax.set_ylim(bottom=0)
    if not label_lines:  # labelled lines name themselves; a legend would hide the labels
        ax.legend(loc="upper right", fontsize=7)


def plot_spectrum(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                  settings: FigureSettings) -> tuple[Figure, SpectrumMarkers]:
    """Amplitude spectrum (Figs 12, 14, 15): overview, BPF harmonics with sidebands, low shaft
    orders, zoom around BPF. Returns the figure and the marker frequencies drawn."""
    freqs, spec = amplitude_spectrum(x, fs_hz)
    nyquist = fs_hz / 2
    top = min(settings.spectrum_max_hz or nyquist, nyquist)
    m = marker_frequencies(speed_hz, n_blades, top, settings.bpf_harmonics, settings.sideband_orders)
    bpf = m.bpf_hz
    fig, axes = _figure(settings, 2, 2, height_per_row=3.2)
    _spectrum_panel(axes[0, 0], freqs, spec, 0, top, f"Spectrum 0-{top:.0f} Hz",
                    {"bpf": m.bpf})
    hi = min(top, (settings.bpf_harmonics + 0.5) * bpf) if settings.bpf_harmonics else min(top, 1.5 * bpf)
    _spectrum_panel(axes[0, 1], freqs, spec, 0, hi,
                    f"BPF = {n_blades} × {speed_hz:.2f} Hz = {bpf:.1f} Hz and harmonics",
                    {"bpf": m.bpf, "sideband": m.sidebands, "shaft": m.shaft})
    low_hi = min(top, settings.low_orders_max * speed_hz)
    _spectrum_panel(axes[1, 0], freqs, spec, 0, low_hi, "Low frequencies: shaft orders (Fig. 15)",
                    {"shaft": m.shaft}, label_lines=True)
    zlo = max(0.0, bpf - settings.bpf_zoom_orders * speed_hz)
    zhi = min(top, bpf + settings.bpf_zoom_orders * speed_hz)
    if zhi > zlo:
        _spectrum_panel(axes[1, 1], freqs, spec, zlo, zhi, "Zoom on BPF: sidebands spaced f_r (Fig. 14)",
                        {"bpf": m.bpf, "sideband": m.sidebands}, label_lines=True)
    else:
        axes[1, 1].set_axis_off()
    return fig, m


def plot_cepstrum(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                  settings: FigureSettings) -> tuple[Figure, list[float]]:
    """Real cepstrum over ``cepstrum_revolutions`` shaft periods with the rahmonics k / f_r and
    the blade-pass period 1 / BPF marked (Fig. 16). Returns the figure and the rahmonics (s)."""
    q, c = real_cepstrum(x, fs_hz)
    q_max = min(settings.cepstrum_revolutions / speed_hz, q[x.size // 2])
    q_min = min(0.5 / (n_blades * speed_hz), 0.2 / speed_hz)  # past the low-quefrency bulge
    sel = (q >= q_min) & (q <= q_max)
    fig, axes = _figure(settings, 1, height_per_row=3.4)
    ax = axes[0, 0]
    ax.plot(q[sel] * 1e3, c[sel], lw=0.6, color="tab:blue", label="real cepstrum")
    rah = [r for r in rahmonic_quefrencies(speed_hz, settings.rahmonics) if r <= q_max]
    for i, r in enumerate(rah):
        ax.axvline(r * 1e3, label="rahmonics k/f_r" if i == 0 else None, **MARKER_STYLE["rahmonic"])
    blade = 1.0 / (n_blades * speed_hz)
    if q_min <= blade <= q_max:
        ax.axvline(blade * 1e3, label="blade-pass period 1/BPF", **MARKER_STYLE["blade"])
    ax.set(title=f"Real cepstrum (shaft period 1/f_r = {1e3 / speed_hz:.2f} ms)", xlabel="quefrency (ms)",
           ylabel="cepstrum (log amplitude units)", xlim=(q_min * 1e3, q_max * 1e3))
    ax.legend(loc="upper right", fontsize=8)
    return fig, rah


def plot_spectrogram(x: np.ndarray, fs_hz: float, speed_hz: float, n_blades: int,
                     settings: FigureSettings) -> Figure:
    """Spectrogram (dB re 1 m/s²) over the time waveform (Figs 12, 17)."""
    nper = int(min(x.size, max(16, round(settings.spectrogram_window_s * fs_hz))))
    f, t, sxx = spectrogram(x - x.mean(), fs=fs_hz, window="hann", nperseg=nper,
                            noverlap=int(nper * settings.spectrogram_overlap), scaling="spectrum",
                            mode="magnitude")
    top = min(settings.spectrum_max_hz or fs_hz / 2, fs_hz / 2)
    keep = f <= top
    db = 20 * np.log10(np.maximum(sxx[keep], 1e-12) * 2)  # peak amplitude, as amplitude_spectrum
    fig, axes = _figure(settings, 2, height_per_row=2.8, sharex=True, height_ratios=[2, 1])
    ax0, ax1 = axes[:, 0]
    vmax = float(db.max())
    mesh = ax0.pcolormesh(t, f[keep], db, shading="auto", cmap="jet", vmin=vmax - 60, vmax=vmax,
                          rasterized=True)
    fig.colorbar(mesh, ax=ax0, label="amplitude (dB re 1 m/s²)")
    bpf = n_blades * speed_hz
    if bpf <= top:
        ax0.axhline(bpf, color="white", ls="--", lw=0.8, label=f"BPF {bpf:.0f} Hz")
        ax0.legend(loc="upper right", fontsize=8)
    ax0.set(title=f"Spectrogram ({nper / fs_hz * 1e3:.1f} ms Hann segments)", ylabel="frequency (Hz)")
    ax1.plot(np.arange(x.size) / fs_hz, x, lw=0.4, color="tab:blue")
    ax1.set(xlabel="time (s)", ylabel="accel. (m/s²)", xlim=(0, x.size / fs_hz))
    fig.colorbar(mesh, ax=ax1).remove()  # same width as the panel above
    return fig


def autocorrelation(x: np.ndarray) -> np.ndarray:
    """Normalised (biased) autocorrelation of ``x`` for lags 0..n-1 (1 at lag 0)."""
    x = np.asarray(x, dtype=np.float64) - np.mean(x)
    r = correlate(x, x, mode="full", method="fft")[x.size - 1:]
    return r / r[0]


def plot_autocorrelation(x: np.ndarray, fs_hz: float, speed_hz: float, settings: FigureSettings) -> Figure:
    """Autocorrelation over ``autocorr_revolutions`` shaft periods, the periods k / f_r marked."""
    r = autocorrelation(x)
    lag = np.arange(r.size) / fs_hz
    hi = min(settings.autocorr_revolutions / speed_hz, lag[-1])
    sel = lag <= hi
    fig, axes = _figure(settings, 1, height_per_row=3.0)
    ax = axes[0, 0]
    ax.plot(lag[sel] * 1e3, r[sel], lw=0.6, color="tab:blue", label="autocorrelation")
    for i, p in enumerate(k / speed_hz for k in range(1, int(settings.autocorr_revolutions) + 1)):
        if p <= hi:
            ax.axvline(p * 1e3, label="shaft periods k/f_r" if i == 0 else None, **MARKER_STYLE["rahmonic"])
    ax.set(title="Autocorrelation of the casing acceleration", xlabel="lag (ms)",
           ylabel="normalised autocorrelation", xlim=(0, hi * 1e3), ylim=(-1.05, 1.05))
    ax.legend(loc="upper right", fontsize=8)
    return fig


def once_per_revolution(t: np.ndarray, x: np.ndarray, v: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Poincare section: x and v interpolated at t0 + k * period (once per revolution)."""
    times = np.arange(t[0], t[-1], period)
    return np.interp(times, t, x), np.interp(times, t, v)


def draw_orbit(ax, x: np.ndarray, y: np.ndarray, unit: str, title: str = "Orbit") -> None:
    ax.plot(x, y, lw=0.5, color="tab:blue")
    ax.set(title=title, xlabel=f"x ({unit})", ylabel=f"y ({unit})")
    ax.set_aspect("equal", adjustable="datalim")


def draw_phase_plane(ax, x: np.ndarray, v: np.ndarray, xunit: str, vunit: str) -> None:
    ax.plot(x, v, lw=0.5, color="tab:blue")
    ax.set(title="Phase plane portrait", xlabel=f"x ({xunit})", ylabel=f"dx/dt ({vunit})")


def draw_poincare(ax, xp: np.ndarray, vp: np.ndarray, xunit: str, vunit: str,
                  like: Any = None) -> None:
    """Once-per-revolution points; with ``like`` (the phase-plane axes) on the same scale, so a
    periodic motion reads as one point rather than as rounding noise blown up."""
    ax.plot(xp, vp, "o", ms=3, color="tab:red", label=f"{xp.size} revolutions")
    ax.set(title="Poincaré map (once per revolution)", xlabel=f"x ({xunit})", ylabel=f"dx/dt ({vunit})")
    if like is not None:
        ax.set(xlim=like.get_xlim(), ylim=like.get_ylim())
    ax.ticklabel_format(useOffset=False)
    ax.legend(loc="upper right", fontsize=8)


def plot_dynamics(disp_m: np.ndarray, fs_hz: float, speed_hz: float, clearance_m: float | None,
                  settings: FigureSettings) -> Figure:
    """Disk motion of a simulated record (Figs 7-8): x, y time series, orbit, phase plane, and
    Poincare map. ``disp_m``: (2, n) disk x, y about static equilibrium (m)."""
    x, y = disp_m[0] * 1e6, disp_m[1] * 1e6  # um
    t = np.arange(x.size) / fs_hz
    v = np.gradient(disp_m[0], 1.0 / fs_hz) * 1e3  # mm/s
    fig, axes = _figure(settings, 2, 2, height_per_row=3.6)
    n_show = min(x.size, int(round(settings.dynamics_revolutions / speed_hz * fs_hz)))
    ax = axes[0, 0]
    ax.plot(t[:n_show] * speed_hz, x[:n_show], lw=0.7, label="x (towards rub block)")
    ax.plot(t[:n_show] * speed_hz, y[:n_show], lw=0.7, label="y (vertical)")
    ax.set(title="Disk displacement", xlabel="shaft revolutions", ylabel="displacement (µm)")
    ax.legend(loc="upper right", fontsize=8)
    title = "Orbit of the disk (about static equilibrium)"
    if clearance_m is not None:  # contact depends on the casing's motion and tip errors as well
        title += f"\nnominal blade clearance {clearance_m * 1e6:.1f} µm"
    draw_orbit(axes[0, 1], x, y, "µm", title)
    draw_phase_plane(axes[1, 0], x, v, "µm", "mm/s")
    xp, vp = once_per_revolution(t, x, v, 1.0 / speed_hz)
    draw_poincare(axes[1, 1], xp, vp, "µm", "mm/s", like=axes[1, 0])
    return fig


# --- writing ------------------------------------------------------------------------------------

def save_figure(fig: Figure, path: Path, dpi: int) -> None:
    """Render ``fig`` to PNG at ``dpi`` and write it atomically; closes the figure."""
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    save_bytes_atomic(Path(path), buf.getvalue())


# --- inputs -------------------------------------------------------------------------------------

@dataclass
class ReportInput:
    """What a report is drawn from: the signal and its metadata, with where each came from."""

    samples: np.ndarray  # m/s^2
    fs_hz: float
    fs_source: str
    n_blades: int
    speed_hz: float | None
    speed_source: str | None
    title: str
    table: list[tuple[str, str]]
    parameters: dict[str, Any] = field(default_factory=dict)  # dataset row, for re-simulation
    dataset: Any = None


def _fmt(value: Any) -> str:
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return f"{v:.6g}" if math.isfinite(v) else str(v)
    if isinstance(value, (list, tuple, np.ndarray)):
        arr = np.asarray(value, dtype=float)
        return f"{arr.size} values, {arr.min():.3g} .. {arr.max():.3g}" if arr.size else "[]"
    return str(value)


def _positive_or_none(cfg: dict, key: str) -> float | None:
    v = cfg.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ConfigError(f"{key}: must be a number > 0 or null, got {v!r}")
    return float(v)


DATASET_KEY_COLUMNS = ("record_id", "label", "label_id", "contact_fraction", "n_contact_passes", "n_passes",
                       "peak_contact_force_n", "unbalance_grade_mm_s", "eccentricity_m", "blade_clearance_m",
                       "clearance_scale", "friction_coefficient", "contact_stiffness_n_m", "seed", "noise_seed")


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
    table += [(k, _fmt(params[k])) for k in DATASET_KEY_COLUMNS[1:] if k in params]
    return ReportInput(samples=samples, fs_hz=float(row["fs_hz"]), fs_source="dataset",
                       n_blades=int(row["n_blades"]), speed_hz=float(row["speed_hz"]),
                       speed_source="dataset record", title=f"record {rid} ({row['label']})",
                       table=table, parameters=params, dataset=data)


def _file_input(path: Path, cfg: dict) -> ReportInput:
    if cfg.get("record") is not None:
        raise UsageError("record= selects a record of a DATASET directory; input is a file")
    meta = None
    if cfg.get("meta") is not None:
        try:
            metadata = read_metadata(Path(cfg["meta"]))
        except RecordingError as exc:
            raise UsageError(str(exc)) from None
        meta = meta_for(metadata, path)
        if meta is None:
            raise UsageError(f"meta={cfg['meta']}: no row for {path.resolve()} "
                             f"(file cells resolve against the CSV's folder)")
    channel = meta.channel if meta and meta.channel is not None else cfg.get("channel")
    scale = meta.scale if meta else cfg.get("scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, (int, float)):
        raise ConfigError(f"scale: must be a number, got {scale!r}")
    fs_given = meta.fs_hz if meta and meta.fs_hz is not None else _positive_or_none(cfg, "fs_hz")
    try:
        rec = read_recording(path, channel=channel, scale=float(scale), fs_hz=fs_given)
    except RecordingError as exc:
        raise UsageError(str(exc)) from None
    if rec.fs_hz is None:
        raise UsageError(f"{path}: no sampling rate; give fs_hz in the meta= CSV or fs_hz=HZ")
    speed = meta.speed_hz if meta and meta.speed_hz is not None else _positive_or_none(cfg, "speed_hz")
    blades = meta.n_blades if meta else int(cfg.get("n_blades") or DEFAULT_N_BLADES)
    source = "metadata CSV" if meta and meta.speed_hz is not None else ("given (speed_hz=)" if speed else None)
    table = [("source", str(path)), ("format", path.suffix.lower().lstrip(".")),
             ("channel", str(rec.channel) if rec.channel is not None else "(the only one)"),
             ("scale (raw to m/s²)", _fmt(float(scale)))]
    if meta is not None:
        table.append(("metadata CSV", str(cfg["meta"])))
    return ReportInput(samples=rec.samples, fs_hz=float(rec.fs_hz),
                       fs_source={"file": "the file's header", "given": "given"}.get(rec.fs_source, "given"),
                       n_blades=int(blades), speed_hz=speed, speed_source=source, title=path.name, table=table)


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

def resimulate(inp: ReportInput):
    """Re-run the simulator for a DATASET record from its records.parquet row (``RigParams``
    fields, fs_hz, duration_s, noise_seed) and the manifest's transient_s and oversample; returns
    the ``RigBatchResult`` with the disk displacement."""
    from rubdx.datagen.rig import RigParams, rig_params
    from rubdx.datagen.simulate import simulate_rig

    row = inp.parameters
    names = [f.name for f in fields(RigParams)]
    missing = [n for n in names + ["noise_seed", "duration_s"] if n not in row]
    if missing:
        raise DatasetError(f"records.parquet lacks column(s) {missing}; cannot re-simulate the record")
    config = inp.dataset.manifest.get("config", {})
    try:
        params = rig_params({n: row[n] for n in names})
    except ValueError as exc:
        raise DatasetError(f"record {row.get('record_id')}: {exc}") from None
    return simulate_rig([params], fs_hz=float(row["fs_hz"]), duration_s=float(row["duration_s"]),
                        transient_s=float(config.get("transient_s", 0.5)),
                        oversample=int(config.get("oversample", 4)),
                        rngs=[np.random.default_rng(int(row["noise_seed"]))], return_displacement=True)


# --- the page -----------------------------------------------------------------------------------

FIGURE_CAPTIONS = {
    "waveform.png": "Time waveform, and a zoom on a few shaft revolutions around the largest impact "
                    "(paper Figs. 12-13).",
    "spectrum.png": "Amplitude spectrum: overview; blade-passing frequency BPF = N·f_r, its harmonics and "
                    "their ±k·f_r sidebands; low shaft orders 0.5X-3X; zoom on BPF (paper Figs. 12, 14, 15).",
    "cepstrum.png": "Real cepstrum: rahmonics of the shaft period 1/f_r (paper Fig. 16).",
    "spectrogram.png": "Spectrogram over the waveform (paper Figs. 12, 17).",
    "autocorrelation.png": "Autocorrelation, shaft periods marked.",
    DYNAMICS_FILE: "The record re-simulated from its parameters: disk displacement, orbit, phase plane "
                   "portrait and Poincaré map sampled once per revolution (paper Figs. 7-8).",
}


def _table_html(rows: list[tuple[str, str]]) -> str:
    body = "\n".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in rows)
    return f"<table>\n{body}\n</table>"


def render_html(title: str, table: list[tuple[str, str]], notes: list[str], figures: list[str],
                parameters: dict[str, Any] | None = None) -> str:
    """The self-contained report page: metadata table, notes, figures by relative path."""
    style = ("body{font-family:sans-serif;max-width:1000px;margin:1em auto;color:#222}"
             "table{border-collapse:collapse;margin:0.5em 0}th,td{border:1px solid #ccc;padding:2px 8px;"
             "text-align:left;font-size:90%}th{background:#f4f4f4}img{max-width:100%;border:1px solid #ddd}"
             ".note{background:#fff6d6;border-left:4px solid #e0b000;padding:4px 8px;margin:4px 0}"
             "figure{margin:1.2em 0}figcaption{font-size:90%;color:#444}")
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>rubdx report: {html.escape(title)}</title><style>{style}</style></head><body>",
             f"<h1>rubdx report: {html.escape(title)}</h1>", "<h2>Recording</h2>", _table_html(table)]
    parts += [f'<p class="note">{html.escape(n)}</p>' for n in notes]
    if parameters:
        rows = [(k, _fmt(v)) for k, v in parameters.items()]
        parts += ["<details><summary>All record parameters (records.parquet row)</summary>",
                  _table_html(rows), "</details>"]
    parts.append("<h2>Figures</h2>")
    for name in figures:
        parts.append(f'<figure><img src="{html.escape(name)}" alt="{html.escape(name)}">'
                     f"<figcaption>{html.escape(FIGURE_CAPTIONS.get(name, name))}</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def _signal_rows(x: np.ndarray, fs_hz: float) -> list[tuple[str, str]]:
    rms = float(np.sqrt(np.mean((x - x.mean()) ** 2)))
    peak = float(np.max(np.abs(x - x.mean())))
    kurt = float(np.mean((x - x.mean()) ** 4) / rms**4) if rms > 0 else float("nan")
    return [("samples", str(x.size)), ("duration (s)", _fmt(x.size / fs_hz)), ("RMS (m/s²)", _fmt(rms)),
            ("peak (m/s²)", _fmt(peak)), ("crest factor", _fmt(peak / rms if rms else float("nan"))),
            ("kurtosis", _fmt(kurt))]


@dataclass(frozen=True)
class SpeedReading:
    """A speed read from the signal (Hz), the estimator that read it, and a note on its quality."""

    speed_hz: float
    method: str
    detail: str


def speed_from_signal(x: np.ndarray, fs_hz: float, low_hz: float, high_hz: float) -> SpeedReading | None:
    """Shaft speed (Hz) estimated from the signal in [low_hz, high_hz] by the harmonic comb of
    ``features.speed.estimate_speed_hz``; None when the record is too short or shows no line."""
    from rubdx.features.speed import estimate_speed_hz

    try:
        speed = float(estimate_speed_hz(x, fs_hz, low_hz=low_hz, high_hz=high_hz)[0])
    except ValueError:
        return None
    if not np.isfinite(speed):
        return None
    return SpeedReading(speed, "harmonic comb", "rubdx.features.speed.estimate_speed_hz")


def _speed(inp: ReportInput, settings: FigureSettings, notes: list[str]) -> tuple[float, list[tuple[str, str]]]:
    """The shaft speed to draw with (Hz), and the table rows saying where it came from."""
    lo, hi = settings.speed_search_hz
    est = speed_from_signal(inp.samples, inp.fs_hz, lo, hi)
    est_text = "none found" if est is None else (
        f"{est.speed_hz:.5g} Hz by {est.method}{'; ' + est.detail if est.detail else ''}")
    if inp.speed_hz is not None:
        rows = [("speed (Hz)", f"{inp.speed_hz:.6g} ({inp.speed_source})"),
                ("speed estimated from the signal, for comparison", est_text)]
        return inp.speed_hz, rows
    if est is None:
        raise UsageError(f"{inp.title}: no speed given and none could be estimated (no spectral lines in "
                         f"{lo:g}-{hi:g} Hz); give speed_hz in the meta= CSV or speed_hz=HZ")
    notes.append(f"The shaft speed was not given: it is ESTIMATED from the signal, {est_text}. "
                 "Markers and zoom windows rest on this estimate.")
    return est.speed_hz, [("speed (Hz)", f"{est.speed_hz:.6g} (estimated)")]


def prediction_rows(model, inp: ReportInput, speed: float, cfg: dict, notes: list[str]) -> list[tuple[str, str]]:
    """The model's label, class probabilities and out-of-domain flags for this signal, as table
    rows (the same preparation and aggregation as ``rubdx predict``)."""
    from rubdx.classes import CLASSES
    from rubdx.commands.predict import margins
    from rubdx.models.predict import Prepared, classify, fit_to_model

    source = inp.speed_source or "estimated"
    prep = fit_to_model(Prepared(file=inp.title, speed_hz=speed, speed_source=source, n_blades=inp.n_blades),
                        inp.samples, inp.fs_hz, model.domain)
    row = classify(model, [prep], margins(cfg)).iloc[0]
    rows = [("model", str(cfg["model"]))]
    if row["status"] != "ok":
        notes.append(f"The model could not classify this signal: {row['error']}")
        return rows + [("predicted class", "none (see notes)")]
    rows.append(("predicted class", f"{row['label']} ({int(row['n_windows'])} window(s), speed {source})"))
    rows += [(f"p({c})", f"{row[f'p_{c}']:.4f}") for c in CLASSES]
    if row["out_of_domain"]:
        notes.append(f"Outside the model's training domain: {row['out_of_domain']}. Do not trust the label.")
    rows.append(("outside the training domain", row["out_of_domain"] or "no"))
    return rows


def report(cfg: dict) -> Path:
    """Draw the report that ``cfg`` describes (conf/report.yaml); return the index.html path."""
    out = cfg.get("out")
    if out in (None, "", "???"):
        raise UsageError("out: give the output directory, e.g. out=reports/rec1")
    out = Path(str(out))
    if out.exists() and not out.is_dir():
        raise UsageError(f"out={out} exists and is not a directory")
    settings = FigureSettings.from_config(cfg.get("figures"))
    inp = load_input(cfg)
    x = inp.samples
    if x.size < MIN_REPORT_SAMPLES:
        raise UsageError(f"{inp.title}: {x.size} samples; a report needs at least {MIN_REPORT_SAMPLES}")
    notes: list[str] = []
    model = None
    if cfg.get("model") is not None:  # loaded before any figure is drawn: a bad URI fails at once
        from rubdx.models.loading import load_model

        model = load_model(str(cfg["model"]), cfg.get("tracking_uri"))
    speed, speed_rows = _speed(inp, settings, notes)
    bpf = inp.n_blades * speed
    table = inp.table + [("sampling rate (Hz)", f"{inp.fs_hz:.6g} ({inp.fs_source})")] + speed_rows + [
        ("speed (rpm)", _fmt(speed * 60)), ("blades", str(inp.n_blades)),
        ("blade-passing frequency BPF (Hz)", _fmt(bpf))] + _signal_rows(x, inp.fs_hz)
    if bpf > inp.fs_hz / 2:
        notes.append(f"BPF {bpf:.0f} Hz lies above the Nyquist frequency {inp.fs_hz / 2:.0f} Hz: not visible.")
    if x.size / inp.fs_hz * speed < 2:
        notes.append("The record holds fewer than two shaft revolutions; revolution-based figures are short.")
    out.mkdir(parents=True, exist_ok=True)
    dpi = settings.dpi
    save_figure(plot_waveform(x, inp.fs_hz, speed, settings), out / "waveform.png", dpi)
    save_figure(plot_spectrum(x, inp.fs_hz, speed, inp.n_blades, settings)[0], out / "spectrum.png", dpi)
    save_figure(plot_cepstrum(x, inp.fs_hz, speed, inp.n_blades, settings)[0], out / "cepstrum.png", dpi)
    save_figure(plot_spectrogram(x, inp.fs_hz, speed, inp.n_blades, settings), out / "spectrogram.png", dpi)
    save_figure(plot_autocorrelation(x, inp.fs_hz, speed, settings), out / "autocorrelation.png", dpi)
    figures = list(FIGURE_FILES)
    if inp.dataset is not None:
        res = resimulate(inp)
        diff = float(np.max(np.abs(res.acceleration_m_s2[0].astype(np.float64) - x)))
        scale = float(np.max(np.abs(x))) or 1.0
        table.append(("re-simulation vs stored signal, max |difference| (m/s²)", f"{diff:.3g}"))
        table.append(("re-simulated contact_fraction", _fmt(float(res.contact_fraction[0]))))
        if diff > 1e-4 * scale:
            notes.append(f"The re-simulated signal differs from the stored one (max {diff:.3g} m/s²); the "
                         "dataset was made by another simulator version. Dynamics shown are the re-simulation's.")
        fig = plot_dynamics(res.displacement_m[0], inp.fs_hz, speed,
                            inp.parameters.get("blade_clearance_m"), settings)
        save_figure(fig, out / DYNAMICS_FILE, dpi)
        figures.append(DYNAMICS_FILE)
    if model is not None:
        table += prediction_rows(model, inp, speed, cfg, notes)
    page = render_html(inp.title, table, notes, figures, inp.parameters or None)
    index = out / "index.html"
    save_text_atomic(index, page)
    print(index)
    return index
