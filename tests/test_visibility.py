"""datagen.visibility: a rub's power in the casing band over the background's, and the generation
option that redraws the rubs no sensor could record (``rub_visibility_min``)."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd

from rubdx.commands.cli import compose
from rubdx.commands.generate import generate
from rubdx.datagen.rig import rig_params
from rubdx.datagen.sensor import AA_PASSBAND, structural_background
from rubdx.datagen.visibility import BAND_LOW_HZ, background_power, rub_band_ratio, twin_band_ratios

FS = 20480.0
N = 20480  # 1 s: 1 Hz bins


def _rig(**overrides):
    cfg = compose("generate", ["out=unused"])
    return rig_params(dict(cfg["rig"]), speed_hz=35.0, **overrides)


def _band() -> np.ndarray:
    f = np.fft.rfftfreq(N, 1.0 / FS)
    return (f >= BAND_LOW_HZ) & (f <= AA_PASSBAND * FS)


def test_the_band_ratio_of_a_tone_over_white_noise_is_its_power_over_the_noises() -> None:
    """A 3 kHz line of amplitude A on a whole bin has |X|^2 = (A N / 2)^2; white noise of RMS sigma
    has E|X_k|^2 = N sigma^2 in each of the band's B bins: the ratio is A^2 N / (4 sigma^2 B).
    A line at 500 Hz, below the casing band, counts for nothing."""
    sigma, amp = 0.01, 0.002
    p = _rig(background_rms_m_s2=0.0, sensor_noise_rms_m_s2=sigma)
    t = np.arange(N) / FS
    tone = amp * np.sin(2 * np.pi * 3000.0 * t)
    expected = amp ** 2 * N / (4 * sigma ** 2 * _band().sum())
    got = rub_band_ratio(tone[None, :], np.zeros((1, N)), [p], FS, 4)
    assert abs(got[0] / expected - 1) < 1e-6
    low = rub_band_ratio((tone + 0.1 * np.sin(2 * np.pi * 500.0 * t))[None, :], np.zeros((1, N)), [p], FS, 4)
    assert abs(low[0] / expected - 1) < 1e-6


def test_the_background_power_is_what_the_sensor_chain_draws() -> None:
    """The expected background power in the band (the table's shape through the anti-alias filter,
    scaled to its RMS by Parseval, times the gain squared) against 200 draws of the structural
    background the sensor chain adds: within 1 % (measured 0.01 %; the mean of 200 draws of ~8000
    bins scatters ~0.1 %); a normalisation off by the one-sided factor of 2 would read 100 % off,
    one without the anti-alias filter's roll-off above 0.45 fs 3.8 %."""
    table_hz, table_log10 = (100.0, 1000.0, 8000.0), (-1.0, -0.5, 0.0)  # loudest at the top: the filter's roll-off counts
    p = _rig(background_rms_m_s2=0.02, sensor_noise_rms_m_s2=0.0, sensor_gain=1.7,
             background_shape_hz=table_hz, background_shape_log10=table_log10)
    rng = np.random.default_rng(5)
    band = _band()
    drawn = np.mean([np.sum(np.abs(np.fft.rfft(p.sensor_gain * structural_background(
        N, FS, p.background_rms_m_s2, 1.0, 1.0, 0.05, rng, 4, table_hz, table_log10)))[band] ** 2)
        for _ in range(200)])
    assert abs(background_power(p, N, FS, 4)[band].sum() / drawn - 1) < 0.01


def test_a_twin_differs_from_its_record_by_the_rub_alone() -> None:
    """The twin is the same draw and the same noise streams with the blades clear of the block: a
    record that never touches reads exactly 0, a rub (clearance below the tip excursion) reads far
    above the background (the paper rig's rubs: 0.17 up, session 25)."""
    from rubdx.datagen.simulate import simulate_rig

    kwargs = dict(fs_hz=FS, duration_s=0.25, transient_s=0.1, oversample=4, raise_on_divergence=False,
                  transient_time_constants=1.0, max_transient_s=0.4)  # a per-record transient, as generate's
    tone = dict(aero_bpf_m_s2=0.05, tip_errors_m=tuple([0.0] * 12))  # a blade-pass tone in both, locked to the blades
    params = [_rig(blade_clearance_m=1e-3, **tone), _rig(blade_clearance_m=-5e-6, **tone)]
    res = simulate_rig(params, rngs=[np.random.default_rng(s) for s in (1, 2)], **kwargs)
    assert res.contact_fraction[0] == 0 and res.contact_fraction[1] > 0.25
    ratio = twin_band_ratios(params, [1, 2], res.acceleration_m_s2, **kwargs)
    assert ratio[0] == 0.0 and ratio[1] > 10.0


def test_a_rub_whose_twin_gives_no_ratio_is_redrawn_and_a_band_above_the_passband_refused(tmp_path, monkeypatch) -> None:
    """A twin that diverged reads NaN, which is no visibility: the record is redrawn (here every
    time, so the job stops naming the rule); at fs_hz 2 kHz the casing band (1 kHz up) lies above
    0.45 fs and the option is refused before anything runs."""
    import pytest

    import rubdx.datagen.generate as gen
    from rubdx.errors import ConfigError

    monkeypatch.setattr(gen, "rub_visibility", lambda draws, labels, res, kw: {
        j: float("nan") for j, d in enumerate(draws) if labels[j] == d.target and d.target == "light_rub"})
    args = ["n_per_class=1", "duration_s=0.25", "seed=11", "speed_hz=[40,50]", "max_attempts=3", "rub_visibility_min=0.1"]
    with pytest.raises(RuntimeError, match="light_rub.*under rub_visibility_min"):
        generate(compose("generate", [f"out={tmp_path / 'nan'}", *args]), log=lambda _: None)
    with pytest.raises(ConfigError, match="rub_visibility_min: the casing band"):
        gen.GenerateSpec.from_config(compose("generate", [f"out={tmp_path / 'low'}", "fs_hz=2000", *args]))


def test_generate_redraws_the_rubs_under_the_visibility_floor(tmp_path) -> None:
    """With rub_visibility_min, every rub record adds at least that share of the background's power
    (its ``rub_band_ratio`` column, NaN for the records without contact) and the faint ones were
    redrawn (more redraws than without); without it, no column and the records of before."""
    tiny = ["n_per_class=2", "duration_s=0.25", "records_per_part=8", "seed=11", "speed_hz=[40,50]"]
    plain = generate(compose("generate", [f"out={tmp_path / 'plain'}", *tiny]), log=lambda _: None)
    strict = generate(compose("generate", [f"out={tmp_path / 'strict'}", *tiny, "rub_visibility_min=3000"]),
                      log=lambda _: None)
    a, b = pd.read_parquet(plain / "records.parquet"), pd.read_parquet(strict / "records.parquet")
    assert "rub_band_ratio" not in a.columns
    # off, the key is not in the dataset's config: a dataset made before the option keeps its hash
    assert "rub_visibility_min" not in json.loads((plain / "manifest.json").read_text())["config"]
    assert json.loads((strict / "manifest.json").read_text())["config"]["rub_visibility_min"] == 3000
    rubs = b["label"].isin(["light_rub", "severe_rub"])
    assert (b.loc[rubs, "rub_band_ratio"] >= 3000).all() and b.loc[~rubs, "rub_band_ratio"].isna().all()
    assert (b.loc[rubs, "draw_attempts"] >= a.loc[rubs, "draw_attempts"]).all()
    assert b.loc[rubs, "draw_attempts"].sum() > a.loc[rubs, "draw_attempts"].sum()
    assert b.loc[~rubs].drop(columns="rub_band_ratio").reset_index(drop=True).equals(a.loc[~rubs].reset_index(drop=True))
