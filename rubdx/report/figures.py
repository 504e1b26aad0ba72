"""The paper's figures as pure functions: a signal (m/s^2 at fs_hz, Hz) and ``FigureSettings`` in,
a matplotlib ``Figure`` out; nothing is read or written here (docs/contract.md, "Command line").

| function              | what (paper figure)                                                        |
|-----------------------|----------------------------------------------------------------------------|
| plot_waveform         | time waveform, zoom on a few shaft revolutions around the largest impact (Figs 12-13) |
| plot_spectrum         | amplitude spectrum, BPF harmonics with +-k f_r sidebands, low orders, BPF zoom (Figs 12, 14, 15) |
| plot_cepstrum         | real cepstrum with the rahmonics k / f_r of the shaft period (Fig 16)      |
| plot_spectrogram      | spectrogram over the waveform (Figs 12, 17)                                |
| plot_autocorrelation  | normalised autocorrelation with the shaft periods marked                   |
| plot_dynamics         | a simulated disk's displacement, orbit, phase plane, Poincare map (Figs 7-8) |

``benchmarks/paper_figures.py`` draws docs/figures/ with these; ``rubdx.commands.report`` draws
one recording's report with them.
"""
from __future__ import annotations

import io
import math
from dataclasses import dataclass, field, fields
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from scipy.signal import correlate, spectrogram  # noqa: E402

from rubdx.errors import ConfigError  # noqa: E402
from rubdx.features.spectral import amplitude_spectrum, real_cepstrum  # noqa: E402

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
    """Figure options (``figures:`` in conf/apply/report.yaml): dpi, width (inches), zoom and lag
    lengths in shaft revolutions, spectrum spans in shaft orders or Hz, STFT window in s,
    ``speed_search_hz`` the (low, high) Hz range a missing speed is searched in without a model."""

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
        """The settings of a ``figures:`` mapping; ``ConfigError`` naming the key on a bad value."""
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
        """Blade-passing frequency n_blades * f_r (Hz)."""
        return self.n_blades * self.speed_hz

    def all_hz(self) -> list[float]:
        """Every marked frequency (Hz)."""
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

def figure_grid(settings: FigureSettings, rows: int, cols: int = 1, height_per_row: float = 2.6,
                **kwargs: Any) -> tuple[Figure, np.ndarray]:
    """A constrained-layout figure ``settings.width_in`` wide with a (rows, cols) array of axes;
    ``height_per_row`` in inches."""
    fig, axes = plt.subplots(rows, cols, figsize=(settings.width_in, height_per_row * rows),
                             layout="constrained", squeeze=False, **kwargs)
    return fig, axes


def _vlines(ax: Axes, items: list[tuple[str, float]], style: str, legend: str) -> None:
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
    """Full time waveform (m/s^2 against s) and a zoom on ``zoom_revolutions`` shaft revolutions
    around the largest impact (ms), revolutions marked (Figs 12-13)."""
    t = np.arange(x.size) / fs_hz
    fig, axes = figure_grid(settings, 2, height_per_row=2.8)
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


def _spectrum_panel(ax: Axes, freqs: np.ndarray, spec: np.ndarray, lo: float, hi: float, title: str,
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
    fig, axes = figure_grid(settings, 2, 2, height_per_row=3.2)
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
    fig, axes = figure_grid(settings, 1, height_per_row=3.4)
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
    fig, axes = figure_grid(settings, 2, height_per_row=2.8, sharex=True, height_ratios=[2, 1])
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
    """Autocorrelation over ``autocorr_revolutions`` shaft periods (lag in ms), the periods k / f_r
    marked: the impacts' once-per-revolution repetition."""
    r = autocorrelation(x)
    lag = np.arange(r.size) / fs_hz
    hi = min(settings.autocorr_revolutions / speed_hz, lag[-1])
    sel = lag <= hi
    fig, axes = figure_grid(settings, 1, height_per_row=3.0)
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


def draw_orbit(ax: Axes, x: np.ndarray, y: np.ndarray, unit: str, title: str = "Orbit") -> None:
    """Orbit y against x on equal axes, both in ``unit`` (Figs 7-8)."""
    ax.plot(x, y, lw=0.5, color="tab:blue")
    ax.set(title=title, xlabel=f"x ({unit})", ylabel=f"y ({unit})")
    ax.set_aspect("equal", adjustable="datalim")


def draw_phase_plane(ax: Axes, x: np.ndarray, v: np.ndarray, xunit: str, vunit: str) -> None:
    """Phase plane portrait dx/dt against x (Figs 7-8)."""
    ax.plot(x, v, lw=0.5, color="tab:blue")
    ax.set(title="Phase plane portrait", xlabel=f"x ({xunit})", ylabel=f"dx/dt ({vunit})")


def draw_poincare(ax: Axes, xp: np.ndarray, vp: np.ndarray, xunit: str, vunit: str,
                  like: Axes | None = None) -> None:
    """Poincare map, the once-per-revolution points (Figs 7-8); with ``like`` (the phase-plane axes) on the same scale, so a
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
    fig, axes = figure_grid(settings, 2, 2, height_per_row=3.6)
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


def figure_png(fig: Figure, dpi: int) -> bytes:
    """``fig`` rendered to PNG bytes at ``dpi`` (dots per inch); closes the figure."""
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return buf.getvalue()
