"""The paper's Jeffcott rub model: Eq. (7) without rub, fractional orders with rub (Fig. 7, 8)."""
from __future__ import annotations

import numpy as np
import pytest

from rubdx.datagen.jeffcott import (JeffcottDimensional, JeffcottParams, integrate_dimensional,
                              simulate_jeffcott, steady_state_amplitude_phase)
from tests.conftest import load_conf


def _preset(name: str) -> tuple[JeffcottParams, dict]:
    cfg = load_conf("jeffcott", name)
    run = {k: cfg.pop(k) for k in ("n_revs", "keep_revs", "steps_per_rev")}
    return JeffcottParams(**cfg), run


def _fit_1x(tau: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """Least-squares A, phi of x = A cos(tau + phi) + c."""
    m = np.column_stack([np.cos(tau), np.sin(tau), np.ones_like(tau)])
    a, b, _ = np.linalg.lstsq(m, x, rcond=None)[0]
    return float(np.hypot(a, b)), float(np.arctan2(-b, a))


def non_integer_order_share(x: np.ndarray, steps_per_rev: int, tol: float = 0.03) -> float:
    """Share of the AC spectral energy farther than ``tol`` orders from any integer order."""
    x = x - x.mean()
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size))) ** 2
    orders = np.fft.rfftfreq(x.size, d=1.0 / steps_per_rev)
    near = np.abs(orders - np.round(orders)) < tol
    return float(spec[~near].sum() / spec.sum())


@pytest.mark.parametrize("speed_ratio", [0.5, 0.9, 1.39, 2.5, 6.0])
def test_no_rub_steady_state_matches_eq7(speed_ratio: float) -> None:
    params = JeffcottParams(speed_ratio=speed_ratio, rho=0.05, d=0.018, xi=0.0, beta=0.3)
    # start at rest: the transient has to die out by itself (decay rate d / beta per radian)
    run = simulate_jeffcott(params, n_revs=400, keep_revs=50, steps_per_rev=150, y0=(0, 0, 0, 0))
    amp, phase = steady_state_amplitude_phase(params)
    assert run.states[:, :2].max() < 1.0  # no contact anywhere
    fit_amp, fit_phase = _fit_1x(run.tau, run.x)
    assert fit_amp == pytest.approx(amp, rel=0.01)
    assert fit_phase == pytest.approx(phase, rel=0.01, abs=1e-3)
    # y lags x by a quarter turn for the circular whirl of Eq. (6)
    fit_amp_y, fit_phase_y = _fit_1x(run.tau, run.y)
    assert fit_amp_y == pytest.approx(amp, rel=0.01)
    assert np.angle(np.exp(1j * (fit_phase_y - fit_phase + np.pi / 2))) == pytest.approx(0, abs=0.01)


def test_eq7_phase_passes_minus_half_pi_at_the_critical_speed() -> None:
    below = steady_state_amplitude_phase(JeffcottParams(speed_ratio=0.9, rho=0.1, d=0.02, xi=0, beta=0.3))[1]
    at = steady_state_amplitude_phase(JeffcottParams(speed_ratio=1.0, rho=0.1, d=0.02, xi=0, beta=0.3))[1]
    above = steady_state_amplitude_phase(JeffcottParams(speed_ratio=1.39, rho=0.1, d=0.02, xi=0, beta=0.3))[1]
    assert -np.pi / 2 < below < 0
    assert at == pytest.approx(-np.pi / 2)
    assert -np.pi < above < -np.pi / 2


def test_dimensional_and_dimensionless_forms_agree_with_rub() -> None:
    """Eq. (1) in SI and Eq. (4) give the same orbit once scaled by delta and tau = omega t."""
    dim = JeffcottDimensional(
        mass_kg=6.0, shaft_stiffness_x_n_m=1.47e5, shaft_stiffness_y_n_m=1.47e5,
        shaft_damping_n_s_m=300.0, casing_stiffness_n_m=1.6e6, casing_damping_n_s_m=50.0,
        clearance_m=1e-4, eccentricity_m=1.3e-4, speed_rad_s=2 * np.pi * 100, friction=0.1,
        rotor_radius_m=1e-4, gravity_m_s2=9.81)
    nd = dim.dimensionless()
    run = simulate_jeffcott(nd, n_revs=30, keep_revs=30, steps_per_rev=400, y0=(0.0, 0.0, 0.0, 0.0))
    w = dim.speed_rad_s
    h = 2 * np.pi / 400 / w
    states = integrate_dimensional(np.zeros(4), 0.0, h, 30 * 400, dim.vector(), np.zeros(1))
    assert np.abs(run.states[:, :2]).max() > 1.0  # it does rub
    np.testing.assert_allclose(states[:, 0] / dim.clearance_m, run.x, atol=2e-6 * np.abs(run.x).max())
    np.testing.assert_allclose(states[:, 1] / dim.clearance_m, run.y, atol=2e-6 * np.abs(run.y).max())


def test_paper_fig8_rub_has_fractional_components_fig7_has_none() -> None:
    p8, run8 = _preset("paper_fig8")
    r8 = simulate_jeffcott(p8, **run8)
    p7, run7 = _preset("paper_fig7")
    r7 = simulate_jeffcott(p7, **run7)
    radius8 = np.hypot(r8.x, r8.y)
    assert radius8.max() > 1.0  # contact at Omega = 15.9
    assert np.hypot(r7.x, r7.y).max() < 1.0  # none at Omega = 1.39
    share8 = non_integer_order_share(r8.x, r8.steps_per_rev)
    share7 = non_integer_order_share(r7.x, r7.steps_per_rev)
    assert share8 > 0.05
    assert share7 < 1e-6
    # 1X remains a visible line of the rub response (the paper's "fundamental vibration (1X)")
    spec = np.abs(np.fft.rfft((r8.x - r8.x.mean()) * np.hanning(r8.x.size)))
    orders = np.fft.rfftfreq(r8.x.size, d=1.0 / r8.steps_per_rev)
    one_x = spec[np.argmin(np.abs(orders - 1.0))]
    assert one_x > 10 * np.median(spec[(orders > 0.05) & (orders < 3)])


def test_rub_response_converges_with_the_step() -> None:
    p8, run8 = _preset("paper_fig8")
    coarse = simulate_jeffcott(p8, **run8)
    fine = simulate_jeffcott(p8, n_revs=run8["n_revs"], keep_revs=run8["keep_revs"], steps_per_rev=300)
    assert non_integer_order_share(fine.x, 300) == pytest.approx(non_integer_order_share(coarse.x, 150), rel=0.05)


def test_invalid_parameters_are_refused_by_name() -> None:
    with pytest.raises(ValueError, match="beta"):
        JeffcottParams(speed_ratio=1.0, rho=0.1, d=0.01, xi=0.0, beta=-1.0)
    with pytest.raises(ValueError, match="rho"):
        JeffcottParams(speed_ratio=1.0, rho=float("nan"), d=0.01, xi=0.0, beta=0.3)
