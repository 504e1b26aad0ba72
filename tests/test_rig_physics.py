"""The test-rig model against the paper's findings and closed-form checks (issue: simulator)."""
from __future__ import annotations

import numpy as np
import pytest

from rubdx.datagen.rig import natural_frequencies_hz, rig_params
from rubdx.datagen.simulate import SimulationDiverged, simulate_rig
from rubdx.features.spectral import amplitude_spectrum, band_max, band_median, real_cepstrum

FS = 20480.0
SHAFT_HZ = 35.0  # paper Sec. 4.2
FIRST_CRITICAL_HZ = 24.786  # paper Table 2
NO_CONTACT_M = 1e-3  # a clearance no orbit of the rig reaches
SEVERE_CLEARANCE_M = -60e-6  # blade tips interfere with the block at rest: contact in most passes


def _run(rig_cfg: dict, seed: int = 0, **overrides):
    p = rig_params(rig_cfg, **overrides)
    return simulate_rig([p], fs_hz=FS, duration_s=1.0, rngs=[np.random.default_rng(seed)]), p


def _spectrum(result):
    return amplitude_spectrum(result.acceleration_m_s2[0], FS)


def test_first_lateral_mode_of_the_linearised_rig_is_tables_critical_speed(rig_cfg) -> None:
    freqs = natural_frequencies_hz(rig_params(rig_cfg))
    assert freqs[0] == pytest.approx(FIRST_CRITICAL_HZ, rel=0.05)
    assert freqs[0] < SHAFT_HZ  # the rotor runs flexible, above its first critical (paper Sec. 2.3)


def test_no_contact_gives_1x_and_no_blade_pass_line(rig_cfg) -> None:
    r1, _ = _run(rig_cfg, blade_clearance_m=NO_CONTACT_M)
    r2, _ = _run(rig_cfg, blade_clearance_m=NO_CONTACT_M, unbalance_grade_mm_s=2 * rig_cfg["unbalance_grade_mm_s"])
    assert r1.contact_fraction[0] == 0 and r2.contact_fraction[0] == 0
    assert r1.peak_contact_force_n[0] == 0
    f, a1 = _spectrum(r1)
    _, a2 = _spectrum(r2)
    floor = band_median(f, a1, 300, 600)
    one_x = band_max(f, a1, SHAFT_HZ, 1.0)
    assert one_x > 100 * floor
    assert band_max(f, a1, 12 * SHAFT_HZ, 1.0) < 5 * floor
    assert band_max(f, a2, SHAFT_HZ, 1.0) / one_x == pytest.approx(2.0, rel=0.05)


def test_light_rub_impacts_at_the_blade_passing_frequency_with_sidebands(rig_cfg) -> None:
    r, _ = _run(rig_cfg)
    assert 0 < r.contact_fraction[0] <= 0.5
    f, a = _spectrum(r)
    band = (f >= 300) & (f <= 600)
    assert f[band][np.argmax(a[band])] == pytest.approx(420.0, abs=FS / a.size / 2 + 1.0)
    floor = band_median(f, a, 300, 600)
    for k in (1, 2):
        for side in (-1, 1):
            assert band_max(f, a, 420 + side * k * SHAFT_HZ, 1.0) > 5 * floor, (k, side)
    q, c = real_cepstrum(r.acceleration_m_s2[0], FS)
    sel = (q > 0.005) & (q < 0.1)
    assert q[sel][np.argmax(c[sel])] == pytest.approx(1 / SHAFT_HZ, abs=2 / FS)


@pytest.mark.parametrize("n_blades", [12, 9])
def test_the_impact_line_follows_the_blade_count(rig_cfg, n_blades: int) -> None:
    """At a rub where most blades touch, the largest line in 200-600 Hz is n_blades x 35 Hz
    (a light rub on 9 blades, 4 of 9 touching, spreads its energy over 8X and 9X alike)."""
    r, p = _run(rig_cfg, n_blades=n_blades, tip_errors_m=None, blade_clearance_m=SEVERE_CLEARANCE_M)
    assert len(p.tip_errors_m) == n_blades and r.contact_fraction[0] > 0.5
    assert r.n_passes[0] == n_blades * 35
    f, a = _spectrum(r)
    band = (f >= 200) & (f <= 600)
    assert f[band][np.argmax(a[band])] == pytest.approx(n_blades * SHAFT_HZ, abs=1.0)


def test_severe_rub_has_more_contact_and_larger_2x_3x_than_light(rig_cfg) -> None:
    light, _ = _run(rig_cfg)
    severe, _ = _run(rig_cfg, blade_clearance_m=SEVERE_CLEARANCE_M)
    assert severe.contact_fraction[0] > 0.5 >= light.contact_fraction[0]
    fl, al = _spectrum(light)
    _, as_ = _spectrum(severe)
    for order in (2, 3):
        assert band_max(fl, as_, order * SHAFT_HZ, 1.0) > 1.1 * band_max(fl, al, order * SHAFT_HZ, 1.0), order
    assert severe.peak_contact_force_n[0] > light.peak_contact_force_n[0]


def test_halving_the_step_changes_1x_and_bpf_by_less_than_2_percent(rig_cfg) -> None:
    p = rig_params(rig_cfg)
    base = simulate_rig([p], fs_hz=FS, oversample=4, rngs=[np.random.default_rng(1)])
    fine = simulate_rig([p], fs_hz=FS, oversample=8, rngs=[np.random.default_rng(1)])
    f, a4 = _spectrum(base)
    _, a8 = _spectrum(fine)
    for line in (SHAFT_HZ, 12 * SHAFT_HZ):
        assert band_max(f, a8, line, 1.0) == pytest.approx(band_max(f, a4, line, 1.0), rel=0.02), line
    assert fine.contact_fraction[0] == pytest.approx(base.contact_fraction[0], abs=0.02)


def test_same_seed_same_bits_and_seed_changes_only_the_noise(rig_cfg) -> None:
    a, _ = _run(rig_cfg, seed=7)
    b, _ = _run(rig_cfg, seed=7)
    c, _ = _run(rig_cfg, seed=8)
    assert a.acceleration_m_s2.tobytes() == b.acceleration_m_s2.tobytes()
    assert np.array_equal(a.contact_passes[0], b.contact_passes[0])
    diff = (a.acceleration_m_s2 - c.acceleration_m_s2).std()
    # the seed draws the sensor noise and the random background (structural response, mains phases)
    random_rms = np.hypot(rig_cfg["sensor_noise_rms_m_s2"], rig_cfg["background_rms_m_s2"])
    assert diff == pytest.approx(np.sqrt(2) * random_rms, rel=0.15)


def test_contact_is_counted_per_blade_pass(rig_cfg) -> None:
    r, p = _run(rig_cfg)
    passes = r.contact_passes[0]
    assert passes.size == round(p.n_blades * p.speed_hz * 1.0)
    assert r.contact_fraction[0] == pytest.approx(passes.mean())
    # the rotor whirls at 1X, so the same blades hit in every revolution
    per_rev = passes[: (passes.size // p.n_blades) * p.n_blades].reshape(-1, p.n_blades)
    assert (per_rev == per_rev[5]).mean() > 0.9


def test_each_pass_carries_its_blade_and_its_contact_impulse(rig_cfg) -> None:
    """Blade 3 reaches 5 um into the block, blade 8 2 um, the others stay 60 um clear: the impulse
    is positive on exactly the contact passes, they are those two blades' passes, the deeper blade's
    impulses are the larger (by 18 % here: an impact's impulse follows the tip's speed into the
    block more than its depth), no pass's impulse exceeds the peak force held over a whole pass, and
    it is a time integral: halving the step moves it by under 2 %."""
    tips = tuple(25e-6 if k == 3 else 22e-6 if k == 8 else -40e-6 for k in range(12))
    r, p = _run(rig_cfg, unbalance_grade_mm_s=0.4, tip_errors_m=tips, blade_clearance_m=20e-6)
    fine = simulate_rig([p], fs_hz=FS, duration_s=1.0, oversample=8, rngs=[np.random.default_rng(0)])
    impulse, blade = r.contact_impulse_n_s[0], r.pass_blade[0]
    assert impulse.shape == blade.shape == r.contact_passes[0].shape
    assert np.array_equal(impulse > 0, r.contact_passes[0])
    assert np.array_equal(np.bincount(blade, minlength=12), np.full(12, blade.size // 12))  # whole revolutions
    assert set(np.unique(blade[impulse > 0])) == {3, 8} and r.blades_in_contact[0] == 2
    deep, shallow = impulse[blade == 3], impulse[blade == 8]
    assert (deep > 0).all() and np.median(deep) > 1.1 * np.median(shallow[shallow > 0])
    assert impulse.max() <= r.peak_contact_force_n[0] / (p.n_blades * p.speed_hz)
    per_blade = [np.median(c[(b == k) & (c > 0)]) for c, b in ((impulse, blade), (fine.contact_impulse_n_s[0],
                                                                                  fine.pass_blade[0])) for k in (3, 8)]
    assert per_blade[2:] == pytest.approx(per_blade[:2], rel=0.02)


def test_displacement_on_request_is_the_disk_orbit(rig_cfg) -> None:
    p = rig_params(rig_cfg, blade_clearance_m=NO_CONTACT_M)
    r = simulate_rig([p], fs_hz=FS, return_displacement=True)
    x, y = r.displacement_m[0]
    # circular forward whirl: x and y of equal amplitude, y a quarter turn behind x
    assert x.std() == pytest.approx(y.std(), rel=0.1)
    f, ax = amplitude_spectrum(x, FS)
    assert f[np.argmax(ax)] == pytest.approx(SHAFT_HZ, abs=1.0)


def test_divergence_is_an_error_that_names_the_parameters(rig_cfg) -> None:
    p = rig_params(rig_cfg, unbalance_grade_mm_s=2e5, blade_clearance_m=NO_CONTACT_M)
    with pytest.raises(SimulationDiverged, match="unbalance_grade_mm_s=200000"):
        simulate_rig([p], fs_hz=FS, duration_s=0.2)


@pytest.mark.parametrize("key, value", [("disk_mass_kg", -1.0), ("casing_mode_hz", float("nan")),
                                        ("block_half_width_deg", 20.0), ("n_blades", 12.5)])
def test_bad_rig_parameters_are_refused_by_name(rig_cfg, key, value) -> None:
    with pytest.raises(ValueError, match=key):
        rig_params(rig_cfg, **{key: value})


def test_unknown_rig_key_is_refused(rig_cfg) -> None:
    with pytest.raises(ValueError, match="blade_count"):
        rig_params(rig_cfg, blade_count=12)
