"""How far a simulated rub stands above the record's background: the rub's power in the casing band
over the background's there.

The rub's signature is the record with the rub minus its twin without it (the same draws and
noise streams, the blades kept clear of the block). Its power over ``BAND_LOW_HZ``..0.45 fs, where
a healthy casing carries only its background (the shaft's orders lie below 1 kHz on every machine
rubdx makes; the blade-passing tone, locked to the blades, is the same in both twins), is divided
by the expected power of the recorded background there (``datagen.sensor``: the structural
background, two modes or a table, through the anti-alias filter, times the sensor gain, plus the
white sensor noise). A rub whose ratio is far below 1 leaves no trace a sensor can record; a
dataset that labels it a rub teaches its model that a quiet record may be one.

Why not the optimum detector's deflection (d^2 = sum_k 2 |S_k|^2 / E|N_k|^2, Kay, Detection Theory,
1998, Sec. 4.5): it knows the signal, which no classifier does, and reads every rub of a matched
dataset as plain (d^2 >= 2.7e5 on blower_14's, contact stiffness down to 2e4 N/m; session 25). The
band ratio is what an energy or envelope feature reads (it leaves out what the rub does below 1 kHz).
On four test sets (benchmarks/results/rub_visibility.md) every light rub a model read as normal or
unbalance was under 0.1, and every one above it was read as a rub.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from rubdx.classes import RUB_CLASSES
from rubdx.datagen.rig import RigParams
from rubdx.datagen.sensor import AA_PASSBAND, _rfft_antialias_response, background_shape
from rubdx.datagen.simulate import simulate_rig

BAND_LOW_HZ = 1000.0  # the casing band's lower edge: above the shaft orders, below the casing modes
# (conf/generate.yaml's 2-5 kHz; adapt's matched rigs 1 kHz-0.4 fs: models.matched_rig)


def background_power(p: RigParams, n: int, fs_hz: float, factor: int) -> np.ndarray:
    """E|N_k|^2 of the n-sample rfft of the recorded background of rig ``p`` (m^2/s^4, per bin):
    the structural background's shape scaled to its RMS (Parseval over the one-sided bins) times
    the gain squared, plus the white sensor noise's n sigma^2."""
    f = np.fft.rfftfreq(n, 1.0 / fs_hz)
    power = np.full(f.size, n * p.sensor_noise_rms_m_s2 ** 2)
    if p.background_rms_m_s2 > 0:
        shape = background_shape(f, p.background_mode_a_hz, p.background_mode_b_hz, p.background_damping_ratio,
                                 p.background_shape_hz, p.background_shape_log10)
        shape = (shape * _rfft_antialias_response(factor, n, fs_hz)) ** 2
        shape[0] = 0.0
        # Parseval: var = (2 / n^2) sum_k E|X_k|^2 over the one-sided bins (DC excluded)
        power += (p.sensor_gain * p.background_rms_m_s2) ** 2 * n ** 2 / 2.0 * shape / shape.sum()
    return power


def rub_band_ratio(with_rub: np.ndarray, without_rub: np.ndarray, params: list[RigParams],
                   fs_hz: float, factor: int) -> np.ndarray:
    """Per record, the power of (``with_rub`` - ``without_rub``) over BAND_LOW_HZ..AA_PASSBAND fs
    divided by its rig's expected background power there (module docstring); rows are records
    (n_records, n_samples) at ``fs_hz``, simulated at ``factor`` x fs_hz."""
    delta = np.asarray(with_rub, dtype=np.float64) - np.asarray(without_rub, dtype=np.float64)
    n = delta.shape[-1]
    f = np.fft.rfftfreq(n, 1.0 / fs_hz)
    band = (f >= BAND_LOW_HZ) & (f <= AA_PASSBAND * fs_hz)
    rub = np.sum(np.abs(np.fft.rfft(delta, axis=-1)[:, band]) ** 2, axis=-1)
    return np.array([rub[i] / background_power(p, n, fs_hz, factor)[band].sum() for i, p in enumerate(params)])


CLEAR_OF_THE_BLOCK_M = 1.0  # a twin's blade clearance: 1 m, ten thousand times any tip excursion of the rigs


def twin_band_ratios(params: list[RigParams], noise_seeds: list[int], with_rub: np.ndarray,
                     **simulate_kwargs) -> np.ndarray:
    """``rub_band_ratio`` of records ``with_rub`` (simulated from ``params`` with the noise streams
    ``noise_seeds`` by ``simulate_rig(**simulate_kwargs)``) against their twins, simulated here with
    the same parameters and streams and the blades clear of the block."""
    twins = simulate_rig([replace(p, blade_clearance_m=CLEAR_OF_THE_BLOCK_M) for p in params],
                         rngs=[np.random.default_rng(s) for s in noise_seeds], **simulate_kwargs)
    return rub_band_ratio(with_rub, twins.acceleration_m_s2, params, float(simulate_kwargs["fs_hz"]),
                          int(simulate_kwargs["oversample"]))


def rub_visibility(draws: list, labels: list[str], res, simulate_kwargs: dict) -> dict[int, float]:
    """{j: ``rub_band_ratio``} of the draws (``datagen.draw.RecordDraw``) whose outcome ``labels[j]``
    in ``res`` (their ``simulate_rig`` result, made with ``simulate_kwargs``) is the rub class they
    were drawn for; the twins are simulated in one call."""
    rubs = [j for j, d in enumerate(draws) if labels[j] == d.target and d.target in RUB_CLASSES]
    if not rubs:
        return {}
    ratio = twin_band_ratios([draws[j].params for j in rubs], [draws[j].noise_seed for j in rubs],
                             res.acceleration_m_s2[rubs], **simulate_kwargs)
    return {j: float(r) for j, r in zip(rubs, ratio)}
