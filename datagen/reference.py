"""A rig's healthy 1X: the casing's linear steady response to a small, healthy unbalance.

Vibration practice judges unbalance by the change of 1X from the machine's own healthy baseline
(ISO 20816-1 Annex: changes from a reference value), not by one absolute level. For a simulated
record the baseline is known exactly: the linearised rig (``rig.linearized_matrices`` about its
static equilibrium) driven by the unbalance of a reference grade, solved as in
``rig.steady_state_initial`` (-w^2 I - i w A_v - A_q) Q = F / M, and read at the casing's x
acceleration w^2 |Q_x2|, times the sensor gain.
"""
from __future__ import annotations

import numpy as np

from rubdx.datagen.rig import N_DOF, RigParams, linearized_matrices, static_equilibrium

REFERENCE_GRADE_MM_S = 1.0  # geometric middle of the healthy grades drawn, G0.4-G2.5 (ISO 1940-1 G1 class)
I_X2 = 2  # degree of freedom of the casing's x displacement (x1 y1 x2 ...)


def linear_casing_1x_m_s2(p: RigParams, grade_mm_s: float = REFERENCE_GRADE_MM_S) -> float:
    """Peak 1X casing x-acceleration (m/s^2 at the sensor) of the linearised rig ``p`` at
    unbalance grade ``grade_mm_s`` (ISO 1940-1 e*Omega, mm/s)."""
    w = p.omega_rad_s
    aq, av = linearized_matrices(p, static_equilibrium(p))
    force = np.zeros(N_DOF, dtype=complex)
    f0 = grade_mm_s * 1e-3 / w * w**2  # eccentricity e = G / Omega; force per unit disk mass e w^2
    force[0], force[1] = f0, -1j * f0
    amp = np.linalg.solve(-w**2 * np.eye(N_DOF) - 1j * w * av - aq, force)
    return float(p.sensor_gain * w**2 * abs(amp[I_X2]))


def healthy_1x_of_records(records) -> np.ndarray:
    """``linear_casing_1x_m_s2`` at the reference grade for every row of a DATASET's
    records.parquet (each row holds every ``RigParams`` field, or an older dataset's defaulted ones
    take their defaults: ``rig_values_of_row``)."""
    from rubdx.datagen.rig import rig_params, rig_values_of_row

    _, missing = rig_values_of_row(dict.fromkeys(records.columns))
    if missing:
        raise ValueError(f"records lack the rig column(s) {missing}: not a dataset of this simulator")
    return np.array([linear_casing_1x_m_s2(rig_params(rig_values_of_row(r)[0]))
                     for r in records.to_dict("records")])
