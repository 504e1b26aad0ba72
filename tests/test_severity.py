"""Which blade slots ring, by one statistical rule, and blade counts that carry over to another
blade count (issue 15)."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rubdx.datagen.rig import rig_params
from rubdx.datagen.sensor import add_noise_at_snr
from rubdx.datagen.simulate import simulate_rig
from rubdx.features.envelope_slots import (ONSET_FLOOR, ONSET_QUANTILES, PROFILE_SIZE, READ_LEVELS_SD,
                                          READ_WINDOWS_S, READING_SIZE, READINGS_PROFILE_SIZE, band_envelope, mode_band,
                                          onset_profile, onset_readings, pass_profile, severity_profile, slot_readings)
from rubdx.features.ring_slots import RING_ONSET_SD, RING_WINDOW, envelope_slots, ringing_onsets
from rubdx.features.slot_inputs import RECORD_SIZE, SLOT_SIZE, slot_inputs
from rubdx.features.synchronous import UPSAMPLE
from rubdx.models.severity import SeverityClassifier, fit_severity
from rubdx.report.blades import blade_slots
from tests.benchmark_modules import benchmark_module

FS = 20480.0
BAND = (1000.0, 8000.0)  # the features' casing-mode band (conf/features/default.yaml)


def test_white_noise_alone_rings_no_slot() -> None:
    """The false-alarm level holds: RING_ONSET_SD is the 99th percentile of the largest slot onset of
    healthy simulated records, above white noise's (3.7-4.4 sd for 9-24 blades), so at most 3 of 100
    noise records ring a slot (binomial at 1 %: P(>= 4) < 2 %); at 3 sd a quarter of them would."""
    rng = np.random.default_rng(7)
    rang, at_3_sd = 0, 0
    for _ in range(100):
        speed, n = rng.uniform(20.0, 50.0), int(rng.choice([9, 12, 16]))
        s = envelope_slots(rng.standard_normal(int(FS)) * rng.uniform(0.01, 1.0), FS, speed, n, BAND)
        rang += ringing_onsets(s).size > 0
        at_3_sd += ringing_onsets(s, 3.0).size > 0
    assert rang <= 3 and at_3_sd >= 10


def test_the_ring_rule_reads_the_onsets_the_severity_inputs_read() -> None:
    """One statistic: a slot's onset in the ring rule is its onset in the severity inputs' slot
    readings (the casing band, READ_WINDOWS_S[RING_WINDOW]), and the slots start where they say."""
    x = _dephased_rub([2, 5, 9], 0, 0.0)
    s = envelope_slots(x, FS, 35.0, 12, BAND)
    assert np.sort(s.onset_sd) == pytest.approx(np.sort(slot_readings(x, FS, 35.0, 12, BAND).wide[RING_WINDOW][0]))
    assert s.n_revolutions == 34 and s.envelope_tsa.size % 12 == 0
    assert np.diff(s.slot_start_deg) % 360.0 == pytest.approx(np.full(11, 30.0))


@pytest.fixture(scope="module")
def light_rub(rig_cfg) -> np.ndarray:
    """0.5 s at 35 Hz: blades 3 and 8 of 12 reach 5 um into the block every revolution (a light
    rub, contact fraction 2/12), under white noise 5 dB above the record's RMS."""
    tips = tuple(25e-6 if k in (3, 8) else -40e-6 for k in range(12))
    p = rig_params(rig_cfg, unbalance_grade_mm_s=0.4, tip_errors_m=tips, blade_clearance_m=20e-6)
    res = simulate_rig([p], fs_hz=FS, duration_s=0.5, rngs=[np.random.default_rng(0)])
    assert res.blades_in_contact[0] == 2 and res.contact_fraction[0] == pytest.approx(2 / 12)
    return add_noise_at_snr(res.acceleration_m_s2[0], -5.0, np.random.default_rng(1)).astype(np.float64)


def test_a_light_rub_shows_its_two_slots_where_the_synchronous_share_is_small(light_rub) -> None:
    b = blade_slots(light_rub, FS, 35.0, 12)
    assert b.ringing.size == 2
    assert sorted(b.separations_pitches()) == [5, 7]  # blades 3 and 8: 5 and 7 pitches apart
    assert b.signature().present and b.signature().measured.startswith("2/12 slots at ")


def test_white_noise_at_the_light_rubs_level_rings_no_slot(light_rub) -> None:
    rms = float(np.std(light_rub))
    for seed in range(5):
        noise = np.random.default_rng(100 + seed).standard_normal(light_rub.size) * rms
        b = blade_slots(noise, FS, 35.0, 12)
        assert b.judged and b.ringing.size == 0
        assert b.slots.onset_sd.max() < RING_ONSET_SD


def test_the_count_is_the_fractions_worth_of_the_recordings_own_blades() -> None:
    """A model fitted on 12-blade records counts fraction x N blades on a recording of N: a 24-blade
    recording with the same fraction has twice as many blades in contact. Models saved before
    carry a regressor of the share of blades (multiplied by N) or of the count itself."""
    from sklearn.dummy import DummyClassifier
    from sklearn.ensemble import HistGradientBoostingRegressor

    rng = np.random.default_rng(0)
    share = rng.integers(1, 13, 400) / 12.0
    F = np.column_stack([share, rng.standard_normal(400)])
    labels = np.where(share > 0.5, 3, 2)
    model = fit_severity(DummyClassifier().fit(F, labels), F, labels, share, 0)
    assert model.blades_regressor is None
    probe = np.array([[0.25, 0.0], [0.75, 0.0]])
    fraction, blades = model.severity(probe, 12)
    assert blades == pytest.approx(12 * fraction) and blades == pytest.approx([3.0, 9.0], abs=0.5)
    assert model.severity(probe, np.array([24, 24]))[1] == pytest.approx(24 * fraction)
    with pytest.raises(ValueError, match="n_blades"):
        model.severity(probe)
    shares = HistGradientBoostingRegressor(max_iter=50).fit(F, 1.0 - share)  # a share regressor, told apart
    session13 = SeverityClassifier(model.classifier, model.fraction_regressor, shares, True)
    assert session13.severity(probe, 24)[1] == pytest.approx(24 * shares.predict(probe))
    counts = HistGradientBoostingRegressor(max_iter=50).fit(F, share * 12)
    legacy = SeverityClassifier(model.classifier, model.fraction_regressor, counts)
    for saved_later in ("blade_share", "onset_band_hz", "profile"):
        delattr(legacy, saved_later)  # a model saved before these: its regressor estimates the count
    assert counts.predict(probe) == pytest.approx(legacy.severity(probe, 24)[1])


def test_the_rub_work_is_estimated_in_decades_and_bounded_by_the_label() -> None:
    """The work regressor learns log10 of the rub work per revolution (J) over the fraction's
    inputs: across four decades its estimates come back within 30 % where the features carry
    the work; off the rub classes the estimate is 0, and a model saved without it gives NaN."""
    from sklearn.dummy import DummyClassifier

    from rubdx.models.metrics import work_metrics
    from rubdx.models.severity import consistent_rub_work

    rng = np.random.default_rng(1)
    log_work = rng.uniform(-4.0, 0.0, 400)  # 1e-4 to 1 J per revolution, the simulated rubs' range
    share = rng.integers(1, 13, 400) / 12.0
    F = np.column_stack([share, log_work + 0.02 * rng.standard_normal(400), rng.standard_normal(400)])
    labels = np.where(share > 0.5, 3, 2)
    model = fit_severity(DummyClassifier().fit(F, labels), F, labels, share, 0, work=10.0 ** log_work)
    probe = np.array([[0.25, -3.5, 0.0], [0.75, -0.5, 0.0]])
    assert model.rub_work(probe) == pytest.approx([10 ** -3.5, 10 ** -0.5], rel=0.3)
    m = work_metrics(10.0 ** log_work, model.rub_work(F))
    assert m["work_spearman"] > 0.99 and m["work_median_factor"] < 1.1
    assert consistent_rub_work(0, 0.3) == 0.0 and consistent_rub_work(1, 0.3) == 0.0
    assert consistent_rub_work(2, 0.3) == 0.3 and np.isnan(consistent_rub_work(3, float("nan")))
    assert fit_severity(model.classifier, F, labels, share, 0).rub_work(probe) is None
    older = SeverityClassifier(model.classifier, model.fraction_regressor)
    delattr(older, "work_regressor")  # a model saved before the work regressor
    assert older.rub_work(probe) is None


def test_the_regressors_leave_the_speed_to_the_classifier() -> None:
    """A fraction that the draw ties to the speed (as the simulator's redraws tie severe rubs to
    high speeds) is not learnt from the speed: the regressors skip ``log_speed_hz`` (the classifier
    keeps it), read the fraction off the other features, and a model saved before reads them all."""
    from sklearn.dummy import DummyClassifier

    rng = np.random.default_rng(1)
    fraction = rng.uniform(0.05, 0.95, 600)
    speed = np.log10(20.0 + 30.0 * fraction)  # the speed carries the fraction exactly, the evidence with noise
    evidence = fraction + rng.normal(0.0, 0.05, 600)
    F = np.column_stack([evidence, speed])
    labels = np.where(fraction > 0.5, 3, 2)
    names = ["tsa_blade_participation", "log_speed_hz"]
    model = fit_severity(DummyClassifier().fit(F, labels), F, labels, fraction, 0,
                         feature_names=names)
    assert model.feature_columns == [0]
    probe = np.array([[0.3, np.log10(20.0)], [0.3, np.log10(50.0)]])
    got = model.severity(probe, 12)[0]
    assert got[0] == got[1] == pytest.approx(0.3, abs=0.06)  # the speed column moves nothing
    reads_all = fit_severity(DummyClassifier().fit(F, labels), F, labels, fraction, 0)
    assert reads_all.feature_columns is None
    assert abs(np.diff(reads_all.severity(probe, 12)[0])[0]) > 0.3  # read from the speed, it follows it
    delattr(reads_all, "feature_columns")  # a model saved before the attribute
    np.testing.assert_allclose(reads_all.severity(probe, 12)[0], reads_all.fraction_regressor.predict(probe))
    with pytest.raises(ValueError, match="feature names"):
        fit_severity(DummyClassifier().fit(F, labels), F, labels, fraction, 0,
                     feature_names=names[:1] + ["a", "log_speed_hz"])


def _profiled_fit(seed: int):
    """(features F, profiles P, the blade share) of 400 rows whose profiles, not features, say the share."""
    rng = np.random.default_rng(seed)
    share = rng.integers(1, 13, 400) / 12.0
    F = rng.standard_normal((400, 2))
    P = np.column_stack([share, rng.standard_normal((400, PROFILE_SIZE - 1))])
    return F, P, share


def test_a_model_with_profiles_reads_them_and_asks_for_them() -> None:
    """The fraction regressor reads the rows' severity profiles after the features; the count is
    the fraction's worth of blades."""
    from sklearn.dummy import DummyClassifier

    F, P, share = _profiled_fit(1)
    labels = np.where(share > 0.5, 3, 2)
    model = fit_severity(DummyClassifier().fit(F, labels), F, labels, share, 0, P, BAND)
    assert model.reads_profiles and model.profile and model.onset_band_hz == BAND
    probe = np.zeros((2, PROFILE_SIZE))
    probe[:, 0] = [0.25, 0.75]
    fraction, blades = model.severity(np.zeros((2, 2)), 12, probe)
    assert blades == pytest.approx([3.0, 9.0], abs=0.6)
    assert fraction == pytest.approx([0.25, 0.75], abs=0.05)
    with pytest.raises(ValueError, match="profiles_of"):
        model.severity(np.zeros((2, 2)), 12)
    with pytest.raises(ValueError, match="severity_profiles"):  # onsets are not a profile
        fit_severity(DummyClassifier().fit(F, labels), F, labels, share, 0, P[:, :10], BAND)


def test_a_model_saved_before_the_profiles_reads_onsets_in_its_blades_regressor_only() -> None:
    """A model of the onsets' generation (no ``profile``): its fraction regressor reads the features,
    its blades regressor the features and the 10 onsets, and ``profiles_of`` hands it onsets; a new
    one gets the 40-column profile of the same recordings."""
    from sklearn.dummy import DummyClassifier
    from sklearn.ensemble import HistGradientBoostingRegressor

    F, P, share = _profiled_fit(2)
    onsets = P[:, :ONSET_QUANTILES]
    labels = np.where(share > 0.5, 3, 2)
    fraction_reg = HistGradientBoostingRegressor(max_iter=50).fit(np.column_stack([share, F[:, 1]]), share)
    blades_reg = HistGradientBoostingRegressor(max_iter=50).fit(np.column_stack([F, onsets]), share)
    older = SeverityClassifier(DummyClassifier().fit(F, labels), fraction_reg, blades_reg, True, BAND)
    del older.profile
    probe_f = np.array([[0.25, 0.0], [0.75, 0.0]])  # the fraction regressor reads these ...
    probe_o = np.zeros((2, ONSET_QUANTILES))
    probe_o[:, 0] = [0.5, 1.0]  # ... the blades regressor these (after the same features)
    fraction, blades = older.severity(probe_f, 12, probe_o)
    assert fraction == pytest.approx([0.25, 0.75], abs=0.05)
    assert blades == pytest.approx([6.0, 12.0], abs=0.6)
    x = [_dephased_rub([2, 5, 9], k, 10.0) for k in (0, 1)]
    frame = pd.DataFrame({"signal": x, "fs_hz": FS, "speed_hz": 35.0, "n_blades": 12})
    assert older.profiles_of(frame).shape == (2, ONSET_QUANTILES)
    new = fit_severity(DummyClassifier().fit(F, labels), F, labels, share, 0, P, BAND)
    got = new.profiles_of(frame)
    assert got.shape == (2, PROFILE_SIZE)
    assert got[:, :ONSET_QUANTILES] == pytest.approx(older.profiles_of(frame))


def _dephased_rub(blades: list[int], seed: int, snr_db: float, n_blades: int = 12, speed: float = 35.0,
                  every: int = 1) -> np.ndarray:
    """1 s at FS: ``blades`` ring the casing mode (3.3 kHz, tau 2.4 ms: zeta 0.02) once in every
    ``every`` revolutions each, at a phase drawn afresh each time and +-0.1 ms of jitter (what the
    drive's speed wander does to a kHz mode), in white noise ``snr_db`` below the rub's RMS."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(FS)) / FS
    x = np.zeros_like(t)
    tau, fc = 2.4e-3, 3300.0
    for j in range(0, int(speed) + 1, every):
        for b in blades:
            d = t - ((j + b / n_blades) / speed + rng.uniform(-1e-4, 1e-4))
            on = (d >= 0) & (d < 5 * tau)
            x[on] += np.exp(-d[on] / tau) * np.sin(2 * np.pi * fc * d[on] + rng.uniform(0, 2 * np.pi))
    return x + rng.standard_normal(t.size) * np.sqrt(np.mean(x**2)) * 10 ** (-snr_db / 20)


def test_the_envelope_of_a_line_is_its_amplitude_squared() -> None:
    a = 0.3 * np.sin(2 * np.pi * 3000.0 * np.arange(int(FS)) / FS)
    env = band_envelope(a, FS, BAND)
    assert env.size == UPSAMPLE * a.size
    assert env == pytest.approx(0.09, rel=1e-6)  # a one-sided spectrum not doubled would give 0.0225


@pytest.mark.parametrize("seed", [0, 1])
def test_the_envelope_onsets_count_three_dephased_blades_the_tsa_misses(seed: int) -> None:
    """Blades 2, 5, 9 of 12 whose ringing loses its phase from one revolution to the next: the TSA
    of the band rings at most one slot, the envelope's onsets stand out in exactly three slots
    (sorted profile: quantiles 0.05, 0.15 over 20 noise sd; 0.35 and beyond at the noise's level)."""
    x = _dephased_rub([2, 5, 9], seed, 0.0)
    b = blade_slots(x, FS, 35.0, 12)  # the ring rule reads the envelope too: the three, 3, 4 and 5 pitches apart
    assert b.ringing.size == 3 and sorted(b.separations_pitches()) == [3, 4, 5]
    p = onset_profile(x, FS, 35.0, 12, BAND)  # log10 of noise sd, slot quantiles (i + 0.5) / 10
    assert np.all(p[:2] > np.log10(20.0))
    assert 0.5 < p[2] < p[1]  # the quantile 0.25 sits between the third slot and the fourth
    assert np.all(p[3:] < np.log10(3.0))
    noise = onset_profile(np.random.default_rng(seed).standard_normal(int(FS)), FS, 35.0, 12, BAND)
    assert np.all(noise < np.log10(3.0))  # white noise: the slot maxima of the rise stay under 3 sd


def test_the_onset_profile_needs_two_revolutions() -> None:
    assert np.isnan(onset_profile(np.random.default_rng(0).standard_normal(int(FS)), FS, 1.5, 12, BAND)).all()


@pytest.mark.parametrize("seed", [0, 1])
def test_the_sorted_blade_passes_fall_off_at_the_share_of_passes_in_contact(seed: int) -> None:
    """Blades 2, 5, 9 of 12 at 0 dB, read in the mode band as the regressors read them: touching
    every revolution, 25 % of the passes ring and the sorted passes fall off most between the
    quantiles 0.25 and 0.35 from the top; touching every other revolution (12.5 %), between 0.05
    and 0.15. White noise falls off evenly (measured on seeds 0-5: knees 0.37-0.42 and 0.62-0.76,
    noise's largest step 0.18-0.25)."""
    knees = {}
    for every in (1, 2):
        x = _dephased_rub([2, 5, 9], seed, 0.0, every=every)
        pooled = pass_profile(x, FS, 35.0, 12, mode_band(x, FS, BAND))[:ONSET_QUANTILES]
        drops = -np.diff(pooled)[:3]
        knees[every] = (int(np.argmax(drops)), float(drops.max()))
    assert knees[1][0] == 2 and knees[1][1] > 0.3
    assert knees[2][0] == 0 and knees[2][1] > 0.55
    n = np.random.default_rng(seed + 9).standard_normal(int(FS))
    noise = pass_profile(n, FS, 35.0, 12, mode_band(n, FS, BAND))
    assert np.max(-np.diff(noise[:ONSET_QUANTILES])) < 0.3
    assert np.max(np.abs(np.diff(noise[ONSET_QUANTILES:]))) < 0.1  # every slot's median alike


def test_the_mode_band_is_centred_on_the_ringing_mode() -> None:
    """The 3.3 kHz mode the blades ring, at 0 dB in white noise: +-1 kHz round it, to one 20 Hz bin."""
    lo, hi = mode_band(_dephased_rub([2, 5, 9], 0, 0.0), FS, BAND)
    assert hi - lo == pytest.approx(2000.0)
    assert abs(0.5 * (lo + hi) - 3300.0) <= 20.0
    lo, hi = mode_band(_dephased_rub([2], 0, 0.0), FS, (3500.0, 8000.0))  # the mode's flank: kept inside
    assert lo == 3500.0 and hi < 4700.0  # a block of the flank next to the mode


def test_the_severity_profile_is_the_onsets_then_both_profiles_round_the_mode() -> None:
    x = _dephased_rub([2, 5, 9], 1, 0.0)
    p = severity_profile(x, FS, 35.0, 12, BAND)
    narrow = mode_band(x, FS, BAND)
    assert p.shape == (PROFILE_SIZE,)
    assert p[:ONSET_QUANTILES] == pytest.approx(onset_profile(x, FS, 35.0, 12, BAND))
    assert p[ONSET_QUANTILES: 2 * ONSET_QUANTILES] == pytest.approx(onset_profile(x, FS, 35.0, 12, narrow))
    assert p[2 * ONSET_QUANTILES:] == pytest.approx(pass_profile(x, FS, 35.0, 12, narrow))
    assert np.isnan(severity_profile(x, FS, 1.5, 12, BAND)).all()  # fewer than 2 revolutions


@pytest.mark.parametrize("seed", [0, 1])
def test_read_at_their_onsets_a_quarter_of_the_passes_ring_when_three_blades_of_twelve_touch(seed: int) -> None:
    """Blades 2, 5, 9 of 12 touching every revolution at 0 dB, read round the mode: in every rise
    window, 3/12 of all passes over 3 noise sd at their slots' onsets (measured on seeds 0-3:
    0.245-0.25), the three slots over 2 sd in every revolution and the others in under a tenth.
    White noise alone (seeds 9-14): 1.5-5 % of passes over 3 sd in the 0.5 ms window, at most 1.2 %
    in the 2 ms one; a pass read at its slot's largest rise, the noise's extreme over the slot's ~40
    samples, reads 4-13 % (7 and 10 % on the two seeds here)."""
    x = _dephased_rub([2, 5, 9], seed, 0.0)
    r = onset_readings(x, FS, 35.0, 12, mode_band(x, FS, BAND)).reshape(len(READ_WINDOWS_S), -1)
    assert r.shape[1] * len(READ_WINDOWS_S) == READING_SIZE
    over = r[:, 3 * ONSET_QUANTILES + READ_LEVELS_SD.index(3.0)]
    assert over == pytest.approx(0.25, abs=0.015)
    slot_shares = r[:, 2 * ONSET_QUANTILES: 3 * ONSET_QUANTILES]  # sorted: quantile 0.05 is the top slot
    assert np.all(slot_shares[:, 0] > 0.95)
    assert np.all(slot_shares[:, 3:] < 0.1)
    assert r[0, :ONSET_QUANTILES] == pytest.approx(onset_profile(  # the 0.5 ms window's TSA onsets
        x, FS, 35.0, 12, mode_band(x, FS, BAND)))
    n = np.random.default_rng(seed + 9).standard_normal(int(FS))
    noise = onset_readings(n, FS, 35.0, 12, mode_band(n, FS, BAND)).reshape(len(READ_WINDOWS_S), -1)
    noise_over = noise[:, 3 * ONSET_QUANTILES + READ_LEVELS_SD.index(3.0)]
    assert noise_over[0] < 0.05 and noise_over[-1] < 0.02
    assert np.isnan(onset_readings(n, FS, 1.5, 12, BAND)).all()  # fewer than 2 revolutions


@pytest.mark.parametrize("seed", [0, 1])
def test_slot_readings_keep_which_slots_ring_and_sort_into_the_onset_readings(seed: int) -> None:
    """Blades 2, 5, 9 of 12 every revolution at 0 dB, slot by slot and unsorted: in both bands and
    every window the three strongest onsets are 3, 4 and 5 slots apart (the blades' spacing), each of
    their 34 passes over 2 sd, no other slot in more than 0.15 of them (seeds 0-3: at most 0.12); the
    mode band's median pass rise parts them too; sorted, the onsets are onset_readings' own."""
    x = _dephased_rub([2, 5, 9], seed, 0.0)
    sr = slot_readings(x, FS, 35.0, 12, BAND)
    for windows in (sr.wide, sr.mode):
        assert len(windows) == len(READ_WINDOWS_S)
        for onsets, z in windows:
            assert onsets.shape == (12,) and z.shape == (34, 12)  # 35 Hz over 1 s: 34 whole revolutions
            top = np.sort(np.argsort(-onsets)[:3])
            assert sorted(np.diff(np.r_[top, top[0] + 12])) == [3, 4, 5]
            share = (z > 2.0).mean(axis=0)
            assert np.all(share[top] == 1.0) and np.delete(share, top).max() <= 0.15
    med = np.median(sr.mode_passes, axis=0)
    assert np.sort(med)[-3] > np.sort(med)[-4] + 0.4
    assert sr.mode_band_hz == pytest.approx(mode_band(x, FS, BAND))
    sorted_onsets = onset_readings(x, FS, 35.0, 12, BAND)[:ONSET_QUANTILES]
    q = (np.arange(ONSET_QUANTILES) + 0.5) / ONSET_QUANTILES * 12 - 0.5
    by_slot = np.sort(np.log10(np.maximum(sr.wide[0][0], ONSET_FLOOR)))[::-1]
    assert sorted_onsets == pytest.approx(np.interp(q, np.arange(12), by_slot))
    assert slot_readings(x, FS, 1.5, 12, BAND) is None  # fewer than 2 revolutions


@pytest.mark.parametrize("seed", [0, 1])
def test_slot_inputs_give_one_row_per_slot_in_every_slotting_at_once(seed: int) -> None:
    """Blades 2, 5, 9 of 12 every revolution at 0 dB: the six slottings rotated onto one, so in each
    of them the same three rows (3, 4 and 5 apart) hold every pass over 2 sd and rank first, no
    other row more than 0.15 of its passes (seeds 0-3: at most 0.12); the record's share of all
    passes over 3 sd is 3/12 in every band and window (0.238-0.25 on seeds 0-3); white noise
    (seeds 9-12): no slot over 3 sd in more than 0.1 of its passes, the record in under 0.05."""
    per = 6 + len(READ_LEVELS_SD)  # a (band, window)'s columns: onset, mean, median, upper, shares, two relatives
    over = READ_LEVELS_SD.index(2.0) + 4
    x = _dephased_rub([2, 5, 9], seed, 0.0)
    slots, record = slot_inputs(x, FS, 35.0, 12, BAND)
    assert slots.shape == (12, SLOT_SIZE) and record.shape == (RECORD_SIZE,)
    top = np.sort(np.argsort(-slots[:, per])[:3])  # the casing band's 1 ms onsets
    assert sorted(np.diff(np.r_[top, top[0] + 12])) == [3, 4, 5]
    shares = slots[:, [per * k + over for k in range(2 * len(READ_WINDOWS_S))]]
    assert np.all(shares[top] == 1.0) and np.delete(shares, top, axis=0).max() <= 0.15
    assert sorted(np.rint(slots[top, -2] * 12)) == [0, 1, 2] and sorted(np.rint(slots[top, -1] * 12)) == [0, 1, 2]
    at_3sd = record[[1 + len(READ_LEVELS_SD) * k + READ_LEVELS_SD.index(3.0) for k in range(2 * len(READ_WINDOWS_S))]]
    assert at_3sd == pytest.approx(0.25, abs=0.02)
    assert record[0] == pytest.approx(np.log10(34))  # 34 whole revolutions
    noise = np.random.default_rng(seed + 9).standard_normal(int(FS))
    n_slots, n_record = slot_inputs(noise, FS, 35.0, 12, BAND)
    assert n_slots[:, [per * k + over + 1 for k in range(2 * len(READ_WINDOWS_S))]].max() <= 0.1
    assert np.all(n_record[1: 1 + len(READ_LEVELS_SD) * 2 * len(READ_WINDOWS_S)][2::4] < 0.05)
    assert all(np.isnan(a).all() for a in slot_inputs(x, FS, 1.5, 12, BAND))  # fewer than 2 revolutions


def _constant_net(fraction: float):
    """A per-slot network that reads ``fraction`` in every slot of every record (its last layer's
    bias alone: logit(fraction))."""
    from rubdx.models.slot_net import HIDDEN, SlotNet

    z = np.log(fraction / (1 - fraction))
    layers = [(np.zeros((HIDDEN, SLOT_SIZE)), np.zeros(HIDDEN)), (np.zeros((HIDDEN, HIDDEN)), np.zeros(HIDDEN)),
              (np.zeros((HIDDEN, 3 * HIDDEN + RECORD_SIZE)), np.zeros(HIDDEN)), (np.zeros((2, HIDDEN)), np.array([z, 0.0]))]
    return SlotNet(np.zeros(SLOT_SIZE), np.ones(SLOT_SIZE), np.zeros(RECORD_SIZE), np.ones(RECORD_SIZE), layers)


def test_the_networks_fraction_is_averaged_in_only_within_the_guard() -> None:
    """Networks reading 0.3: a regressor's 0.2 becomes 0.25 (inside a 0.15 guard), its 0.6 stays
    0.6 (outside); without networks the regressor's fraction is the estimate."""
    from rubdx.models.severity import SeverityRegressors

    slots = [(np.zeros((12, SLOT_SIZE)), np.zeros(RECORD_SIZE)), (np.zeros((9, SLOT_SIZE)), np.zeros(RECORD_SIZE))]
    model = SeverityRegressors(slot_nets=[_constant_net(0.3), _constant_net(0.3)], slot_limit=0.15)
    assert model.slot_fraction(np.array([0.2, 0.6]), slots) == pytest.approx([0.25, 0.6])
    with pytest.raises(ValueError, match="inputs_of"):
        model.slot_fraction(np.array([0.2, 0.6]), None)
    assert SeverityRegressors().slot_fraction(np.array([0.2, 0.6]), None) == pytest.approx([0.2, 0.6])


def test_the_profile_with_readings_is_the_pass_profile_then_both_bands_readings() -> None:
    x = _dephased_rub([2, 5, 9], 1, -5.0)
    p = severity_profile(x, FS, 35.0, 12, BAND, readings=True)
    narrow = mode_band(x, FS, BAND)
    assert p.shape == (READINGS_PROFILE_SIZE,)
    q = 2 * ONSET_QUANTILES
    assert p[:q] == pytest.approx(pass_profile(x, FS, 35.0, 12, narrow))
    assert p[q: q + READING_SIZE] == pytest.approx(onset_readings(x, FS, 35.0, 12, BAND))
    assert p[q + READING_SIZE:] == pytest.approx(onset_readings(x, FS, 35.0, 12, narrow))
    # the profile without readings is inside it: both bands' onsets, the pass profile
    old = severity_profile(x, FS, 35.0, 12, BAND)
    assert old[:ONSET_QUANTILES] == pytest.approx(p[q: q + ONSET_QUANTILES])
    assert old[ONSET_QUANTILES: q] == pytest.approx(p[q + READING_SIZE: q + READING_SIZE + ONSET_QUANTILES])


def test_the_true_blade_count_is_the_fractions_worth_of_blades(train_dataset) -> None:
    """On the simulator's rub records a count within one blade is a fraction within about 1.5 / N
    (benchmarks/bench_severity.py, ``count_follows_fraction``): the truth's count is max(1,
    rint(f N)) for nearly every record (89-99 % of the rub records of each set in severity.md); a fraction
    read 0.1 off on 12 blades is 1.2 blades off, 0.2 off 2.4."""
    from rubdx.dataset import Dataset

    bench = benchmark_module("bench_severity")
    r = Dataset(train_dataset).records
    rub = r[r["label"].isin(["light_rub", "severe_rub"])]
    f, k, n = (rub[c].to_numpy(float) for c in ("contact_fraction", "blades_in_contact", "n_blades"))
    assert len(rub) == 24 and bench.count_follows_fraction(f, f, k, n)["count_is_fraction"] >= 0.9
    assert bench.count_follows_fraction(f, f + 0.1, k, n)["fraction_err_p85_x_n"] == pytest.approx(1.2)
    half_worse = f - np.where(np.arange(len(f)) % 2, 0.1, 0.2)  # the 85th percentile is among the worse half
    assert bench.count_follows_fraction(f, half_worse, k, n)["fraction_err_p85_x_n"] == pytest.approx(2.4)


def test_two_models_are_compared_paired_on_the_rub_records_both_read() -> None:
    """bench_severity.paired_difference: this table minus the other over the rub records that both
    read (a record one refused and the non-rub records left out); a model 0.05 worse on every record
    reads +0.05 of MAE with an interval of zero width; two blades more on 4 of the 7, -57.1 points."""
    import pandas as pd

    bench = benchmark_module("bench_severity")
    ids = [f"r{i}" for i in range(10)]
    truth = pd.DataFrame({"record_id": ids, "label": ["light_rub"] * 8 + ["normal"] * 2,
                          "contact_fraction": np.linspace(0.1, 0.8, 10), "blades_in_contact": np.arange(1, 11.0)})
    exact = pd.DataFrame({"record_id": ids, "status": "ok", "est_contact_fraction": truth["contact_fraction"],
                          "est_blades_in_contact": truth["blades_in_contact"]})
    worse = exact.assign(est_contact_fraction=exact["est_contact_fraction"] + 0.05,
                         est_blades_in_contact=exact["est_blades_in_contact"] + 2.0 * (np.arange(10) % 2))
    worse.loc[0, ["status", "est_contact_fraction"]] = ["error", 5.0]  # refused: not compared
    d = bench.paired_difference(worse, exact, truth)
    assert d["d_mae"] == "+0.0500 [+0.0500, +0.0500]"
    assert d["d_within_one"].startswith("-57.1 [")  # 4 of the 7 rub records both read: 1, 3, 5, 7


def test_the_observability_oracle_sees_the_truth_at_no_threshold_and_loses_the_grazes_above_it() -> None:
    """benchmarks/severity_observability.py: an oracle that sees every contact reads the truth's
    fraction and count; one that sees only contacts over 10 % of the record's largest impulse drops
    the grazes (here blade 7 at 2 % in every revolution: 1/12 of the passes, one blade)."""
    bench = benchmark_module("severity_observability")
    per_rev = np.zeros(12)
    per_rev[[2, 5]], per_rev[7] = 1e-3, 2e-5  # N s: two blades hit, blade 7 grazes
    rec = {"label": "light_rub", "n_blades": 12, "impulse": np.tile(per_rev, 30), "blade": np.tile(np.arange(12), 30),
           "fraction": 3 / 12, "blades": 3}
    every = bench.seen_by_oracle(rec, 0.0)
    assert every["f_seen"] == pytest.approx(3 / 12) and every["b_seen"] == 3 and every["weak_share"] == 0.0
    strong = bench.seen_by_oracle(rec, 0.1)
    assert strong["f_seen"] == pytest.approx(2 / 12) and strong["b_seen"] == 2
    assert strong["weak_share"] == pytest.approx(1 / 3)  # of the contact passes


@pytest.mark.parametrize("speed_hz, n_blades", [(600.0, 4), (600.0, 12), (2000.0, 12)])
def test_a_shaft_faster_than_the_read_windows_is_read_round_the_revolution(speed_hz: float, n_blades: int) -> None:
    """At 600 Hz a revolution (1.7 ms) is shorter than the 2-ms read window: the windows wrap round
    the averaged revolution more than once (a turbocharger's speed, or rpm typed as Hz), where they
    broke the slotting before and with it every file of the batch; the wrap is the circular one a
    shorter window takes. At 2000 Hz on 12 blades (a 0.04-ms blade pass, under the 7-kHz band's
    resolution) the slots are read but white noise can ring some: such a speed lies outside any
    trained domain and is flagged there."""
    from rubdx.features.envelope_slots import _cumsum_padded, profile_and_slots

    v = np.random.default_rng(0).standard_normal((3, 7))
    for pad in (3, 7, 16):  # the revolution laid end to end 2 x 3 + 1 times, cut to pad either side of the middle one
        expect = np.concatenate([np.zeros((3, 1)), np.cumsum(np.tile(v, 7)[:, 21 - pad: 28 + pad], axis=1)], axis=1)
        np.testing.assert_allclose(_cumsum_padded(v, pad), expect)
    x = np.random.default_rng(1).standard_normal(int(FS))
    profile, sr = profile_and_slots(x, FS, speed_hz, n_blades, BAND)
    assert np.isfinite(profile).all() and sr.wide[RING_WINDOW][0].shape == (n_blades,)
    if speed_hz * n_blades < BAND[1] - BAND[0]:
        assert ringing_onsets(envelope_slots(x, FS, speed_hz, n_blades, BAND)).size == 0  # white noise rings no slot
