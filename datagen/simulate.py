"""Batch simulation of the test rig: casing acceleration records with their contact statistics.

``simulate_rig`` integrates each record with fixed-step RK4 (``datagen.integrator``) at
``fs_hz * oversample`` from the linear steady state, discards a transient sized per record, runs
the record and passes the casing x-acceleration through the sensor chain (``datagen.sensor``).
The discarded transient is ``transient_time_constants`` time constants of the record's least-damped
mode (1 / min(-Re lambda) of the linearised rig: 5 of them leave e^-5 = 0.7 % of the start's
mismatch; 1.6 s at zeta = 0.02 on the 24.8 Hz mode), at least ``transient_s`` and at most
``max_transient_s``. The records are integrated on one core in lock-step batches of ``batch_size`` by
the vectorised kernel of ``datagen.rig_batch`` (ordered by decreasing step count, so a batch's
records need similar numbers of steps); parallelism is by processes (``datagen.generate``). A
record's bits depend neither on the batch size nor on the records beside it (no fast-math, no
libm calls in the vector loops: see ``datagen.rig_batch``), so never on how the work was split.
``batch_size=0`` selects the scalar reference kernel (``_integrate_batch``, one record at a time
over ``rig.rig_rhs``), kept as the benchmark's baseline and the batched kernel's check.

Contact is counted over the record's whole revolutions (docs/contract.md, Classes): R = floor(f_r T)
revolutions from the first sample (f_r the mean speed, ``speed_hz``; with the speed fluctuation the
shaft turns exactly f_r T revolutions in the record), N R blade passes, a pass being the blade whose
crossing of the block centre falls in those revolutions. The bearing's loaded balls are watched:
a record during which every ball unloads (the ring floats: rattling) is flagged ``bearing_unloaded``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numba as nb
import numpy as np

from rubdx.datagen.integrator import make_rk4
from rubdx.datagen.rig import (IX2_ACC, I_NBL, I_SPE, I_SPPH, I_SPW, I_TH0, I_W, N_DOF, N_STATE, RigParams,
                               linearized_matrices, max_eigen_rate, parameter_vector, rig_rhs, slowest_decay_rate,
                               static_equilibrium, steady_state_initial)
from rubdx.datagen.rig_batch import LANES, batch_parameters, integrate_batch, lane_tips, workspace
from rubdx.datagen.sensor import blade_pass_tone, decimate, fir_half_length, sensor_chain

RK4_STABILITY_LIMIT = 2.78  # |lambda h| bound of classical RK4 on the imaginary axis (2*sqrt(2))
STABILITY_MARGIN = 0.5  # use at most half of it, so accuracy rather than stability sets the step
TRANSIENT_TIME_CONSTANTS = 5.0  # default: time constants of the slowest mode discarded
MAX_TRANSIENT_S = 4.0  # default upper bound of the discarded transient (s)
DEFAULT_BATCH_SIZE = 16  # records per lock-step batch of the vectorised kernel


def integration_factor(fs_hz: float, oversample: int, integration_rate_hz: float = 0.0) -> int:
    """The RK4 rate as a whole multiple of the output rate ``fs_hz`` (Hz): at least ``oversample``,
    and at least ``integration_rate_hz`` / ``fs_hz``, so that the step is set by the rig's physics
    (its stiffest mode, the blade contact's duration), not by the rate the signal is written at: a
    10.24 kHz dataset at 4x would step 24 us, past the stability bound of the rig's 9.2 kHz mode."""
    return max(int(oversample), math.ceil(integration_rate_hz / fs_hz - 1e-9))


def shaft_angles(vec: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``rig.shaft_angle`` over an array of times ``t`` (s): theta (rad) of the parameter vector ``vec``."""
    eps, wf, ph = vec[I_SPE], vec[I_SPW], vec[I_SPPH]
    if eps == 0.0:
        return vec[I_W] * t
    return vec[I_W] * (t + eps / wf * (np.sin(wf * t + ph) - np.sin(ph)))


rig_step, rig_integrate_states = make_rk4(rig_rhs)


class SimulationDiverged(RuntimeError):
    """A record's state became NaN/inf or ran away; the message names its parameters."""


@dataclass
class RigBatchResult:
    """Outputs of ``simulate_rig`` for n records of n_samples at fs_hz."""

    acceleration_m_s2: np.ndarray  # (n, n_samples) float32, casing x, through the sensor chain
    contact_passes: list[np.ndarray]  # per record, bool per blade pass of the whole revolutions
    contact_fraction: np.ndarray  # (n,) share of the passes of the whole revolutions with contact
    peak_contact_force_n: np.ndarray  # (n,)
    fs_hz: float
    displacement_m: np.ndarray | None = None  # (n, 2, n_samples) disk x, y about equilibrium
    diverged: np.ndarray | None = None  # (n,) bool, True where the record ran away (NaN signal)
    n_revolutions: np.ndarray | None = None  # (n,) R, whole revolutions counted
    blades_in_contact: np.ndarray | None = None  # (n,) distinct blades that touched in them
    max_interference_m: np.ndarray | None = None  # (n,) largest tip penetration into the block
    rub_work_j_per_rev: np.ndarray | None = None  # (n,) friction work at the block per revolution
    bearing_unloaded: np.ndarray | None = None  # (n,) bool, every ball unloaded at some instant
    min_loaded_balls: np.ndarray | None = None  # (n,) fewest loaded balls per row during the record
    transient_s: np.ndarray | None = None  # (n,) simulated time discarded before each record
    contact_impulse_n_s: list[np.ndarray] | None = None  # per record, per blade pass: the normal
    #   force's impulse, sum of f_n h over the pass's steps (N s; 0 without contact, contact_passes > 0)
    pass_blade: list[np.ndarray] | None = None  # per record, per blade pass: the passing blade's index

    @property
    def n_passes(self) -> np.ndarray:
        return np.array([len(c) for c in self.contact_passes])


@nb.njit(cache=True)
def _integrate_batch(P, tips, Y0, h, n_acc, s_rec0, s_rec1, s_out0, pass0, n_pass, keep_every,
                     q_eq, runaway_m, acc_out, disp_out, contact_out, peak_out, pen_out, work_out,
                     loaded_out, status_out):
    n_rec = P.shape[0]
    for r in range(n_rec):
        p = P[r]
        ex = tips[r]
        y = Y0[r].copy()
        k1 = np.empty(N_STATE)
        k2 = np.empty(N_STATE)
        k3 = np.empty(N_STATE)
        k4 = np.empty(N_STATE)
        ytmp = np.empty(N_STATE)
        peak = 0.0
        pen_max = 0.0
        work = 0.0
        min_loaded = 1 << 30
        status = 0
        r0, r1, o0 = s_rec0[r], s_rec1[r], s_out0[r]
        n_steps = o0 + n_acc
        for s in range(n_steps):
            t = s * h
            fn, npass, pen, power, loaded = rig_rhs(t, y, p, ex, k1)
            if s >= o0:
                acc_out[r, s - o0] = k1[IX2_ACC]
            if s >= r0 and s < r1:
                if loaded < min_loaded:
                    min_loaded = loaded
                if fn > 0.0:
                    idx = int(npass) - pass0[r]
                    if idx >= 0 and idx < n_pass[r]:
                        contact_out[r, idx] += fn * h  # the pass's normal-force impulse, N s
                        work += power * h
                    if fn > peak:
                        peak = fn
                    if pen > pen_max:
                        pen_max = pen
                if keep_every > 0 and (s - r0) % keep_every == 0:
                    j = (s - r0) // keep_every
                    if j < disp_out.shape[2]:
                        disp_out[r, 0, j] = y[0] - q_eq[r, 0]
                        disp_out[r, 1, j] = y[1] - q_eq[r, 1]
            dev = abs(y[0] - q_eq[r, 0]) + abs(y[1] - q_eq[r, 1])
            if not dev < runaway_m:  # also catches NaN
                status = 1
                break
            rig_step(t, y, h, p, ex, k1, k2, k3, k4, ytmp)
        peak_out[r] = peak
        pen_out[r] = pen_max
        work_out[r] = work
        loaded_out[r] = min_loaded
        status_out[r] = status


def _integrate_batched(P, tips, Y0, h, n_acc, s_rec0, s_rec1, s_out0, pass0, n_pass, keep_every, q_eq,
                       runaway_m, acc, disp, contact, peak, pen, work, loaded, status, batch_size):
    """``_integrate_batch``'s outputs from the batched kernel: records ordered by decreasing step
    count (then by position, so the order is deterministic), cut into batches of ``batch_size``."""
    n_steps = s_out0 + n_acc
    order = np.lexsort((np.arange(len(n_steps)), -n_steps))
    batch_size = min(batch_size, LANES)
    for first in range(0, len(order), batch_size):
        idx = order[first: first + batch_size]
        integrate_batch(workspace(batch_parameters(P[idx]), Y0[idx].T), lane_tips(tips[idx].T), idx,
                        h, n_acc, n_steps[idx], s_rec0[idx], s_rec1[idx], s_out0[idx], pass0[idx],
                        n_pass[idx], keep_every, q_eq[idx], runaway_m, acc, disp, contact, peak, pen, work,
                        loaded, status)


def whole_revolutions(speed_hz: float, duration_s: float) -> int:
    """R = floor(f_r T), the whole revolutions of a record (docs/contract.md), robust to rounding."""
    return int(math.floor(speed_hz * duration_s + 1e-9))


def _pass_grid(p: RigParams, vec: np.ndarray, t_start: float, duration_s: float) -> tuple[int, int, int]:
    """First global blade-pass index of the record's whole revolutions, their pass count N R and R.

    A pass belongs to them when its blade crosses the block centre at a shaft angle in
    [theta(t_start), theta(t_start) + 2 pi R); the tolerance keeps a crossing that falls on the
    edge (up to rounding) on the same side every time."""
    from rubdx.datagen.rig import shaft_angle

    pitch = 2 * math.pi / p.n_blades
    theta0, _ = shaft_angle(t_start, vec)
    g0 = (vec[I_TH0] + theta0) / pitch
    n_rev = whole_revolutions(p.speed_hz, duration_s)
    return math.ceil(g0 - 1e-9), n_rev * int(vec[I_NBL]), n_rev


def record_transient_s(p: RigParams, matrices, transient_s: float, time_constants: float,
                       max_transient_s: float) -> float:
    """Discarded time: ``time_constants`` / (slowest decay rate), within [transient_s, max_transient_s]."""
    rate = slowest_decay_rate(p, matrices)
    want = time_constants / rate if rate > 0 else max_transient_s
    return float(min(max(transient_s, want), max(transient_s, max_transient_s)))


def simulate_rig(
    params: Sequence[RigParams],
    fs_hz: float = 20480.0,
    duration_s: float = 1.0,
    transient_s: float = 0.5,
    oversample: int = 4,
    rngs: Sequence[np.random.Generator] | None = None,
    return_displacement: bool = False,
    runaway_m: float = 0.01,
    raise_on_divergence: bool = True,
    transient_time_constants: float = TRANSIENT_TIME_CONSTANTS,
    max_transient_s: float = MAX_TRANSIENT_S,
    batch_size: int = DEFAULT_BATCH_SIZE,
) -> RigBatchResult:
    """Simulate one casing-acceleration record per parameter set.

    fs_hz: output sampling rate (Hz); the RK4 step is 1 / (fs_hz * oversample) s.
    transient_s: the least simulated time discarded before the record starts (s); the discarded
    time is ``transient_time_constants`` time constants of the record's least-damped mode, between
    ``transient_s`` and ``max_transient_s`` (``transient_time_constants=0`` discards exactly
    ``transient_s``).
    rngs: one generator per record for the background and sensor noise (defaults to seed 0 each).
    runaway_m: a disk excursion beyond this (m) is a divergence (10 mm is ten times any clearance
    of the rig, so no physical record reaches it).
    batch_size: records integrated in lock-step by the vectorised kernel (``datagen.rig_batch``);
    a record's bytes do not depend on it, nor on the other records of the call. ``batch_size=0``
    runs the scalar reference kernel instead, one record at a time (the benchmark's baseline; it
    agrees with the batched one to rounding, not to the bit).
    Raises ``SimulationDiverged`` naming the record's parameters (or, with
    ``raise_on_divergence=False``, flags the record in ``diverged`` and fills its signal with NaN),
    and ``ValueError`` on a step that would make RK4 unstable.
    """
    params = list(params)
    if not params:
        raise ValueError("simulate_rig needs at least one parameter set")
    if fs_hz <= 0 or duration_s <= 0 or transient_s < 0 or oversample < 1 or transient_time_constants < 0:
        raise ValueError("need fs_hz > 0, duration_s > 0, transient_s >= 0, oversample >= 1, "
                         "transient_time_constants >= 0")
    if isinstance(batch_size, bool) or not isinstance(batch_size, (int, np.integer)) or batch_size < 0:
        raise ValueError(f"batch_size must be a whole number >= 0, got {batch_size!r}")
    if rngs is None:
        rngs = [np.random.default_rng(0) for _ in params]
    if len(rngs) != len(params):
        raise ValueError("one random generator per record is needed")
    n = len(params)
    h = 1.0 / (fs_hz * oversample)
    n_out = int(round(duration_s * fs_hz))
    pad = fir_half_length(oversample)
    n_acc = (n_out + 2 * pad) * oversample
    n_blades_max = max(p.n_blades for p in params)

    P = np.empty((n, len(parameter_vector(params[0]))))
    tips = np.zeros((n, n_blades_max))
    Y0 = np.empty((n, N_STATE))
    q_eq = np.empty((n, N_DOF))
    pass0 = np.empty(n, dtype=np.int64)
    n_pass = np.empty(n, dtype=np.int64)
    n_rev = np.empty(n, dtype=np.int64)
    s_rec0 = np.empty(n, dtype=np.int64)
    trans = np.empty(n)
    for i, p in enumerate(params):
        q = static_equilibrium(p)
        matrices = linearized_matrices(p, q)  # once per record: the stability check and the start
        rate = max_eigen_rate(p, matrices)
        if rate * h > STABILITY_MARGIN * RK4_STABILITY_LIMIT:
            raise ValueError(
                f"record {i}: step {h:.3g} s too long for the stiffest mode ({rate / (2 * np.pi):.0f} Hz,"
                f" |lambda h| = {rate * h:.2f}); raise integration_rate_hz (or oversample)")
        tr = transient_s if transient_time_constants == 0 else record_transient_s(
            p, matrices, transient_s, transient_time_constants, max_transient_s)
        s_rec0[i] = max(int(round(tr * fs_hz)), pad) * oversample
        trans[i] = s_rec0[i] * h
        q_eq[i] = q
        P[i] = parameter_vector(p, equilibrium_offset_x_m=q[0] - q[2], window=(s_rec0[i] * h, n_out / fs_hz))
        tips[i, : p.n_blades] = p.tip_errors_m
        Y0[i] = steady_state_initial(p, q, matrices)
        pass0[i], n_pass[i], n_rev[i] = _pass_grid(p, P[i], s_rec0[i] * h, n_out / fs_hz)
    s_rec1 = s_rec0 + n_out * oversample
    s_out0 = s_rec0 - pad * oversample

    acc = np.zeros((n, n_acc))
    keep_every = oversample if return_displacement else 0
    disp = np.zeros((n, 2, n_out if return_displacement else 0))
    contact = np.zeros((n, max(1, int(n_pass.max()))))  # per pass, the sum of f_n h over its steps
    peak = np.zeros(n)
    pen = np.zeros(n)
    work = np.zeros(n)
    loaded = np.zeros(n, dtype=np.int64)
    status = np.zeros(n, dtype=np.int64)
    if batch_size == 0:
        _integrate_batch(P, tips, Y0, h, n_acc, s_rec0, s_rec1, s_out0, pass0, n_pass, keep_every,
                         q_eq, runaway_m, acc, disp, contact, peak, pen, work, loaded, status)
    else:
        _integrate_batched(P, tips, Y0, h, n_acc, s_rec0, s_rec1, s_out0, pass0, n_pass, keep_every,
                           q_eq, runaway_m, acc, disp, contact, peak, pen, work, loaded, status, batch_size)
    bad = np.flatnonzero(status)
    if bad.size and raise_on_divergence:
        i = int(bad[0])
        raise SimulationDiverged(
            f"record {i} diverged (disk excursion beyond {runaway_m} m or non-finite state) "
            f"with parameters {params[i]}")

    dec = decimate(acc, oversample, axis=-1)
    true_acc = dec[:, pad: pad + n_out]
    signals = np.empty((n, n_out), dtype=np.float32)
    for i, p in enumerate(params):
        signals[i] = sensor_chain(true_acc[i], p, fs_hz, rngs[i], oversample)
        if p.aero_bpf_m_s2 > 0:
            theta = shaft_angles(P[i], trans[i] + np.arange(n_out) / fs_hz)
            signals[i] += blade_pass_tone(theta, p.n_blades, p.blade_phase_rad, p.aero_bpf_m_s2)
    signals[bad] = np.nan
    impulses = [contact[i, : n_pass[i]].copy() for i in range(n)]
    passes = [c > 0.0 for c in impulses]
    fraction = np.array([c.mean() if c.size else 0.0 for c in passes])
    pass_blade = [(-(pass0[i] + np.arange(n_pass[i]))) % params[i].n_blades for i in range(n)]
    blades = np.array([np.unique(b[c]).size for b, c in zip(pass_blade, passes)], dtype=np.int64)
    return RigBatchResult(
        acceleration_m_s2=signals,
        contact_passes=passes,
        contact_impulse_n_s=impulses,
        pass_blade=pass_blade,
        contact_fraction=fraction,
        peak_contact_force_n=peak,
        fs_hz=fs_hz,
        displacement_m=disp if return_displacement else None,
        diverged=status.astype(bool),
        n_revolutions=n_rev,
        blades_in_contact=blades,
        max_interference_m=pen,
        rub_work_j_per_rev=np.where(n_rev > 0, work / np.maximum(n_rev, 1), 0.0),
        bearing_unloaded=loaded == 0,
        min_loaded_balls=loaded,
        transient_s=trans,
    )


def dataset_simulate_kwargs(config: dict, fs_hz: float, duration_s: float) -> dict:
    """The ``simulate_rig`` arguments (but parameters and noise) a dataset's records were made with,
    from its manifest's ``config`` (conf/generate.yaml's defaults where an older one lacks a key)."""
    return dict(fs_hz=fs_hz, duration_s=duration_s, transient_s=float(config.get("transient_s", 0.5)),
                transient_time_constants=float(config.get("transient_time_constants", TRANSIENT_TIME_CONSTANTS)),
                max_transient_s=float(config.get("max_transient_s", MAX_TRANSIENT_S)),
                oversample=integration_factor(fs_hz, int(config.get("oversample", 4)),
                                              float(config.get("integration_rate_hz", 0.0))))
