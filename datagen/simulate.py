"""Batch simulation of the test rig: casing acceleration records with their contact statistics.

``simulate_rig`` integrates each record with fixed-step RK4 (``datagen.integrator``) at
``fs_hz * oversample`` from the linear steady state, discards ``transient_s``, runs the record and
passes the casing x-acceleration through the sensor chain (``datagen.sensor``). The records of a
batch run one after another in one compiled call (one core); parallelism is by processes, one batch
each (``datagen.generate``), so a record's bits never depend on how the work was split.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numba as nb
import numpy as np

from rubdx.datagen.integrator import make_rk4
from rubdx.datagen.rig import (IX2_ACC, I_NBL, I_TH0, I_W, N_DOF, N_STATE, RigParams, linearized_matrices,
                         max_eigen_rate, parameter_vector, rig_rhs, static_equilibrium, steady_state_initial)
from rubdx.datagen.sensor import add_sensor, decimate, fir_half_length

RK4_STABILITY_LIMIT = 2.78  # |lambda h| bound of classical RK4 on the imaginary axis (2*sqrt(2))
STABILITY_MARGIN = 0.5  # use at most half of it, so accuracy rather than stability sets the step


rig_step, rig_integrate_states = make_rk4(rig_rhs)


class SimulationDiverged(RuntimeError):
    """A record's state became NaN/inf or ran away; the message names its parameters."""


@dataclass
class RigBatchResult:
    """Outputs of ``simulate_rig`` for n records of n_samples at fs_hz."""

    acceleration_m_s2: np.ndarray  # (n, n_samples) float32, casing x, through the sensor chain
    contact_passes: list[np.ndarray]  # per record, bool per blade pass of the record
    contact_fraction: np.ndarray  # (n,)
    peak_contact_force_n: np.ndarray  # (n,)
    fs_hz: float
    displacement_m: np.ndarray | None = None  # (n, 2, n_samples) disk x, y about equilibrium
    diverged: np.ndarray | None = None  # (n,) bool, True where the record ran away (NaN signal)

    @property
    def n_passes(self) -> np.ndarray:
        return np.array([len(c) for c in self.contact_passes])


@nb.njit(cache=True)
def _integrate_batch(P, tips, Y0, h, n_steps, s_rec0, s_rec1, s_out0, pass0, n_pass, keep_every,
                     q_eq, runaway_m, acc_out, disp_out, contact_out, peak_out, status_out):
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
        pitch = 2.0 * math.pi / p[I_NBL]
        peak = 0.0
        status = 0
        for s in range(n_steps):
            t = s * h
            fn = rig_rhs(t, y, p, ex, k1)
            if s >= s_out0:
                acc_out[r, s - s_out0] = k1[IX2_ACC]
            if s >= s_rec0 and s < s_rec1:
                if fn > 0.0:
                    g = (p[I_TH0] + p[I_W] * t) / pitch
                    idx = int(math.floor(g + 0.5)) - pass0[r]
                    if idx >= 0 and idx < n_pass[r]:
                        contact_out[r, idx] = 1
                    if fn > peak:
                        peak = fn
                if keep_every > 0 and (s - s_rec0) % keep_every == 0:
                    j = (s - s_rec0) // keep_every
                    if j < disp_out.shape[2]:
                        disp_out[r, 0, j] = y[0] - q_eq[r, 0]
                        disp_out[r, 1, j] = y[1] - q_eq[r, 1]
            dev = abs(y[0] - q_eq[r, 0]) + abs(y[1] - q_eq[r, 1])
            if not dev < runaway_m:  # also catches NaN
                status = 1
                break
            rig_step(t, y, h, p, ex, k1, k2, k3, k4, ytmp)
        peak_out[r] = peak
        status_out[r] = status


def _pass_grid(p: RigParams, t_start: float, duration_s: float) -> tuple[int, int]:
    """First global blade-pass index centred in the record and the number of passes in it."""
    pitch = 2 * math.pi / p.n_blades
    g0 = (p.blade_phase_rad + p.omega_rad_s * t_start) / pitch
    g1 = (p.blade_phase_rad + p.omega_rad_s * (t_start + duration_s)) / pitch
    # a pass belongs to the record when its centre lies in [start, end); the tolerance keeps a
    # centre that falls on an edge (up to rounding) on the same side every time
    first = math.ceil(g0 - 1e-9)
    return first, math.ceil(g1 - 1e-9) - first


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
) -> RigBatchResult:
    """Simulate one casing-acceleration record per parameter set.

    fs_hz: output sampling rate (Hz); the RK4 step is 1 / (fs_hz * oversample) s.
    transient_s: simulated time discarded before the record starts (s).
    rngs: one generator per record for the sensor noise (defaults to seed 0 for each).
    runaway_m: a disk excursion beyond this (m) is a divergence (10 mm is ten times any clearance
    of the rig, so no physical record reaches it).
    Raises ``SimulationDiverged`` naming the record's parameters (or, with
    ``raise_on_divergence=False``, flags the record in ``diverged`` and fills its signal with NaN),
    and ``ValueError`` on a step that would make RK4 unstable.
    """
    params = list(params)
    if not params:
        raise ValueError("simulate_rig needs at least one parameter set")
    if fs_hz <= 0 or duration_s <= 0 or transient_s < 0 or oversample < 1:
        raise ValueError("need fs_hz > 0, duration_s > 0, transient_s >= 0, oversample >= 1")
    if rngs is None:
        rngs = [np.random.default_rng(0) for _ in params]
    if len(rngs) != len(params):
        raise ValueError("one random generator per record is needed")
    n = len(params)
    h = 1.0 / (fs_hz * oversample)
    n_out = int(round(duration_s * fs_hz))
    pad = fir_half_length(oversample)
    s_rec0 = int(round(transient_s * fs_hz)) * oversample
    s_rec1 = s_rec0 + n_out * oversample
    s_out0 = max(0, s_rec0 - pad * oversample)
    n_steps = s_rec1 + pad * oversample
    n_blades_max = max(p.n_blades for p in params)

    P = np.empty((n, len(parameter_vector(params[0]))))
    tips = np.zeros((n, n_blades_max))
    Y0 = np.empty((n, N_STATE))
    q_eq = np.empty((n, N_DOF))
    pass0 = np.empty(n, dtype=np.int64)
    n_pass = np.empty(n, dtype=np.int64)
    for i, p in enumerate(params):
        q = static_equilibrium(p)
        matrices = linearized_matrices(p, q)  # once per record: the stability check and the start
        rate = max_eigen_rate(p, matrices)
        if rate * h > STABILITY_MARGIN * RK4_STABILITY_LIMIT:
            raise ValueError(
                f"record {i}: step {h:.3g} s too long for the stiffest mode ({rate / (2 * np.pi):.0f} Hz,"
                f" |lambda h| = {rate * h:.2f}); raise oversample")
        q_eq[i] = q
        P[i] = parameter_vector(p, equilibrium_offset_x_m=q[0] - q[2])
        tips[i, : p.n_blades] = p.tip_errors_m
        Y0[i] = steady_state_initial(p, q, matrices)
        pass0[i], n_pass[i] = _pass_grid(p, s_rec0 * h, n_out / fs_hz)

    acc = np.zeros((n, n_steps - s_out0))
    keep_every = oversample if return_displacement else 0
    disp = np.zeros((n, 2, n_out if return_displacement else 0))
    contact = np.zeros((n, int(n_pass.max())), dtype=np.uint8)
    peak = np.zeros(n)
    status = np.zeros(n, dtype=np.int64)
    _integrate_batch(P, tips, Y0, h, n_steps, s_rec0, s_rec1, s_out0, pass0, n_pass, keep_every,
                     q_eq, runaway_m, acc, disp, contact, peak, status)
    bad = np.flatnonzero(status)
    if bad.size and raise_on_divergence:
        i = int(bad[0])
        raise SimulationDiverged(
            f"record {i} diverged (disk excursion beyond {runaway_m} m or non-finite state) "
            f"with parameters {params[i]}")

    dec = decimate(acc, oversample, axis=-1)
    start = (s_rec0 - s_out0) // oversample
    true_acc = dec[:, start: start + n_out]
    signals = np.empty((n, n_out), dtype=np.float32)
    for i, p in enumerate(params):
        signals[i] = add_sensor(true_acc[i], p.sensor_gain, p.sensor_noise_rms_m_s2, rngs[i])
    signals[bad] = np.nan
    passes = [contact[i, : n_pass[i]].astype(bool) for i in range(n)]
    fraction = np.array([c.mean() if c.size else 0.0 for c in passes])
    return RigBatchResult(
        acceleration_m_s2=signals,
        contact_passes=passes,
        contact_fraction=fraction,
        peak_contact_force_n=peak,
        fs_hz=fs_hz,
        displacement_m=disp if return_displacement else None,
        diverged=status.astype(bool),
    )
