"""Features against signals with a known answer (issue: features and baselines)."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

from rubdx.datagen.rig import rig_params
from rubdx.datagen.simulate import simulate_rig
from rubdx.features.extract import FeatureSettings, casing_features, line_amplitude
from rubdx.features.speed import estimate_speed_hz
from rubdx.features.transformer import CasingFeatures
from rubdx.dataset import Dataset

NAMES = FeatureSettings().names()


def _feature(x: np.ndarray, fs: float, speed: float, blades: int, name: str) -> float:
    return float(casing_features(np.atleast_2d(x), fs, [speed], [blades])[0, NAMES.index(name)])


@pytest.mark.parametrize("freq", [35.0, 35.37, 36.5, 44.81])
def test_pure_tone_amplitude_within_1_percent_off_the_bin_grid(freq: float) -> None:
    fs, n = 20480.0, 20480
    x = 3.0 * np.sin(2 * np.pi * freq * np.arange(n) / fs + 0.7)
    amp = 10 ** _feature(x, fs, freq, 12, "log_amp_1x")
    assert amp == pytest.approx(3.0, rel=0.01)
    # a non-integer number of periods shifts the RMS by at most 1 / (4 pi f T) ~ 0.2 %
    assert 10 ** _feature(x, fs, freq, 12, "log_rms") == pytest.approx(3.0 / np.sqrt(2), rel=5e-3)
    assert _feature(x, fs, freq, 12, "crest_factor") == pytest.approx(np.sqrt(2), rel=0.01)
    assert _feature(x, fs, freq, 12, "kurtosis") == pytest.approx(1.5, rel=0.01)


def test_line_search_finds_a_tone_inside_the_tolerance_band_only() -> None:
    fs, n = 20480.0, 20480
    x = np.sin(2 * np.pi * 71.3 * np.arange(n) / fs)[None]
    spec = np.abs(np.fft.rfft(x * np.hanning(n + 1)[:-1])) * 2 / (n / 2)
    amp, f = line_amplitude(spec, fs / n, np.array([70.0]), np.array([2.0]))
    assert f[0] == pytest.approx(71.3, abs=0.02) and amp[0] == pytest.approx(1.0, rel=0.01)
    far, _ = line_amplitude(spec, fs / n, np.array([90.0]), np.array([2.0]))
    assert far[0] < 0.01


def test_gaussian_noise_kurtosis_and_skewness() -> None:
    x = np.random.default_rng(0).standard_normal(1 << 16)
    assert _feature(x, 20480.0, 35.0, 12, "kurtosis") == pytest.approx(3.0, abs=0.1)
    assert _feature(x, 20480.0, 35.0, 12, "skewness") == pytest.approx(0.0, abs=0.05)


def _impulse_train(fs: float, n: int, f_r: float, blades: int, depth: float, noise: float) -> np.ndarray:
    """Impacts at the blade-passing rate, strength modulated at the shaft rate (paper Sec. 4.2)."""
    x = np.zeros(n)
    step = int(round(fs / (blades * f_r)))
    assert step * blades * f_r == fs  # the grid holds the impacts exactly
    k = np.arange(n // step)
    x[k * step] = 1.0 + depth * np.cos(2 * np.pi * k / blades)
    return x + noise * np.random.default_rng(1).standard_normal(n)


def test_modulated_impulse_train_sidebands_and_cepstrum() -> None:
    fs, n, f_r, blades = 20160.0, 20160, 35.0, 12  # 20160 = 420 * 48: impacts on the sample grid
    x = _impulse_train(fs, n, f_r, blades, depth=0.5, noise=1e-3)
    f = dict(zip(NAMES, casing_features(x[None], fs, [f_r], [blades])[0]))
    # lines at BPF +- f_r of half the modulation depth each: sideband energy ratio = depth
    assert f["sideband_energy_ratio"] == pytest.approx(0.5, abs=0.02)
    assert f["sideband_count"] == 2  # only k = 1 stands above the floor
    assert f["sideband_asymmetry"] == pytest.approx(0.0, abs=0.02)
    assert f["ceps_shaft_r1"] > 3.0 and f["ceps_bpf"] > 3.0
    plain = dict(zip(NAMES, casing_features(_impulse_train(fs, n, f_r, blades, 0.0, 1e-3)[None], fs,
                                            [f_r], [blades])[0]))
    assert plain["sideband_count"] == 0 and plain["sideband_energy_ratio"] < 0.01
    assert plain["ceps_shaft_r1"] < 0.5 * f["ceps_shaft_r1"]  # no shaft periodicity without modulation
    assert plain["env_shaft"] < 0.01 < f["env_shaft"]


def test_features_do_not_depend_on_record_length(rig_cfg) -> None:
    p = rig_params(rig_cfg)
    sig = simulate_rig([p], duration_s=1.0, rngs=[np.random.default_rng(0)]).acceleration_m_s2[0]
    whole = dict(zip(NAMES, casing_features(sig[None], 20480.0, [35.0], [12])[0]))
    half = dict(zip(NAMES, casing_features(sig[None, :10240], 20480.0, [35.0], [12])[0]))
    for name in ("log_rms", "log_peak", "log_amp_1x", "log_amp_bpf1", "log_amp_bpf2", "log_amp_2x", "log_amp_3x"):
        assert half[name] == pytest.approx(whole[name], abs=0.05), name  # 12 % in amplitude
    for name in ("kurtosis", "crest_factor", "sideband_energy_ratio", "env_shaft", "env_bpf",
                 "band_200_1000_hz", "band_1000_10240_hz"):
        assert half[name] == pytest.approx(whole[name], rel=0.15), name


def test_the_1x_level_parts_normal_from_unbalance_only_beside_the_speed(rig_cfg) -> None:
    """Why the shaft speed is a feature (``log_speed_hz``). At one speed the rig is linear in its
    unbalance: G6.3 gives 6.3 / 2.5 times G2.5's 1X (0.40 decades). Across speeds the 1X of a grade
    rises to the 24.8 Hz critical (Table 2) and falls after it, so a normal rotor near the critical
    shows more 1X than an unbalanced one at 50 Hz: the level alone cannot part the classes."""
    cases = [(25.0, 2.5), (25.0, 6.3), (50.0, 2.5), (50.0, 6.3)]
    ps = [rig_params(rig_cfg, speed_hz=s, unbalance_grade_mm_s=g, blade_clearance_m=1e-3) for s, g in cases]
    sim = simulate_rig(ps, duration_s=1.0, rngs=[np.random.default_rng(0) for _ in ps])
    assert not np.any(sim.contact_fraction)
    F = casing_features(sim.acceleration_m_s2, 20480.0, [s for s, _ in cases], [12] * len(cases))
    one_x = F[:, NAMES.index("log_amp_1x")]
    for k in (0, 2):  # within 7 %: the bearing's Hertzian contact (paper Eq. 2) is mildly nonlinear
        assert one_x[k + 1] - one_x[k] == pytest.approx(np.log10(6.3 / 2.5), abs=0.03)
    assert one_x[0] > one_x[3] + 0.2  # normal at the critical over unbalance at 50 Hz: x1.6 or more
    assert NAMES[-1] == "log_speed_hz"
    np.testing.assert_allclose(F[:, -1], np.log10([s for s, _ in cases]), rtol=0, atol=1e-12)
    without = FeatureSettings(speed=False)
    assert without.names() == NAMES[:-1]
    np.testing.assert_allclose(casing_features(sim.acceleration_m_s2, 20480.0, [s for s, _ in cases],
                                               [12] * len(cases), without), F[:, :-1], rtol=0, atol=0)


def test_a_transformer_saved_before_the_speed_feature_reads_its_own_features(train_dataset) -> None:
    """A pickled ``CasingFeatures`` without the ``speed`` parameter (every model saved before it)
    unpickles to the features it was fitted on, without ``log_speed_hz``."""
    import pickle

    frame = Dataset(train_dataset).frame()
    now = CasingFeatures().fit(frame)
    state = dict(now.__getstate__())
    state.pop("speed")
    state["feature_names_out_"] = state["feature_names_out_"][:-1]
    old = CasingFeatures.__new__(CasingFeatures)
    old.__setstate__(state)
    old = pickle.loads(pickle.dumps(old))
    assert old.speed is False and "log_speed_hz" not in old.get_feature_names_out()
    np.testing.assert_allclose(old.transform(frame), now.transform(frame)[:, :-1], rtol=0, atol=0)


def test_speed_estimate_on_records_of_known_speed(train_dataset) -> None:
    """Measured on 308 records of 1 s (three seeds): 97 % within 0.5 %; the misses are octave
    errors, mostly on rub records whose dense spectra fit a sub- or super-harmonic of the shaft.
    Predict always reports such speeds as estimated."""
    data = Dataset(train_dataset)
    est = estimate_speed_hz(data.signals(), data.fs_hz)
    true = data.records["speed_hz"].to_numpy()
    err = np.abs(est - true) / true
    no_rub = data.records["label"].isin(["normal", "unbalance"]).to_numpy()
    assert np.mean(err[no_rub] < 0.005) >= 0.9
    assert np.mean(err < 0.005) >= 0.9
    assert np.median(err) < 0.001

def test_speed_estimate_of_a_modulated_impact_train() -> None:
    """Blade impacts at 12 f_r, modulated once per revolution, plus a 1X line: the comb reads f_r
    (not 2 f_r, f_r / 2 or BPF) to a small fraction of a spectral bin."""
    fs, f_r, n = 20480.0, 37.3, 20480
    t = np.arange(n) / fs
    rng = np.random.default_rng(3)
    x = 0.05 * np.sin(2 * np.pi * f_r * t) + 0.002 * rng.standard_normal(n)
    for k in range(int(12 * f_r * t[-1])):
        t0 = k / (12 * f_r)
        strength = 1 + 0.8 * np.cos(2 * np.pi * f_r * t0)  # the whirl brings the disk to the block
        i0 = int(t0 * fs)
        tau = t[i0:] - t[i0]
        x[i0:] += strength * np.exp(-tau / 0.002) * np.sin(2 * np.pi * 3000 * tau)
    assert estimate_speed_hz(x, fs)[0] == pytest.approx(f_r, rel=1e-3)


def test_a_speed_read_off_the_mains_line_has_no_confidence() -> None:
    """A healthy record whose 1X is lost in the sensor noise, with the cable's 50 Hz pick-up
    (datagen.sensor.mains_lines, the paper rig's 1 mm/s^2): the estimate lands on the mains line,
    and its confidence is 0, so `predict` flags the row (give speed_hz); 20 of the protocol's 1000
    in-distribution records. The same record with a clear 1X at 33 Hz is read there, confidence 1.
    Refusing such records instead (no speed) was measured and not kept (README, "Classifying
    recordings")."""
    from rubdx.datagen.sensor import mains_lines
    from rubdx.features.speed import SPEED_CONFIDENCE_MIN, estimate_record_speed, record_speed_confidence

    fs, n, f_r = 20480.0, 20480, 33.0
    t = np.arange(n) / fs
    rng = np.random.default_rng(5)
    quiet = 0.004 * rng.standard_normal(n) + mains_lines(n, fs, 50.0, 0.001, rng)
    search = (20.0, 50.0)
    on_mains = estimate_record_speed(quiet[None], fs, search)
    assert on_mains == pytest.approx(50.0, abs=0.2)
    assert record_speed_confidence(quiet[None], fs, search, on_mains) == 0.0 < SPEED_CONFIDENCE_MIN
    shaft = quiet + 0.003 * np.sin(2 * np.pi * f_r * t)
    speed = estimate_record_speed(shaft[None], fs, search)
    assert speed == pytest.approx(f_r, rel=1e-3)
    assert record_speed_confidence(shaft[None], fs, search, speed) == 1.0


def test_transformer_in_a_pipeline_with_feature_names(train_dataset) -> None:
    data = Dataset(train_dataset)
    frame = data.frame()
    pipe = Pipeline([("features", CasingFeatures()), ("scale", StandardScaler())]).fit(frame)
    out = pipe.transform(frame)
    names = pipe.named_steps["features"].get_feature_names_out()
    assert out.shape == (len(frame), len(names)) and list(names) == NAMES
    assert np.isfinite(out).all()
    # chunking does not change the numbers
    small = CasingFeatures(chunk_size=5).fit(frame).transform(frame)
    np.testing.assert_allclose(small, CasingFeatures().fit(frame).transform(frame), rtol=1e-9, atol=1e-12)


def test_transformer_refuses_bad_input() -> None:
    with pytest.raises(ValueError, match="speed_hz"):
        CasingFeatures().fit(pd.DataFrame({"signal": [np.zeros(512)], "fs_hz": [1.0], "n_blades": [12]}))
    with pytest.raises(TypeError, match="DataFrame"):
        CasingFeatures().fit(np.zeros((2, 512)))
    with pytest.raises(ValueError, match="speed_hz must be finite"):
        CasingFeatures().fit(pd.DataFrame({"signal": [np.zeros(512)], "fs_hz": [1.0], "speed_hz": [np.nan],
                                           "n_blades": [12]}))


def test_short_records_give_finite_features() -> None:
    """0.25 s at 20 Hz: the third shaft rahmonic (150 ms) lies beyond half the record."""
    x = np.random.default_rng(2).standard_normal((3, 5120))
    f = casing_features(x, 20480.0, [20.0, 35.0, 50.0], [12, 9, 16])
    assert np.isfinite(f).all()
    assert f[0, NAMES.index("ceps_shaft_r3")] == 0.0


def _blade_bursts(fs: float, n: int, f_r: float, blades: int, touching: list[int]) -> np.ndarray:
    """Equal 3 kHz ring-downs (1 ms) each time a touching blade passes the rub point, off the
    sample grid (the blade times are not multiples of 1 / fs)."""
    t = np.arange(n) / fs
    x = np.zeros(n)
    for j in range(int(f_r * t[-1]) + 1):
        for b in touching:
            t0 = (j + (b + 0.37) / blades) / f_r
            tau = t - t0
            on = (tau >= 0) & (tau < 0.006)
            x[on] += np.exp(-tau[on] / 1e-3) * np.sin(2 * np.pi * 3000 * tau[on])
    return x


def test_synchronous_average_counts_the_touching_blades_under_noise() -> None:
    """3 of 12 blades ring under white noise 5 dB above the signal: the TSA over 34 revolutions
    still finds 3 slots of equal energy, its kurtosis stays near the clean one while the raw
    record's falls to nearly Gaussian, and the synchronous share of the band is the signal's share."""
    fs, n, f_r = 20480.0, 20480, 35.0
    clean = _blade_bursts(fs, n, f_r, 12, [0, 4, 5])
    from rubdx.datagen.sensor import add_noise_at_snr

    noisy = add_noise_at_snr(clean[None], -5.0, np.random.default_rng(4))[0].astype(np.float64)
    f_clean = dict(zip(NAMES, casing_features(clean[None], fs, [f_r], [12])[0]))
    f_noisy = dict(zip(NAMES, casing_features(noisy[None], fs, [f_r], [12])[0]))
    for f in (f_clean, f_noisy):
        assert f["tsa_blades_above_half"] == pytest.approx(3 / 12)
        assert f["tsa_blade_participation"] == pytest.approx(0.25, abs=0.03)  # 3 equal slots of 12
    assert f_clean["tsa_sync_fraction"] > 0.99
    # white noise spreads over 0..fs/2, the band 1-8 kHz holds 7/10.24 of it; the bursts' power is
    # nearly all in the band: expected share = s / (s + 0.684 * 10^0.5 s)
    assert f_noisy["tsa_sync_fraction"] == pytest.approx(1 / (1 + 7000 / 10240 * 10**0.5), rel=0.1)
    assert f_noisy["kurtosis"] < 0.3 * f_clean["kurtosis"]  # 14 -> 3.6: the raw record is noise
    assert f_noisy["tsa_kurtosis"] > 0.8 * f_clean["tsa_kurtosis"]  # 13.4 -> 11.7
    # one blade ringing: one slot; nine of twelve: nine slots
    one = dict(zip(NAMES, casing_features(_blade_bursts(fs, n, f_r, 12, [7])[None], fs, [f_r], [12])[0]))
    assert one["tsa_blades_above_half"] == pytest.approx(1 / 12) and one["tsa_blade_participation"] < 0.1
    nine = dict(zip(NAMES, casing_features(_blade_bursts(fs, n, f_r, 12, list(range(9)))[None], fs, [f_r], [12])[0]))
    assert nine["tsa_blades_above_half"] == pytest.approx(9 / 12)


def test_synchronous_average_of_noise_holds_nothing() -> None:
    """White noise alone: nothing repeats every revolution (debiased share ~ 0), and a wrong
    speed (2 % off) smears a rub's TSA: its kurtosis falls towards the noise's."""
    fs, n = 20480.0, 20480
    x = np.random.default_rng(5).standard_normal((4, n))
    f = casing_features(x, fs, [20.0, 30.0, 40.0, 50.0], [12, 12, 9, 16])
    assert np.all(f[:, NAMES.index("tsa_sync_fraction")] < 0.02)
    burst = _blade_bursts(fs, n, 35.0, 12, [2])
    right = _feature(burst, fs, 35.0, 12, "tsa_kurtosis")
    wrong = _feature(burst, fs, 35.0 * 1.02, 12, "tsa_kurtosis")
    assert wrong < 0.5 * right
