"""Regenerate the paper's figures into docs/figures/ (small PNGs, each under 150 kB).

- Fig. 7: the Jeffcott rotor without rub (conf/jeffcott/paper_fig7.yaml, Omega = 1.39): time
  series, orbit, phase plane, spectrum in shaft orders, Poincare map, autocorrelation.
- Fig. 8: the same rotor with rub (conf/jeffcott/paper_fig8.yaml, Omega = 15.9).
- Figs. 12-17: the rig's casing acceleration at 35 Hz, 12 blades, light rub (the default
  conf/rig/paper_rig.yaml), drawn by the ``rubdx report`` figure functions
  (``rubdx.report.figures``), and Figs. 7-8's orbit / phase plane / Poincare map for the rig's disk.

Run from the repository root:
    .venv/bin/python benchmarks/paper_figures.py [--out docs/figures] [--duration 1.0]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rubdx.datagen.jeffcott import JeffcottParams, simulate_jeffcott  # noqa: E402
from rubdx.datagen.rig import rig_params  # noqa: E402
from rubdx.datagen.simulate import simulate_rig  # noqa: E402
from rubdx.features.spectral import amplitude_spectrum  # noqa: E402
from rubdx.atomic import save_bytes_atomic  # noqa: E402
from rubdx.report import figures as fg  # noqa: E402

RUN_KEYS = ("n_revs", "keep_revs", "steps_per_rev")
MAX_BYTES = 150_000


def jeffcott_figure(name: str, title: str, settings: fg.FigureSettings):
    """The six panels of the paper's Figs. 7-8 for the Jeffcott preset ``conf/jeffcott/NAME``."""
    cfg = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "jeffcott" / f"{name}.yaml"))
    run_cfg = {k: cfg.pop(k) for k in RUN_KEYS}
    params = JeffcottParams(**cfg)
    run = simulate_jeffcott(params, **run_cfg)
    spr = run.steps_per_rev
    x, y, vx = run.x, run.y, run.states[:, 2]
    revs = run.tau / (2 * np.pi)
    fig, axes = fg.figure_grid(settings, 2, 3, height_per_row=3.3)
    ax = axes[0, 0]
    show = slice(0, 20 * spr)
    ax.plot(revs[show], x[show], lw=0.8)
    ax.set(title="Time series (20 periods)", xlabel="shaft revolutions τ/2π", ylabel="x / δ")
    fg.draw_orbit(axes[0, 1], x[::2], y[::2], "δ", "Orbit")
    circle = np.linspace(0, 2 * np.pi, 361)
    axes[0, 1].plot(np.cos(circle), np.sin(circle), "r--", lw=0.8, label="clearance ν = 1")
    axes[0, 1].legend(loc="upper right", fontsize=7)
    fg.draw_phase_plane(axes[0, 2], x[::2], vx[::2], "δ", "δ per rad")
    axes[0, 2].set_ylabel("dx/dτ (δ/rad)")
    orders, spec = amplitude_spectrum(x, float(spr))  # sampled spr times per revolution: Hz -> orders
    keep = orders <= 4.0
    ax = axes[1, 0]
    ax.plot(orders[keep], spec[keep], lw=0.8)
    ax.set(title="Spectrum in shaft orders", xlabel="order (frequency / shaft frequency)",
           ylabel="amplitude (δ)", xlim=(0, 4))
    xp, vp = x[::spr], vx[::spr]
    fg.draw_poincare(axes[1, 1], xp, vp, "δ", "δ/rad", like=axes[0, 2])
    axes[1, 1].set_ylabel("dx/dτ (δ/rad)")
    r = fg.autocorrelation(x)
    lag = np.arange(r.size) / spr
    sel = lag <= 10
    ax = axes[1, 2]
    ax.plot(lag[sel], r[sel], lw=0.8)
    ax.set(title="Autocorrelation", xlabel="lag (shaft revolutions)", ylabel="normalised", ylim=(-1.05, 1.05))
    fig.suptitle(f"{title}: Ω = {params.speed_ratio:g}, ρ = {params.rho:g} "
                 f"(max radius {np.hypot(x, y).max():.2f} δ)")
    return fig


def rig_figures(settings: fg.FigureSettings, duration_s: float) -> dict:
    """The report figures of the default rig record (35 Hz, 12 blades, light rub)."""
    cfg = OmegaConf.to_container(OmegaConf.load(ROOT / "conf" / "rig" / "paper_rig.yaml"))
    params = rig_params(cfg)
    fs = 20480.0
    res = simulate_rig([params], fs_hz=fs, duration_s=duration_s, transient_s=0.5, oversample=4,
                       rngs=[np.random.default_rng(1988)], return_displacement=True)
    x = res.acceleration_m_s2[0].astype(np.float64)
    f_r, n = params.speed_hz, params.n_blades
    print(f"rig record: {f_r} Hz, {n} blades, contact in {res.contact_fraction[0]:.0%} of the blade passes")
    return {
        "rig_waveform.png": fg.plot_waveform(x, fs, f_r, settings),
        "rig_spectrum.png": fg.plot_spectrum(x, fs, f_r, n, settings)[0],
        "rig_cepstrum.png": fg.plot_cepstrum(x, fs, f_r, n, settings)[0],
        "rig_spectrogram.png": fg.plot_spectrogram(x, fs, f_r, n, settings),
        "rig_dynamics.png": fg.plot_dynamics(res.displacement_m[0], fs, f_r, params.blade_clearance_m, settings),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    ap.add_argument("--duration", type=float, default=1.0, help="rig record length, s")
    ap.add_argument("--dpi", type=int, default=80)
    args = ap.parse_args(argv)
    settings = fg.FigureSettings(dpi=args.dpi, width_in=10.0, spectrum_max_hz=6000.0)
    figures = {
        "fig7_jeffcott_no_rub.png": jeffcott_figure("paper_fig7", "Fig. 7, Jeffcott rotor without rub", settings),
        "fig8_jeffcott_rub.png": jeffcott_figure("paper_fig8", "Fig. 8, Jeffcott rotor with rub", settings),
    }
    figures.update(rig_figures(settings, args.duration))
    for name, fig in figures.items():
        path = args.out / name
        data, dpi = png_within_budget(fig, args.dpi)
        save_bytes_atomic(path, data)
        print(f"{path}: {len(data) / 1000:.0f} kB at {dpi} dpi")


def png_within_budget(fig, dpi: int) -> tuple[bytes, int]:
    """PNG bytes of ``fig`` at ``dpi``, or at a lower dpi (down to 60) when over MAX_BYTES."""
    import io

    import matplotlib.pyplot as plt

    try:
        for d in [dpi] + [v for v in (72, 66, 60) if v < dpi]:
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=d)
            if buf.tell() <= MAX_BYTES:
                return buf.getvalue(), d
    finally:
        plt.close(fig)
    raise SystemExit(f"figure over the {MAX_BYTES} byte budget even at 60 dpi")

if __name__ == "__main__":
    main()
