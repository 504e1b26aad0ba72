"""An independent rig model: labelled casing-acceleration recordings of machines unlike rubdx's own.

Written from the physics (paper: /work/shared/seed/rub-impact-casing-acceleration-paper.md, Eqs. 1-7,
Sec. 4.2) without rubdx's simulator, to measure how ``rubdx adapt`` and the classifiers hold on
machines they were never tuned on. A closed-form, frequency-domain, steady-state formulation:

* Rotor: 2-DOF Jeffcott rotor, mass M on supports k_x = k(1+a), k_y = k(1-a), modal damping c. The
  unbalance orbit is the synchronous receptance X = M e W^2 / (k_x - M W^2 + i W c) (paper Eq. 7,
  anisotropic), e = G / W (ISO 1940); a random orbit (white force through the same receptance, a
  fraction of a micron rms) makes blades at the edge of contact touch intermittently.
* Rub at +x: blade b crosses it at shaft angle 2 pi (k + b/N); its penetration p = x(t_k) + tip
  error_b - clearance, contact when p > 0, force F = k_c p^1.5 (Hertz, paper Sec. 5) as a half-sine
  lasting block arc / tip speed, friction mu F (paper Eq. 3). The clearance is solved per record so
  the drawn class is realised, then the passes are recounted. One-way coupling: the rotor's response
  to the rub force reaches the pedestal but is not fed back into the penetrations (pulses short
  against the rotor period; that response at the passes is a median 1-7 %, at worst ~30 % of the
  largest penetration: column ``rub_orbit_share``). The y orbit changes the gap at the short block
  only to second order (y^2 / 2R): y is reported, not used.
* Sensor on the casing beside the block: (a) pedestal, a 1-DOF mount driven by the bearing force
  (k + i w c) x and the casing's reaction to the rub force, net F (1 - T) = -M w^2 H F (T the rotor
  transmissibility, H its receptance); (b) 2-4 casing modes, modal superposition of exact continuous
  FRFs at each FFT bin, driven by the rub force and a broadband background force; plus an aero
  blade-passing tone, mains pickup and sensor noise.
* Acquisition: sensitivity error; elliptic anti-alias filter at 4x oversampling (<= -80 dB from
  0.5 fs; an 8th-order Butterworth at 0.4 fs gives only -16 dB there); decimation; 24-bit quantisation.

Everything runs from 5 time constants of the slowest mode before t = 0 (dropped), so t = 0 is steady.
CLI: ``python benchmarks/foreign_rig.py MACHINE --out DIR [--n-per-class N] [--seed S] [--healthy K]``.
"""
from __future__ import annotations

import argparse
import dataclasses
import io
import math
import sys
import time
import zlib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import fft as sfft
from scipy import signal

from rubdx.atomic import save_json_atomic, save_npy_atomic, save_parquet_atomic, save_text_atomic
from rubdx.classes import (CLASS_ID, CLASSES, NORMAL_MAX_GRADE_MM_S, UNBALANCE_MAX_GRADE_MM_S,
                           UNBALANCE_MIN_GRADE_MM_S, label_of)
from rubdx.dataset import (FORMAT_VERSION, MANIFEST, RECORDS, config_hash, file_sha256, part_records_path,
                           remove_stale_temporaries, signals_path)

OVERSAMPLE = 4  # simulation ("analog") rate = 4 fs, decimated after the anti-alias filter (brief)
AA_PASS, AA_STOP = 0.4, 0.5  # anti-alias passband edge / stopband start, fractions of fs (brief)
AA_RIPPLE_DB, AA_STOP_DB = 0.1, 80.0  # 0.1 dB passband ripple (1 %), 80 dB stopband: a DSA-card filter
ADC_BITS = 24  # delta-sigma acquisition card (brief)
NORMAL_MIN_GRADE_MM_S = 0.4  # G0.4, the finest ISO 1940 grade (brief: normal = G0.4-G2.5)
PREROLL_TIME_CONSTANTS = 5.0  # e^-5 < 1 % of a start transient remains at t = 0
PREROLL_MIN_S = 0.02  # at least this run-in, for the anti-alias filter's own ringing (~100 samples)
JITTER_HZ = (0.5, 4.0)  # speed-governor hunting frequencies (Hz): slow against a revolution
ANISOTROPY = (0.01, 0.04)  # (k_x - k_y) / (k_x + k_y): "a few %" (brief), pedestal vs. baseplate stiffness
FRICTION = (0.1, 0.3)  # dry Coulomb coefficient, steel blade tip on polymer / abradable liner
CONTACT_STIFFNESS_SPREAD = (0.5, 2.0)  # x machine's Hertz k_c: liner wear, tip shape, temperature
TIP_ERROR_SPREAD_M = (4e-6, 20e-6)  # machining spread of blade lengths (brief: a few to ~20 um)
SENSITIVITY_ERROR = 0.03  # +-3 %: calibration uncertainty of an IEPE accelerometer (+-5 % spec)
AERO_LEVEL_SPREAD = (0.7, 1.3)  # record-to-record change of the BPF tone (flow rate, inlet conditions)
AERO_MOD_DEPTH, AERO_MOD_HZ = 0.2, (0.1, 1.0)  # slow +-20 % flow unsteadiness of the BPF tone
MAINS_THIRD = 0.3  # 3rd mains harmonic / fundamental in a ground loop (rectifier loads)
NO_CONTACT_MARGIN_M = (20e-6, 300e-6)  # clearance above the largest reach for the no-contact classes
BELOW_MIN_MARGIN_M = (1e-6, 5e-6)  # clearance below the smallest reach when every pass touches
TANGENTIAL_SHARE = 0.3  # friction's modal participation / normal force's (shell bending: mostly normal)
MAX_ATTEMPTS = 20  # redraws before giving up on a class (never reached in practice)
# ISO 1940 grade G = e W (mm/s) per class, drawn log-uniform (contract); the rub classes: G0.4-G40
GRADES_MM_S = {"normal": (NORMAL_MIN_GRADE_MM_S, NORMAL_MAX_GRADE_MM_S),
               "unbalance": (UNBALANCE_MIN_GRADE_MM_S, UNBALANCE_MAX_GRADE_MM_S)}


@dataclass(frozen=True)
class CasingMode:
    """A casing mode from block to sensor: Hz, damping ratio, effective modal mass (kg; ~1/4 of the
    shell's mass for cylinder shell modes; block force -> sensor acceleration 1 / m above the mode)."""
    freq_hz: float
    damping_ratio: float
    modal_mass_kg: float


def hertz_stiffness(e_star_pa: float, radius_m: float) -> float:
    """Hertz sphere-on-flat contact: F = (4/3) E* sqrt(R) p^1.5, in N / m^1.5 (Johnson, Contact Mechanics)."""
    return 4.0 / 3.0 * e_star_pa * math.sqrt(radius_m)


@dataclass(frozen=True)
class ForeignMachine:
    """A machine: blades, speed range (Hz), acquisition (fs_hz, duration_s), rotor, casing, levels."""
    name: str
    n_blades: int
    speed_range_hz: tuple[float, float]
    fs_hz: float
    duration_s: float
    critical_hz: float  # first critical speed, sqrt(k / m) / 2 pi with k = (k_x + k_y) / 2
    rotor_mass_kg: float
    rotor_damping_ratio: float
    tip_radius_m: float
    block_arc_m: float  # width of the rub block along the tip path
    contact_stiffness_n_m1_5: float
    casing_modes: tuple[CasingMode, ...]
    pedestal_hz: float
    pedestal_mass_kg: float
    pedestal_damping_ratio: float
    aero_bpf_m_s2: float  # blade-passing tone amplitude at the sensor (0: none)
    mains_hz: float
    mains_m_s2: float  # mains pickup amplitude, referred to acceleration
    background_m_s2: float  # rms of the casing's broadband background (flow, bearings) at the sensor
    sensor_noise_m_s2: float  # rms over 0 .. fs/2
    full_scale_m_s2: float
    orbit_noise_rms_m: tuple[float, float] = (1e-7, 5e-7)  # random orbit rms range (brief: < 1 um)
    speed_jitter_max: float = 0.0015  # peak relative speed wander (brief: < 0.2 %)


FOREIGN_MACHINES: dict[str, ForeignMachine] = {m.name: m for m in (
    # Process compressor stage: 400 kg rotor on journal bearings (zeta 0.1) running subcritical, 0.4-0.67
    # of its 21 Hz critical (the paper's rig runs above its 24.8 Hz one); 0.6 m tips, 15 mm block (0.28-0.5
    # ms passes); polymer abradable (E* 5 GPa, 10 mm tip radius); heavy cast casing: modal masses ~1/4 of
    # its shell mass, low modes; 600 kg pedestal (45 Hz); weak aero tone (low tip Mach); 50 Hz grid; 100 mV/g.
    ForeignMachine(name="slow_compressor", n_blades=10, speed_range_hz=(8.0, 14.0), fs_hz=10240.0,
                   duration_s=3.0, critical_hz=21.0, rotor_mass_kg=400.0, rotor_damping_ratio=0.10,
                   tip_radius_m=0.60, block_arc_m=15e-3, contact_stiffness_n_m1_5=hertz_stiffness(5e9, 10e-3),
                   casing_modes=(CasingMode(950.0, 0.02, 200.0), CasingMode(1900.0, 0.025, 150.0),
                                 CasingMode(3300.0, 0.03, 180.0)),
                   pedestal_hz=45.0, pedestal_mass_kg=600.0, pedestal_damping_ratio=0.10, aero_bpf_m_s2=0.02,
                   mains_hz=50.0, mains_m_s2=0.003, background_m_s2=0.05, sensor_noise_m_s2=0.002,
                   full_scale_m_s2=500.0),
    # Axial fan: 60 kg overhung rotor, critical 42 Hz just below its 45-60 Hz range, squeeze-film damped
    # (zeta 0.08); 0.45 m tips, 10 mm block (0.06-0.08 ms); nylon block as the paper's (E* 3.4 GPa, 5 mm);
    # thin 1.5 mm case (~17 kg shell), modes to 9 kHz; BPF tone (810-1080 Hz) its main aero line; 60 Hz
    # grid; 10 mV/g (+-500 g: a near-critical orbit makes deep rubs on a thin case).
    ForeignMachine(name="fan_18", n_blades=18, speed_range_hz=(45.0, 60.0), fs_hz=25600.0, duration_s=0.4,
                   critical_hz=42.0, rotor_mass_kg=60.0, rotor_damping_ratio=0.08, tip_radius_m=0.45,
                   block_arc_m=10e-3, contact_stiffness_n_m1_5=hertz_stiffness(3.4e9, 5e-3),
                   casing_modes=(CasingMode(2300.0, 0.012, 4.0), CasingMode(4400.0, 0.015, 3.0),
                                 CasingMode(6900.0, 0.02, 3.5), CasingMode(9100.0, 0.02, 5.0)),
                   pedestal_hz=160.0, pedestal_mass_kg=80.0, pedestal_damping_ratio=0.06, aero_bpf_m_s2=0.3,
                   mains_hz=60.0, mains_m_s2=0.005, background_m_s2=0.3, sensor_noise_m_s2=0.005,
                   full_scale_m_s2=5000.0),
    # High-speed stage: short stiff 25 kg rotor on preloaded angular-contact bearings, critical 150 Hz above
    # its 80-110 Hz range, little damping (zeta 0.03); 0.2 m tips, 8 mm block (0.06-0.08 ms); sprayed metal
    # abradable (E* 20 GPa, 3 mm); compact 10 mm wall casing (~20 kg), modes 3.6-18.8 kHz; 420 Hz bearing
    # housing; 50 Hz grid; 1 mV/g shock-rated sensor (+-500 g, higher noise floor).
    ForeignMachine(name="hp_stage_30", n_blades=30, speed_range_hz=(80.0, 110.0), fs_hz=51200.0,
                   duration_s=0.5, critical_hz=150.0, rotor_mass_kg=25.0, rotor_damping_ratio=0.03,
                   tip_radius_m=0.20, block_arc_m=8e-3, contact_stiffness_n_m1_5=hertz_stiffness(2e10, 3e-3),
                   casing_modes=(CasingMode(3600.0, 0.01, 5.0), CasingMode(8200.0, 0.012, 4.0),
                                 CasingMode(13500.0, 0.015, 4.5), CasingMode(18800.0, 0.02, 6.0)),
                   pedestal_hz=420.0, pedestal_mass_kg=35.0, pedestal_damping_ratio=0.05, aero_bpf_m_s2=0.1,
                   mains_hz=50.0, mains_m_s2=0.01, background_m_s2=0.5, sensor_noise_m_s2=0.02,
                   full_scale_m_s2=5000.0),
    # Centrifugal blower: 120 kg impeller on rubber-isolated housings, critical 12 Hz, runs at 1.7-2.5x it
    # (elastomer, zeta 0.06); 0.5 m tips, 12 mm block (0.13-0.19 ms); nylon block (8 mm); welded 3 mm volute
    # (~60 kg); a loud cut-water blade-passing tone (280-420 Hz) in every class; 60 Hz grid; 25 mV/g.
    ForeignMachine(name="blower_14", n_blades=14, speed_range_hz=(20.0, 30.0), fs_hz=20000.0, duration_s=1.0,
                   critical_hz=12.0, rotor_mass_kg=120.0, rotor_damping_ratio=0.06, tip_radius_m=0.50,
                   block_arc_m=12e-3, contact_stiffness_n_m1_5=hertz_stiffness(3.4e9, 8e-3),
                   casing_modes=(CasingMode(850.0, 0.015, 15.0), CasingMode(1700.0, 0.02, 10.0),
                                 CasingMode(3200.0, 0.025, 12.0)),
                   pedestal_hz=75.0, pedestal_mass_kg=150.0, pedestal_damping_ratio=0.06, aero_bpf_m_s2=2.0,
                   mains_hz=60.0, mains_m_s2=0.005, background_m_s2=0.15, sensor_noise_m_s2=0.003,
                   full_scale_m_s2=2000.0),
)}

# held out of every choice made while fitting rubdx adapt to these machines (session 23: the
# blade-pass tone of the matched dataset was built on the four above); run once, after it
AXIAL_22 = ForeignMachine(
    # 22-blade axial stage whose 33 Hz critical lies inside its 28-40 Hz range (the healthy 1X peaks
    # mid-range), 80 kg rotor on squeeze-film dampers (zeta 0.12: at 0.05 a G40 orbit at the critical
    # made mm interferences and clipped at 200 g), 0.35 m tips, 10 mm nylon block (0.11-0.16 ms);
    # 5 mm steel case (~25 kg), modes 1.4-5.2 kHz; 110 Hz pedestal; a moderate BPF tone (616-880 Hz);
    # 50 Hz grid; 16.384 kHz, 0.8 s records (an odd rate and length of a portable analyser); 500 g
    name="axial_22", n_blades=22, speed_range_hz=(28.0, 40.0), fs_hz=16384.0, duration_s=0.8,
    critical_hz=33.0, rotor_mass_kg=80.0, rotor_damping_ratio=0.12, tip_radius_m=0.35, block_arc_m=10e-3,
    contact_stiffness_n_m1_5=hertz_stiffness(3.4e9, 6e-3),
    casing_modes=(CasingMode(1400.0, 0.015, 8.0), CasingMode(3100.0, 0.02, 6.0), CasingMode(5200.0, 0.02, 7.0)),
    pedestal_hz=110.0, pedestal_mass_kg=100.0, pedestal_damping_ratio=0.08, aero_bpf_m_s2=0.5,
    mains_hz=50.0, mains_m_s2=0.004, background_m_s2=0.2, sensor_noise_m_s2=0.004, full_scale_m_s2=5000.0)
HELD_OUT: dict[str, ForeignMachine] = {AXIAL_22.name: AXIAL_22}


def n_samples(machine: ForeignMachine) -> int:
    return int(round(machine.fs_hz * machine.duration_s))


@lru_cache(maxsize=16)
def anti_alias_sos(fs_hz: float) -> np.ndarray:
    """Elliptic low-pass at the simulation rate OVERSAMPLE * fs_hz: <= AA_RIPPLE_DB to AA_PASS fs,
    >= AA_STOP_DB down from AA_STOP fs (order from scipy.signal.ellipord; 9 for these edges)."""
    fs_hi = OVERSAMPLE * fs_hz
    order, wn = signal.ellipord(AA_PASS * fs_hz, AA_STOP * fs_hz, AA_RIPPLE_DB, AA_STOP_DB, fs=fs_hi)
    return signal.ellip(order, AA_RIPPLE_DB, AA_STOP_DB, wn, btype="low", output="sos", fs=fs_hi)


def casing_frf(machine: ForeignMachine, freq_hz: np.ndarray) -> np.ndarray:
    """Block force -> sensor acceleration of each casing mode (m/s^2 per N), shape (modes, freqs):
    s^2 / (m_i (s^2 + 2 zeta_i w_i s + w_i^2)), summed over the modes (modal superposition) by the caller."""
    s = 2j * np.pi * np.asarray(freq_hz, dtype=float)
    return np.array([s * s / (cm.modal_mass_kg * (s * s + 2 * cm.damping_ratio * (2 * math.pi * cm.freq_hz) * s
                                                  + (2 * math.pi * cm.freq_hz) ** 2)) for cm in machine.casing_modes])


@lru_cache(maxsize=8)
def _span(machine: ForeignMachine) -> tuple[int, int, np.ndarray, np.ndarray, np.ndarray]:
    """(n_pre, n_tot, t (s), w (rad/s) of the rfft bins, casing FRFs at them): the simulated span, run
    in from PREROLL_TIME_CONSTANTS of the slowest mode before t = 0 (read-only arrays, cached)."""
    m, fs = machine, machine.fs_hz
    taus = [1 / (zeta * 2 * math.pi * f) for f, zeta in [(m.critical_hz, m.rotor_damping_ratio),
            (m.pedestal_hz, m.pedestal_damping_ratio)] + [(c.freq_hz, c.damping_ratio) for c in m.casing_modes]]
    n_out = OVERSAMPLE * n_samples(m)
    n_tot = n_out + OVERSAMPLE * int(math.ceil(max(PREROLL_MIN_S, PREROLL_TIME_CONSTANTS * max(taus)) * fs))
    while n_tot % OVERSAMPLE or sfft.next_fast_len(n_tot, real=True) != n_tot:
        n_tot += 1  # a longer run-in to an FFT-friendly length (a large prime factor costs 10x)
    t = (np.arange(n_tot) - (n_tot - n_out)) / (OVERSAMPLE * fs)
    w = 2 * math.pi * sfft.rfftfreq(n_tot, 1 / (OVERSAMPLE * fs))
    modes = casing_frf(m, w / (2 * math.pi))
    for arr in (t, w, modes):
        arr.flags.writeable = False
    return n_tot - n_out, n_tot, t, w, modes


def _loguniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def shaft_angle(t: np.ndarray, f_r: float, amp: np.ndarray, nu: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Shaft angle (rad) for speed f_r (1 + sum amp_j sin(2 pi nu_j t + psi_j)), zero at t = 0."""
    drift = sum(a * (math.cos(s) - np.cos(2 * math.pi * n * t + s)) / (2 * math.pi * n)
                for a, n, s in zip(amp, nu, psi))
    return 2 * math.pi * f_r * (t + drift)


def _pass_times(theta_target: np.ndarray, f_r: float, amp, nu, psi) -> np.ndarray:
    """Times at which the shaft angle reaches theta_target (Newton from the nominal times)."""
    t = theta_target / (2 * math.pi * f_r)
    for _ in range(4):
        speed = 1 + sum(a * np.sin(2 * math.pi * n * t + s) for a, n, s in zip(amp, nu, psi))
        t = t - (shaft_angle(t, f_r, amp, nu, psi) - theta_target) / (2 * math.pi * f_r * speed)
    return t


def _clearance(reach: np.ndarray, reach_all: np.ndarray, label: str, rng: np.random.Generator) -> float:
    """A clearance (m) that realises ``label``: above every reach for no contact; otherwise inside the
    gap between distinct reaches of the counted passes whose share of passes above it is nearest a
    target fraction, uniform over the class's range (light [1/n, 0.5], severe (0.5, 1])."""
    if label in ("normal", "unbalance"):
        return float(reach_all.max()) + _loguniform(rng, *NO_CONTACT_MARGIN_M)
    levels = np.unique(reach)  # ascending; a clearance just below levels[j] puts above[j] passes in contact
    above = reach.size - np.searchsorted(np.sort(reach), levels, side="left")
    lo = np.r_[levels[0] - _loguniform(rng, *BELOW_MIN_MARGIN_M), levels[:-1]]
    frac = above / reach.size
    ok = frac <= 0.5 if label == "light_rub" else frac > 0.5
    target = rng.uniform(1.0 / reach.size, 0.5) if label == "light_rub" else rng.uniform(0.5, 1.0)
    j = np.flatnonzero(ok)[np.argmin(np.abs(frac[ok] - target))]
    return float(lo[j] + rng.uniform(0.2, 0.8) * (levels[j] - lo[j]))


def pulse_train(t0: float, n: int, fs_hi: float, centres: np.ndarray, peaks: np.ndarray, tau: float) -> np.ndarray:
    """Sum of half-sine pulses (N) of duration ``tau`` (s) centred at ``centres`` (s), sampled at
    fs_hi from t0 on; each pulse's samples are scaled so its impulse is exactly peak * 2 tau / pi."""
    width = int(math.ceil(tau * fs_hi)) + 2
    idx = np.ceil((centres - tau / 2 - t0) * fs_hi).astype(np.int64)[:, None] + np.arange(width)
    phase = (t0 + idx / fs_hi - centres[:, None]) / tau + 0.5
    shape = np.where((phase > 0) & (phase < 1), np.sin(np.pi * np.clip(phase, 0, 1)), 0.0)
    shape *= (2 * tau / np.pi) / np.maximum(shape.sum(axis=1, keepdims=True) / fs_hi, 1e-300)
    ok = (idx >= 0) & (idx < n)
    return np.bincount(idx[ok], weights=(peaks[:, None] * shape)[ok], minlength=n)


def sensor_chain(v: np.ndarray, machine: ForeignMachine, n_pre: int = 0) -> tuple[np.ndarray, int]:
    """(output m/s^2, clipped samples): the voltage-equivalent ``v`` at OVERSAMPLE fs through the
    anti-alias filter, every OVERSAMPLE-th sample from ``n_pre`` on, ADC_BITS over +-full scale."""
    y = signal.sosfilt(anti_alias_sos(machine.fs_hz), v)[n_pre::OVERSAMPLE]
    step, top = 2 * machine.full_scale_m_s2 / 2 ** ADC_BITS, 2 ** (ADC_BITS - 1)
    codes = np.round(y / step)
    return np.clip(codes, -top, top - 1) * step, int(np.count_nonzero((codes < -top) | (codes > top - 1)))


def simulate(machine: ForeignMachine, label: str, rng: np.random.Generator, return_parts: bool = False):
    """One record of class ``label``: (casing acceleration, float64 m/s^2, (n_samples,); row dict of
    records.parquet columns; with ``return_parts`` also a dict: fine time axis ``t`` (s), rub force
    ``force`` (N), counted passes' times ``t_pass`` (s) and pulse duration ``tau`` (s), for tests)."""
    if label not in CLASS_ID:
        raise ValueError(f"label {label!r} is not one of {CLASSES}")
    m, fs, N, M = machine, machine.fs_hz, machine.n_blades, machine.rotor_mass_kg
    fs_hi, n = OVERSAMPLE * fs, n_samples(machine)
    T = n / fs
    k_mean = M * (2 * math.pi * m.critical_hz) ** 2
    c_rot = 2 * m.rotor_damping_ratio * math.sqrt(k_mean * M)
    k_ped = m.pedestal_mass_kg * (2 * math.pi * m.pedestal_hz) ** 2
    c_ped = 2 * m.pedestal_damping_ratio * math.sqrt(k_ped * m.pedestal_mass_kg)
    n_pre, n_tot, t, w, modes = _span(m)
    for _ in range(MAX_ATTEMPTS):
        f_r = rng.uniform(*m.speed_range_hz)
        W, R = 2 * math.pi * f_r, int(math.floor(f_r * T))
        grade = _loguniform(rng, *GRADES_MM_S.get(label, (NORMAL_MIN_GRADE_MM_S, UNBALANCE_MAX_GRADE_MM_S)))
        ecc = grade * 1e-3 / W  # ISO 1940: e = G / W, G in mm/s -> m
        alpha, aniso = rng.uniform(0, 2 * math.pi), rng.uniform(*ANISOTROPY)
        k_x, k_y = k_mean * (1 + aniso), k_mean * (1 - aniso)
        amp = rng.dirichlet([1.0, 1.0]) * rng.uniform(0, m.speed_jitter_max)
        nu, psi = rng.uniform(*JITTER_HZ, 2), rng.uniform(0, 2 * math.pi, 2)
        tip_spread = rng.uniform(*TIP_ERROR_SPREAD_M)
        tip = rng.uniform(0, tip_spread, N)
        orbit_rms, mu = rng.uniform(*m.orbit_noise_rms_m), rng.uniform(*FRICTION)
        k_c = m.contact_stiffness_n_m1_5 * _loguniform(rng, *CONTACT_STIFFNESS_SPREAD)
        # rotor: closed-form synchronous response (paper Eq. 7, anisotropic) and a random orbit
        f_unb = M * ecc * W * W * np.exp(1j * alpha)
        X = f_unb / (k_x - M * W * W + 1j * W * c_rot)
        Y = -1j * f_unb / (k_y - M * W * W + 1j * W * c_rot)
        H_x = 1 / (k_x - M * w * w + 1j * w * c_rot)
        Xn = (rng.standard_normal(w.size) + 1j * rng.standard_normal(w.size)) * H_x
        Xn[0] = 0
        x_n = sfft.irfft(Xn, n_tot)
        scale = orbit_rms / x_n.std() if orbit_rms > 0 else 0.0
        Xn, x_n = Xn * scale, x_n * scale
        # blade passes over the whole simulated span; counted: revolutions 0 .. R-1
        k_rev = np.arange(int(math.floor(t[0] * f_r)) - 1, int(math.ceil(t[-1] * f_r)) + 1)
        rev, blade = np.repeat(k_rev, N), np.tile(np.arange(N), k_rev.size)
        t_pass = _pass_times(2 * math.pi * (rev + blade / N), f_r, amp, nu, psi)
        inside = (t_pass >= t[0]) & (t_pass <= t[-1])
        rev, blade, t_pass = rev[inside], blade[inside], t_pass[inside]
        counted = (rev >= 0) & (rev < R)
        if t_pass[counted].max() >= T:
            continue  # the speed wander pushed a counted pass past the record's end: redraw
        x_blade = (X * np.exp(2j * math.pi * np.arange(N) / N)).real  # 1X orbit at blade b's pass
        reach = x_blade[blade] + tip[blade] + np.interp(t_pass, t, x_n)
        clearance = _clearance(reach[counted], reach, label, rng)
        p = reach - clearance
        hit = p > 0
        frac = float(np.count_nonzero(hit & counted)) / (N * R)
        if label_of(frac, grade) == label and (label in ("light_rub", "severe_rub") or not hit.any()):
            break
    else:
        raise RuntimeError(f"{m.name}: could not realise {label} in {MAX_ATTEMPTS} draws")
    tip_speed = W * m.tip_radius_m
    tau = m.block_arc_m / tip_speed  # time a tip spends on the block
    f_peak = k_c * np.where(hit, p, 0.0) ** 1.5  # Hertz
    force = pulse_train(t[0], n_tot, fs_hi, t_pass[hit], f_peak[hit], tau)
    # pedestal path: bearing force of the random orbit + net rub force F (1 - T) = -M w^2 H F; 1X closed form
    force_f = sfft.rfft(force)
    # what one-way coupling leaves out: the rotor's displacement under the rub force, at the counted passes
    x_rub = np.interp(t_pass[counted], t, sfft.irfft(-H_x * force_f, n_tot)) if hit.any() else np.zeros(1)
    Hp = -w * w / (k_ped - m.pedestal_mass_kg * w * w + 1j * w * c_ped)
    spectrum = Hp * ((k_x + 1j * w * c_rot) * Xn - M * w * w * H_x * force_f)
    theta = shaft_angle(t, f_r, amp, nu, psi)
    A1 = -W * W * (k_x + 1j * W * c_rot) * X / (k_ped - m.pedestal_mass_kg * W * W + 1j * W * c_ped)
    # structural path: casing modes driven by the rub force and a background force whose spectrum falls
    # as f^-2 above the first mode (flow noise), scaled to background_m_s2 rms in band (Parseval)
    # friction mu F drives the 1st, 3rd modes with the normal force and the 2nd, 4th against it (an
    # assumed alternation of the mode shapes' tangential / radial ratio at the block)
    gains = 1 + TANGENTIAL_SHARE * mu * (-1.0) ** np.arange(len(m.casing_modes))
    bg = (rng.standard_normal(w.size) + 1j * rng.standard_normal(w.size)) * modes.sum(axis=0)
    bg *= 1 / (1 + 1j * w / (2 * math.pi * m.casing_modes[0].freq_hz))
    bg[0] = 0
    bg *= m.background_m_s2 * n_tot / math.sqrt(2 * np.sum(np.abs(bg[w <= 2 * math.pi * AA_PASS * fs]) ** 2))
    accel = sfft.irfft(spectrum + (gains @ modes) * force_f + bg, n_tot)
    accel += np.abs(A1) * np.cos(theta + np.angle(A1))
    # aerodynamic blade-passing tone, slowly varying
    aero = m.aero_bpf_m_s2 * rng.uniform(*AERO_LEVEL_SPREAD)
    mod_hz, (mod_ph, aero_ph, mains_ph1, mains_ph3) = rng.uniform(*AERO_MOD_HZ), rng.uniform(0, 2 * math.pi, 4)
    accel += aero * (1 + AERO_MOD_DEPTH * np.sin(2 * math.pi * mod_hz * t + mod_ph)) * np.sin(N * theta + aero_ph)
    # sensor: sensitivity, mains pickup and noise in the cable, then the acquisition card
    sens = 1 + rng.uniform(-SENSITIVITY_ERROR, SENSITIVITY_ERROR)
    v = sens * accel + m.mains_m_s2 * (np.sin(2 * math.pi * m.mains_hz * t + mains_ph1)
                                       + MAINS_THIRD * np.sin(6 * math.pi * m.mains_hz * t + mains_ph3))
    v += rng.standard_normal(n_tot) * m.sensor_noise_m_s2 * math.sqrt(OVERSAMPLE)  # rms over 0..fs/2
    sig, clipped = sensor_chain(v, m, n_pre)
    cp = hit & counted
    row = {"label": label, "label_id": CLASS_ID[label], "machine": m.name, "fs_hz": fs, "speed_hz": f_r,
           "n_blades": N, "duration_s": T, "unbalance_grade_mm_s": grade, "contact_fraction": frac,
           "peak_contact_force_n": float(f_peak[cp].max(initial=0.0)), "n_revolutions": R,
           "blades_in_contact": int(np.unique(blade[cp]).size), "max_interference_m": float(p[cp].max(initial=0.0)),
           # friction work: mu * impulse * sliding speed per pass (impulse of a half-sine: F 2 tau / pi)
           "rub_work_j_per_rev": float(mu * tip_speed * (f_peak[cp] * 2 * tau / np.pi).sum() / R),
           "eccentricity_m": ecc, "unbalance_phase_rad": alpha, "rotor_mass_kg": M, "support_anisotropy": aniso,
           "support_stiffness_x_n_m": k_x, "support_stiffness_y_n_m": k_y, "rotor_damping_n_s_m": c_rot,
           "pedestal_mass_kg": m.pedestal_mass_kg, "pedestal_stiffness_n_m": k_ped, "pedestal_damping_n_s_m": c_ped,
           "orbit_1x_x_m": abs(X), "orbit_1x_y_m": abs(Y), "pedestal_1x_m_s2": abs(A1), "clearance_m": clearance,
           "tip_error_spread_m": tip_spread, **{f"tip_error_b{b:02d}_m": float(tip[b]) for b in range(N)},
           "orbit_noise_rms_m": orbit_rms, "speed_jitter_rel": float(amp.sum()), "friction_coefficient": mu,
           "contact_stiffness_n_m1_5": k_c, "contact_duration_s": tau, "tip_speed_m_s": tip_speed,
           "sensitivity_ratio": sens, "aero_bpf_m_s2": aero, "mains_hz": m.mains_hz, "mains_m_s2": m.mains_m_s2,
           "background_m_s2": m.background_m_s2, "sensor_noise_m_s2": m.sensor_noise_m_s2,
           "full_scale_m_s2": m.full_scale_m_s2, "clipped_samples": clipped, "preroll_s": n_pre / fs_hi,
           "rub_orbit_share": float(np.abs(x_rub).max() / p[cp].max()) if cp.any() else 0.0}
    if return_parts:
        return sig, row, {"t": t, "force": force, "t_pass": t_pass[counted], "tau": tau}
    return sig, row


def record_rng(machine: ForeignMachine, seed: int, index: int, stream: int = 0) -> np.random.Generator:
    """The Generator of record ``index``: from (machine name, stream, seed, index), not from order.
    stream 0: labelled DATASET, 1: healthy recordings."""
    return np.random.default_rng([zlib.crc32(machine.name.encode()), stream, seed, index])


def write_dataset(machine: ForeignMachine, out: Path, n_per_class: int, seed: int) -> Path:
    """A complete DATASET (docs/contract.md layout, one part) of n_per_class records per class.
    The manifest is first written incomplete and completed last, every file atomically."""
    from rubdx import __version__

    out = Path(out)
    config = {"generator": "benchmarks/foreign_rig.py", "machine": dataclasses.asdict(machine),
              "oversample": OVERSAMPLE, "adc_bits": ADC_BITS, "n_per_class": n_per_class, "seed": seed}
    base = {"format_version": FORMAT_VERSION, "rubdx_version": __version__, "config": config,
            "config_sha256": config_hash(config), "seed": seed, "fs_hz": machine.fs_hz,
            "n_samples": n_samples(machine), "duration_s": n_samples(machine) / machine.fs_hz}
    if out.is_dir():
        remove_stale_temporaries(out)  # what an interrupted run left
    save_json_atomic(out / MANIFEST, {**base, "complete": False, "parts": []})  # not whole until the end
    labels = [name for name in CLASSES for _ in range(n_per_class)]
    sigs, rows = np.empty((len(labels), n_samples(machine)), dtype=np.float32), []
    for i, label in enumerate(labels):
        sig, row = simulate(machine, label, record_rng(machine, seed, i))
        sigs[i] = sig
        rows.append({"record_id": f"{machine.name}-{seed}-{i:05d}", "part": 0, "row": i, "seed": seed,
                     "record_index": i, **row})
    frame = pd.DataFrame(rows)
    save_npy_atomic(signals_path(out, 0), sigs)
    save_parquet_atomic(part_records_path(out, 0), frame)
    save_parquet_atomic(out / RECORDS, frame)
    counts = {name: int((frame["label"] == name).sum()) for name in CLASSES}
    save_json_atomic(out / MANIFEST, {
        **base, "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "class_counts": counts,
        "classes": list(CLASSES), "n_records": len(frame), "records_sha256": file_sha256(out / RECORDS),
        "parts": [{"index": 0, "rows": len(frame), "complete": True,
                   "signals_sha256": file_sha256(signals_path(out, 0))}], "complete": True})
    return out


def write_healthy(machine: ForeignMachine, out: Path, n: int, seed: int) -> Path:
    """n ``normal`` recordings as an acquisition system leaves them: ``<name>_NNN.csv`` (header
    ``time_s,accel_m_s2``) and ``meta.csv`` (file, fs_hz, speed_hz, n_blades)."""
    out = Path(out)
    meta = []
    for i in range(n):
        sig, row = simulate(machine, "normal", record_rng(machine, seed, i, stream=1))
        name = f"{machine.name}_{i:03d}.csv"
        buf = io.StringIO()
        np.savetxt(buf, np.column_stack([np.arange(sig.size) / machine.fs_hz, sig]), fmt=("%.9f", "%.9g"),
                   delimiter=",", header="time_s,accel_m_s2", comments="")
        save_text_atomic(out / name, buf.getvalue())
        meta.append({"file": name, "fs_hz": machine.fs_hz, "speed_hz": row["speed_hz"], "n_blades": machine.n_blades})
    save_text_atomic(out / "meta.csv", pd.DataFrame(meta).to_csv(index=False, float_format="%.9g"))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("machine", choices=sorted({**FOREIGN_MACHINES, **HELD_OUT}))
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--n-per-class", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--healthy", type=int, default=0, help="also write this many healthy recordings")
    args = ap.parse_args(argv)
    machine = {**FOREIGN_MACHINES, **HELD_OUT}[args.machine]
    t0 = time.perf_counter()
    path = write_dataset(machine, args.out / f"{machine.name}_test", args.n_per_class, args.seed)
    per = (time.perf_counter() - t0) / (4 * args.n_per_class)
    print(f"{path}: {4 * args.n_per_class} records, {per * 1e3:.0f} ms per record")
    if args.healthy > 0:
        print(write_healthy(machine, args.out / f"{machine.name}_healthy", args.healthy, args.seed))
    return 0


if __name__ == "__main__":
    sys.exit(main())
