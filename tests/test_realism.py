"""Simulator realism (issue 13): a preloaded bearing that does not rattle, credible rubs, labels
over whole revolutions, transients that have decayed."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import kurtosis

from rubdx.classes import label_of
from rubdx.datagen.bearing import bearing_force
from rubdx.datagen.draw import DrawSpec, draw_record
from rubdx.datagen.rig import (EDGE_TAPER_FRACTION, I_AP, I_APC, I_APS, I_BCL, I_BROWS, I_BZ, I_KN,
                               parameter_vector, rig_params, static_equilibrium)
from rubdx.datagen.simulate import simulate_rig
from rubdx.features.spectral import amplitude_spectrum, band_max, band_median

FS = 20480.0
CRITICAL_HZ = 24.8  # first lateral mode of the rig (paper Table 2: 24.786 Hz)
TABLE1_BEARING_STIFFNESS_N_M = 7e8  # paper Table 1
BPFO_COMB_FACTOR = 10.0  # a BPFO +- k f_r line this many times the median floor stands out (measured: at most
# 5.2x at 0.5 um preload, 1.7x at 2 um; the former loose bearing made 0.06-0.1 m/s^2 lines, >1000x this floor)
NO_CONTACT_M = 0.1  # a blade clearance no orbit reaches, even at the critical with G40


def _bpfo_hz(p) -> float:
    d, pitch_r = p.bearing_ball_diameter_m, p.bearing_pitch_radius_m
    cage = 0.5 * (1 - d * math.cos(math.radians(p.bearing_contact_angle_deg)) / (2 * pitch_r))
    return p.bearing_balls_per_row * cage * (1 - p.bearing_cage_slip) * p.speed_hz


@pytest.mark.parametrize("preload_m", [0.5e-6, 2e-6])
def test_g40_at_the_critical_without_contact_is_not_impulsive_and_has_no_bpfo_comb(rig_cfg, preload_m) -> None:
    """The former loose bearing rattled here (kurtosis up to 64) and carried an outer-race comb.
    Background and mains are off so that the comb is judged against the sensor's own floor."""
    p = rig_params(rig_cfg, speed_hz=CRITICAL_HZ, unbalance_grade_mm_s=40.0, blade_clearance_m=NO_CONTACT_M,
                   bearing_clearance_m=-preload_m, background_rms_m_s2=0.0, mains_line_m_s2=0.0)
    r = simulate_rig([p], fs_hz=FS, duration_s=1.0, rngs=[np.random.default_rng(0)])
    assert r.contact_fraction[0] == 0 and not r.bearing_unloaded[0]
    x = r.acceleration_m_s2[0]
    assert kurtosis(x) < 3.0
    f, a = amplitude_spectrum(x, FS)
    floor = band_median(f, a, 60.0, 600.0)
    bpfo = _bpfo_hz(p)
    for k in range(-2, 3):
        assert band_max(f, a, bpfo + k * p.speed_hz, 1.0) < BPFO_COMB_FACTOR * floor, k
    assert band_max(f, a, p.speed_hz, 1.0) > 100 * floor  # the 1X of the unbalance is there


@pytest.mark.parametrize("preload_m", [0.5e-6, 1e-6, 2e-6])
def test_preloaded_bearing_stiffness_is_of_the_order_of_table_1(rig_cfg, preload_m) -> None:
    """Horizontal stiffness dFx/dx of the Hertz bearing (Table 3's K_n, 2 x 12 balls) at static
    equilibrium. Table 1's 7e8 N/m is the paper's FE (COMBIN14) support stiffness, used as is for the
    ring-pedestal link; the Hertz contacts in series give 1.7-3.5e8 N/m at 0.5-2 um of preload
    (Harris: k ~ 1.5 K_n delta^0.5 per ball), i.e. 0.25-0.5 of Table 1, and about 3-6x the
    unpreloaded bearing's 6e7 N/m under the rotor weight."""
    p = rig_params(rig_cfg, bearing_clearance_m=-preload_m)
    q = static_equilibrium(p)
    v = parameter_vector(p)
    dy, h = q[5] - q[7], 1e-9

    def fx(dx):
        return bearing_force(dx, dy, 0.0, 0.0, 0.0, v[I_KN], v[I_APC], v[I_APS], v[I_AP], v[I_BCL],
                             v[I_BZ], v[I_BROWS], 0.0)[0]

    k = -(fx(h) - fx(-h)) / (2 * h)
    assert 0.2 * TABLE1_BEARING_STIFFNESS_N_M < k < 1.0 * TABLE1_BEARING_STIFFNESS_N_M
    loose = rig_params(rig_cfg, bearing_clearance_m=0.0)
    assert static_equilibrium(loose)[5] < q[5]  # the preloaded ring sinks less under the weight


def test_static_equilibrium_takes_a_preload_and_a_play(rig_cfg) -> None:
    for c in (-2e-6, -1e-7, 0.0, 5e-6):
        q = static_equilibrium(rig_params(rig_cfg, bearing_clearance_m=c))
        assert np.isfinite(q).all() and q[5] - q[7] < 0


def _generate_spec(tmp_path) -> DrawSpec:
    from rubdx.commands.cli import compose
    from rubdx.datagen.generate import GenerateSpec

    return GenerateSpec.from_config(compose("generate", [f"out={tmp_path / 'unused'}"])).draw


def test_severe_rubs_stay_under_the_interference_cap(tmp_path) -> None:
    spec = _generate_spec(tmp_path)
    draws = []
    for index in range(3, 400, 4):  # severe_rub indices
        for attempt in range(20):
            d = draw_record(spec, 0, index, attempt)
            if d.feasible:
                draws.append(d)
                break
        if len(draws) == 4:
            break
    r = simulate_rig([d.params for d in draws], fs_hz=FS, duration_s=0.25,
                     rngs=[np.random.default_rng(d.noise_seed) for d in draws])
    cap = spec.interference_cap_m
    assert (r.contact_fraction > 0).all()
    assert (r.max_interference_m <= cap).all(), r.max_interference_m
    for d in draws:  # the blade's penetration ends well inside the block's flat (untapered) face
        p = d.params
        flat = math.radians(p.block_half_width_deg) * (1 - EDGE_TAPER_FRACTION)
        assert cap < p.blade_tip_radius_m * (1 - math.cos(flat)) - max(p.tip_errors_m)
        assert d.params.blade_clearance_m >= -cap
    assert not r.bearing_unloaded.any()


def test_steady_rub_on_6_of_12_blades_is_exactly_half_and_light(rig_cfg) -> None:
    """Six long blades touch every revolution, six short ones never: over the record's whole
    revolutions (17 of 17.85) the fraction is exactly 0.5, whatever the partial revolution does."""
    tips = tuple(40e-6 if k % 2 == 0 else -40e-6 for k in range(12))
    p = rig_params(rig_cfg, tip_errors_m=tips, blade_clearance_m=20e-6, unbalance_grade_mm_s=0.4,
                   speed_hz=35.0)
    r = simulate_rig([p], fs_hz=FS, duration_s=0.51, rngs=[np.random.default_rng(0)])
    assert r.n_revolutions[0] == 17 and r.n_passes[0] == 12 * 17
    assert r.contact_fraction[0] == 0.5
    assert r.blades_in_contact[0] == 6
    assert label_of(r.contact_fraction[0], p.unbalance_grade_mm_s) == "light_rub"
    assert 0 < r.max_interference_m[0] < 40e-6 and r.rub_work_j_per_rev[0] > 0


def test_doubling_the_discarded_transient_changes_rms_and_peak_force_by_under_2_percent(rig_cfg) -> None:
    """A light rub on the least-damped rotor drawn (zeta = 0.02). The record holds whole revolutions
    (35 at 35 Hz): an RMS over a partial revolution would depend on where the window starts."""
    p = rig_params(rig_cfg, shaft_damping_ratio=0.02)
    runs = [simulate_rig([p], fs_hz=FS, duration_s=1.0, rngs=[np.random.default_rng(3)],
                         transient_time_constants=n_tau) for n_tau in (5.0, 10.0)]
    assert runs[1].transient_s[0] == pytest.approx(2 * runs[0].transient_s[0], rel=0.01)
    rms = [np.sqrt(np.mean(r.acceleration_m_s2[0].astype(np.float64) ** 2)) for r in runs]
    peak = [r.peak_contact_force_n[0] for r in runs]
    assert runs[0].contact_fraction[0] > 0
    assert rms[1] == pytest.approx(rms[0], rel=0.02)
    assert peak[1] == pytest.approx(peak[0], rel=0.02)


def test_speed_fluctuation_keeps_the_mean_speed_and_the_pass_count(rig_cfg) -> None:
    p = rig_params(rig_cfg, speed_fluctuation_frac=0.003, speed_fluctuation_hz=0.7, blade_clearance_m=NO_CONTACT_M)
    r = simulate_rig([p], fs_hz=FS, duration_s=1.0, return_displacement=True)
    assert r.n_revolutions[0] == 35 and r.n_passes[0] == 420
    x, y = r.displacement_m[0]
    turns = np.unwrap(np.arctan2(y, x))
    assert (turns[-1] - turns[0]) / (2 * np.pi) == pytest.approx(35.0 * (1 - 1 / FS), abs=0.05)


def test_the_aerodynamic_blade_pass_tone_is_locked_to_the_blades_and_draws_nothing(rig_cfg) -> None:
    """``aero_bpf_m_s2`` (datagen/sensor.py): a healthy record with the tone is the same record
    without it plus A cos(N (theta_0 + theta(t))), theta following the speed's wander; nothing else
    moves (no random draw), so a rig without the tone keeps its bytes. Its line stands at N f_r."""
    from rubdx.datagen.rig import base_speed_rad_s

    base = dict(speed_hz=31.0, unbalance_grade_mm_s=1.0, blade_clearance_m=NO_CONTACT_M, speed_fluctuation_frac=0.002)
    quiet = simulate_rig([rig_params(rig_cfg, **base)], fs_hz=FS, duration_s=0.5, rngs=[np.random.default_rng(4)])
    amp = 0.03
    p = rig_params(rig_cfg, **base, aero_bpf_m_s2=amp)
    loud = simulate_rig([p], fs_hz=FS, duration_s=0.5, rngs=[np.random.default_rng(4)])
    assert loud.contact_fraction[0] == 0 == quiet.contact_fraction[0]
    tone = loud.acceleration_m_s2[0].astype(float) - quiet.acceleration_m_s2[0].astype(float)
    # the tone's own law, written out: the record starts at t0 (its discarded transient), where the
    # mean speed over the record is speed_hz (rig.base_speed_rad_s)
    t0 = loud.transient_s[0]
    t = t0 + np.arange(tone.size) / FS
    wb = base_speed_rad_s(p, (t0, tone.size / FS))
    wf, ph = 2 * np.pi * p.speed_fluctuation_hz, p.speed_fluctuation_phase_rad
    theta = wb * (t + p.speed_fluctuation_frac / wf * (np.sin(wf * t + ph) - np.sin(ph)))
    expected = amp * np.cos(p.n_blades * (p.blade_phase_rad + theta))
    np.testing.assert_allclose(tone, expected, atol=2e-6 * np.abs(loud.acceleration_m_s2[0]).max() + 1e-7)
    f, a = amplitude_spectrum(tone, FS)
    assert abs(f[np.argmax(a)] - p.n_blades * p.speed_hz) < 2 * FS / tone.size


def test_a_tabulated_background_follows_its_table_at_the_rms_asked() -> None:
    """``background_shape_hz`` / ``background_shape_log10`` (datagen/sensor.py): the background's
    amplitude spectrum is the table, interpolated linearly in log frequency and flat beyond its ends,
    at exactly the RMS asked; the two modes (800, 2500 Hz here) no longer shape it."""
    from scipy.signal import welch

    from rubdx.datagen.sensor import background_shape, structural_background

    table_hz, table = (40.0, 400.0, 1200.0, 6000.0), (-2.0, -0.5, 0.0, -1.5)
    x = structural_background(1 << 17, FS, 0.1, 800.0, 2500.0, 0.03, np.random.default_rng(3),
                              table_hz=table_hz, table_log10=table)
    assert x.std() == pytest.approx(0.1, rel=1e-9)
    f, pxx = welch(x, FS, nperseg=2048)
    keep = (f > 10.0) & (f < 0.45 * FS)
    ratio = np.log10(np.sqrt(pxx[keep]) / background_shape(f[keep], 800.0, 2500.0, 0.03, table_hz, table))
    # 127 averaged segments: each bin's amplitude within ~+-0.05 decades; the modal shape would be off by 1-2
    assert np.percentile(np.abs(ratio - np.median(ratio)), 95) < 0.06
    # beyond the table's ends the shape is flat at the end values, and between knots log-log
    shape = background_shape(np.array([5.0, 20.0, 126.49, 8000.0]), 800.0, 2500.0, 0.03, table_hz, table)
    np.testing.assert_allclose(np.log10(shape), [-2.0, -2.0, -1.25, -1.5], atol=1e-3)


def test_a_simulated_record_carries_its_rigs_background_table(rig_cfg) -> None:
    """The table reaches the recorded signal through ``simulate_rig`` (the sensor chain): a healthy
    record whose background (1 m/s^2, far above its 1X) follows a table rising 1.5 decades from 100 Hz
    to 3 kHz shows that rise; the two-mode background of the same rig does not."""
    from scipy.signal import welch

    table_hz, table = (100.0, 3000.0), (-1.5, 0.0)
    base = dict(speed_hz=31.0, unbalance_grade_mm_s=1.0, blade_clearance_m=NO_CONTACT_M, background_rms_m_s2=1.0)
    rise = {}
    for name, extra in (("table", dict(background_shape_hz=table_hz, background_shape_log10=table)), ("modes", {})):
        res = simulate_rig([rig_params(rig_cfg, **base, **extra)], fs_hz=FS, duration_s=1.0, rngs=[np.random.default_rng(5)])
        f, pxx = welch(res.acceleration_m_s2[0].astype(float), FS, nperseg=2048)
        amp = np.sqrt(pxx)
        rise[name] = np.log10(np.median(amp[(f > 2800) & (f < 3200)]) / np.median(amp[(f > 300) & (f < 400)]))
    # the table: log10 amp rises by 1.5 * log10(3000/350) / log10(30) = 1.0 decade from 350 Hz to 3 kHz
    assert rise["table"] == pytest.approx(1.5 * np.log10(3000 / 350) / np.log10(30), abs=0.1)
    assert abs(rise["modes"] - rise["table"]) > 0.3


def test_an_older_datasets_records_without_the_newer_rig_columns_keep_their_healthy_1x(rig_cfg) -> None:
    """``datagen.reference.healthy_1x_of_records`` (what relative-level training reads): rows written
    before ``aero_bpf_m_s2`` and the background table existed take those fields' defaults."""
    import pandas as pd

    from rubdx.datagen.reference import healthy_1x_of_records

    rows = pd.DataFrame([rig_params(rig_cfg, speed_hz=f).as_columns() for f in (22.0, 35.0)])
    old = rows.drop(columns=["aero_bpf_m_s2", "background_shape_hz", "background_shape_log10"])
    np.testing.assert_array_equal(healthy_1x_of_records(old), healthy_1x_of_records(rows))
    with pytest.raises(ValueError, match="shaft_stiffness_n_m"):
        healthy_1x_of_records(rows.drop(columns=["shaft_stiffness_n_m"]))
