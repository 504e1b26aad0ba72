"""The test-rig model: rotor-ball bearing-casing coupling of the paper's Fig. 1 as lumped masses.

Masses, each with x (horizontal, towards the rub block) and y (vertical, up) in m:
disk with blades M1, casing M2, shaft at the bearing M3, bearing outer ring Mw, pedestal Mb.
Links: M1-M3 shaft (K1, C1); M3-Mw Hertzian ball bearing (``datagen.bearing``), preloaded
(negative clearance), with contact damping on the loaded balls only; Mw-Mb ring-pedestal (Kt, Ct);
Mb-ground pedestal-foundation (Kf, Cf); M2-Mb casing support (Kc, Cc), which carries the thin
casing's local mode. Unbalance M1 e omega(t)^2 on the disk, gravity on every mass.

Modes the names set (default rig): ``casing_mode_hz`` sets Kc = M2 (2 pi f)^2, the casing's
mode on a rigid pedestal; on the model's pedestal (10 kg, itself on Kf) the mode lands about 1.095x
higher (3285 Hz for 3000). The pedestal-foundation mode is at about 193 Hz (Kf = 2e7 N/m carries
all 19.3 kg, and the ring and shaft stiffen it). ``natural_frequencies_hz`` gives them exactly.

Speed: the shaft angle is theta(t) = Omega_b [t + (eps / w_f) sin(w_f t + phi)] with a
slow speed fluctuation of relative amplitude eps (a fraction of a percent) at w_f; Omega_b is set so
that the MEAN speed over the record is exactly ``speed_hz`` (``parameter_vector``'s ``window``).
The cage turns at (1 - slip) times its kinematic ratio of theta (Randall & Antoni, MSSP 25, 2011:
rolling elements always slip, typically 1-2 %).

Blade-casing rub: blade k sits at theta_k = theta_0 + theta(t) + 2 pi k / N with tip radius
R + Delta_k (Delta_k its tip-length error). The rub block on the casing at theta = 0 has a flat
face normal to x, at R + delta_c from the axis when the rig sits in static equilibrium (delta_c
the nominal blade clearance). Penetration p = (R + Delta_k) cos(phi_k) + (x1 - x2) - (x1 - x2)_eq
- (R + delta_c) while the blade is within the block's half-width. Normal force (Hunt & Crossley,
J. Appl. Mech. 1975) F_N = k_c p (1 + chi dp/dt), never pulling; Coulomb friction f F_N against
the sliding tip (paper Eq. 3). The disk takes (-F_N, -f F_N), the casing the opposite. The block's
edges are rounded: over the outer ``EDGE_TAPER_FRACTION`` of its half-width the force is faded to 0
by a raised cosine, so a blade that leaves the block while still penetrating does not drop its
force in one step (with interferences capped at 0.1 mm, penetration ends within 2.3 deg of the
centre of the +-10 deg block anyway: R (1 - cos phi) = 0.1 mm at R = 125 mm).

This module is longer than 400 lines for one reason: the compiled right-hand side, the flat
parameter vector it reads and the static equilibrium and linearisation it starts from describe
one model and change together.
"""
from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields

import numba as nb
import numpy as np

from rubdx.datagen.bearing import ball_damping_n_s_m, bearing_force, cage_speed_ratio

GRAVITY_M_S2 = 9.80665  # standard gravity (CGPM 1901)

# --- layout of the flat parameter vector read by the compiled right-hand side -----------------
(I_M1, I_M2, I_M3, I_MW, I_MB, I_K1, I_C1, I_KN, I_AP, I_APC, I_APS, I_BCL, I_BZ, I_BROWS,
 I_CAGE, I_CB, I_KT, I_CT, I_KF, I_CF, I_KC, I_CC, I_W, I_UNB, I_UPH, I_NBL, I_RTIP, I_CLR,
 I_KCON, I_CHI, I_FRIC, I_HW, I_TH0, I_EX0, I_G, I_SPE, I_SPW, I_SPPH) = range(38)
N_PARAMS = 38
EDGE_TAPER_FRACTION = 0.25  # outer share of the block half-width over which the rub force fades out
N_DOF = 10  # x1 y1 x2 y2 x3 y3 xw yw xb yb
N_STATE = 2 * N_DOF
IX2_ACC = N_DOF + 2  # index of d(x2')/dt, the casing x-acceleration, in dy/dt


@dataclass(frozen=True)
class RigParams:
    """Physical parameters of one rig record (SI; units in the names). Defaults: ``conf/rig``."""

    speed_hz: float
    n_blades: int
    disk_mass_kg: float
    casing_mass_kg: float
    shaft_mass_kg: float
    ring_mass_kg: float
    pedestal_mass_kg: float
    shaft_stiffness_n_m: float
    shaft_damping_ratio: float
    bearing_hertz_n_m1_5: float
    bearing_pitch_radius_m: float
    bearing_center_distance_m: float
    bearing_contact_angle_deg: float
    bearing_ball_diameter_m: float
    bearing_balls_per_row: int
    bearing_rows: int
    bearing_clearance_m: float
    bearing_damping_n_s_m: float
    bearing_cage_slip: float
    ring_stiffness_n_m: float
    ring_damping_ratio: float
    pedestal_stiffness_n_m: float
    pedestal_damping_ratio: float
    casing_mode_hz: float
    casing_damping_ratio: float
    unbalance_grade_mm_s: float
    unbalance_phase_rad: float
    blade_tip_radius_m: float
    blade_clearance_m: float
    tip_errors_m: tuple[float, ...]
    contact_stiffness_n_m: float
    contact_damping_s_m: float
    friction_coefficient: float
    block_half_width_deg: float
    blade_phase_rad: float
    sensor_noise_rms_m_s2: float
    sensor_gain: float
    speed_fluctuation_frac: float = 0.0
    speed_fluctuation_hz: float = 1.0
    speed_fluctuation_phase_rad: float = 0.0
    background_rms_m_s2: float = 0.0
    background_mode_a_hz: float = 800.0
    background_mode_b_hz: float = 2500.0
    background_damping_ratio: float = 0.03
    mains_hz: float = 50.0
    mains_line_m_s2: float = 0.0
    aero_bpf_m_s2: float = 0.0
    # the background's amplitude spectrum as a table (log-spaced Hz, log10 relative amplitude) in place of
    # the two modes: a machine's healthy recordings measured by rubdx adapt (models.machine.background_floor)
    background_shape_hz: tuple[float, ...] = ()
    background_shape_log10: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        problems = []
        for f in fields(self):
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            for x in vals:
                if not isinstance(x, (int, float, np.integer, np.floating)) or not math.isfinite(x):
                    problems.append(f"{f.name}={v!r} is not a finite number")
                    break
        if problems:
            raise ValueError("rig: " + "; ".join(problems))
        positive = ["speed_hz", "n_blades", "disk_mass_kg", "casing_mass_kg", "shaft_mass_kg",
                    "ring_mass_kg", "pedestal_mass_kg", "shaft_stiffness_n_m",
                    "bearing_hertz_n_m1_5", "bearing_pitch_radius_m", "bearing_center_distance_m",
                    "bearing_ball_diameter_m", "bearing_balls_per_row", "bearing_rows",
                    "ring_stiffness_n_m", "pedestal_stiffness_n_m", "casing_mode_hz",
                    "blade_tip_radius_m", "contact_stiffness_n_m", "block_half_width_deg",
                    "sensor_gain", "speed_fluctuation_hz", "background_mode_a_hz",
                    "background_mode_b_hz", "background_damping_ratio", "mains_hz"]
        nonneg = ["shaft_damping_ratio", "bearing_damping_n_s_m", "bearing_cage_slip",
                  "speed_fluctuation_frac", "background_rms_m_s2", "mains_line_m_s2", "aero_bpf_m_s2",
                  "ring_damping_ratio", "pedestal_damping_ratio", "casing_damping_ratio",
                  "unbalance_grade_mm_s", "contact_damping_s_m", "friction_coefficient",
                  "sensor_noise_rms_m_s2"]
        problems += [f"{k} must be > 0, got {getattr(self, k)}" for k in positive if getattr(self, k) <= 0]
        problems += [f"{k} must be >= 0, got {getattr(self, k)}" for k in nonneg if getattr(self, k) < 0]
        problems += _shape_problems(self.background_shape_hz, self.background_shape_log10)
        if len(self.tip_errors_m) != self.n_blades:
            problems.append(f"tip_errors_m has {len(self.tip_errors_m)} values for {self.n_blades} blades")
        if not 0 < self.bearing_contact_angle_deg < 90:
            problems.append(f"bearing_contact_angle_deg must be in (0, 90), got {self.bearing_contact_angle_deg}")
        if self.n_blades > 0 and self.block_half_width_deg >= 180.0 / self.n_blades:
            problems.append(f"block_half_width_deg={self.block_half_width_deg} must be below half the blade "
                            f"pitch, 180/n_blades={180.0 / self.n_blades:.3g} (one blade on the block at a time)")
        if self.blade_tip_radius_m > 0 and self.blade_clearance_m <= -self.blade_tip_radius_m:
            problems.append("blade_clearance_m must be > -blade_tip_radius_m")
        if self.speed_fluctuation_frac >= 0.05:
            problems.append(f"speed_fluctuation_frac={self.speed_fluctuation_frac} must be below 0.05 "
                            "(the speed is nearly constant within a record)")
        if self.bearing_cage_slip >= 0.2:
            problems.append(f"bearing_cage_slip={self.bearing_cage_slip} must be below 0.2")
        if self.bearing_clearance_m <= -0.5 * self.bearing_center_distance_m:
            problems.append(f"bearing_clearance_m={self.bearing_clearance_m} is a preload beyond half of A_p")
        if problems:
            raise ValueError("rig: " + "; ".join(problems))

    @property
    def omega_rad_s(self) -> float:
        return 2.0 * math.pi * self.speed_hz

    @property
    def eccentricity_m(self) -> float:
        """ISO 1940-1 balance grade G = e * Omega (mm/s) -> mass eccentricity e in m."""
        return self.unbalance_grade_mm_s * 1e-3 / self.omega_rad_s

    def as_columns(self) -> dict:
        """Flat, parquet-ready dict: scalars as they are, tip errors and the background table as lists."""
        d = asdict(self)
        for key in TABLE_FIELDS:
            d[key] = list(getattr(self, key))
        return d


TABLE_FIELDS = ("tip_errors_m", "background_shape_hz", "background_shape_log10")  # tuple-valued fields


def rig_values_of_row(row) -> tuple[dict, list[str]]:
    """(the ``RigParams`` values of a records.parquet row, the fields it lacks): a field with a default
    that an older dataset's rows lack (``aero_bpf_m_s2``, session 23; the background table, session 24)
    had that default when the record was made."""
    values, missing = {}, []
    for f in fields(RigParams):
        if f.name in row:
            values[f.name] = row[f.name]
        elif f.default is not MISSING:
            values[f.name] = f.default
        else:
            missing.append(f.name)
    return values, missing


def _shape_problems(freqs: tuple, levels: tuple) -> list[str]:
    """What is wrong with a background table: not tuples, lengths that differ, fewer than two knots,
    frequencies not positive and increasing."""
    if not isinstance(freqs, tuple) or not isinstance(levels, tuple):
        return ["background_shape_hz and background_shape_log10 must be lists of numbers"]
    if len(freqs) != len(levels):
        return [f"background_shape_hz has {len(freqs)} knots, background_shape_log10 {len(levels)}"]
    if len(freqs) == 1 or (freqs and not (freqs[0] > 0 and all(b > a for a, b in zip(freqs, freqs[1:])))):
        return ["background_shape_hz must be empty or two or more increasing frequencies > 0"]
    return []


def _zeta_to_c(zeta: float, k: float, m: float) -> float:
    """Viscous coefficient for damping ratio zeta of a spring k on mass m: c = 2 zeta sqrt(k m)."""
    return 2.0 * zeta * math.sqrt(k * m)


def base_speed_rad_s(p: RigParams, window: tuple[float, float] | None = None) -> float:
    """Omega_b of the shaft angle theta(t) = Omega_b [t + (eps / w_f) sin(w_f t + phi)] such that the
    mean speed over ``window`` = (t0, T) in s is exactly 2 pi speed_hz (over all time without a window)."""
    w = p.omega_rad_s
    eps, wf = p.speed_fluctuation_frac, 2.0 * math.pi * p.speed_fluctuation_hz
    if window is None or eps == 0.0:
        return w
    t0, dur = window
    ph = p.speed_fluctuation_phase_rad
    return w / (1.0 + eps * (math.sin(wf * (t0 + dur) + ph) - math.sin(wf * t0 + ph)) / (wf * dur))


def parameter_vector(p: RigParams, equilibrium_offset_x_m: float = 0.0, unbalance: bool = True,
                     window: tuple[float, float] | None = None) -> np.ndarray:
    """The flat float64 vector that ``rig_rhs`` reads (derived quantities computed here).
    ``window`` = (t0, T): the record's start and length (s), over which the mean speed is speed_hz."""
    v = np.zeros(N_PARAMS)
    v[I_M1], v[I_M2], v[I_M3], v[I_MW], v[I_MB] = (
        p.disk_mass_kg, p.casing_mass_kg, p.shaft_mass_kg, p.ring_mass_kg, p.pedestal_mass_kg)
    v[I_K1] = p.shaft_stiffness_n_m
    v[I_C1] = _zeta_to_c(p.shaft_damping_ratio, p.shaft_stiffness_n_m, p.disk_mass_kg)
    a0 = math.radians(p.bearing_contact_angle_deg)
    v[I_KN] = p.bearing_hertz_n_m1_5
    v[I_AP] = p.bearing_center_distance_m
    v[I_APC] = p.bearing_center_distance_m * math.cos(a0)
    v[I_APS] = p.bearing_center_distance_m * math.sin(a0)
    v[I_BCL] = p.bearing_clearance_m
    v[I_BZ] = p.bearing_balls_per_row
    v[I_BROWS] = p.bearing_rows
    v[I_CAGE] = (1.0 - p.bearing_cage_slip) * cage_speed_ratio(p.bearing_ball_diameter_m,
                                                               p.bearing_pitch_radius_m, a0)
    v[I_CB] = ball_damping_n_s_m(p.bearing_damping_n_s_m, p.bearing_balls_per_row, p.bearing_rows, a0)
    v[I_KT] = p.ring_stiffness_n_m
    v[I_CT] = _zeta_to_c(p.ring_damping_ratio, p.ring_stiffness_n_m, p.ring_mass_kg)
    total = p.disk_mass_kg + p.casing_mass_kg + p.shaft_mass_kg + p.ring_mass_kg + p.pedestal_mass_kg
    v[I_KF] = p.pedestal_stiffness_n_m
    v[I_CF] = _zeta_to_c(p.pedestal_damping_ratio, p.pedestal_stiffness_n_m, total)
    kc = p.casing_mass_kg * (2.0 * math.pi * p.casing_mode_hz) ** 2
    v[I_KC] = kc
    v[I_CC] = _zeta_to_c(p.casing_damping_ratio, kc, p.casing_mass_kg)
    wb = base_speed_rad_s(p, window)
    v[I_W] = wb
    v[I_UNB] = p.disk_mass_kg * p.eccentricity_m * wb**2 if unbalance else 0.0
    v[I_UPH] = p.unbalance_phase_rad
    v[I_NBL] = p.n_blades
    v[I_RTIP] = p.blade_tip_radius_m
    v[I_CLR] = p.blade_clearance_m
    v[I_KCON] = p.contact_stiffness_n_m
    v[I_CHI] = p.contact_damping_s_m
    v[I_FRIC] = p.friction_coefficient
    v[I_HW] = math.radians(p.block_half_width_deg)
    v[I_TH0] = p.blade_phase_rad
    v[I_EX0] = equilibrium_offset_x_m
    v[I_G] = GRAVITY_M_S2
    v[I_SPE] = p.speed_fluctuation_frac
    v[I_SPW] = 2.0 * math.pi * p.speed_fluctuation_hz
    v[I_SPPH] = p.speed_fluctuation_phase_rad
    return v


@nb.njit(cache=True, inline="always")
def shaft_angle(t, p):
    """Shaft angle theta(t) (rad, 0 at t = 0) and speed d theta / dt (rad/s)."""
    eps = p[I_SPE]
    if eps == 0.0:
        return p[I_W] * t, p[I_W]
    wf = p[I_SPW]
    ph = p[I_SPPH]
    arg = wf * t + ph
    return (p[I_W] * (t + eps / wf * (math.sin(arg) - math.sin(ph))),
            p[I_W] * (1.0 + eps * math.cos(arg)))


@nb.njit(cache=True, inline="always")
def blade_contact(theta, w, x12, vx12, vy12, p, tips):
    """Rub of the blade nearest the block at shaft angle ``theta`` (rad) and speed ``w`` (rad/s).

    Returns (F_N, F_T, npass, pen, power): normal and friction force (N) on the casing, the
    global index of that blade pass (passes are numbered by the blade crossing theta=0), the
    tip penetration (m, 0 without contact) and the friction power |F_T| x sliding speed (W)."""
    n_bl = p[I_NBL]
    pitch = 2.0 * math.pi / n_bl
    g = (p[I_TH0] + theta) / pitch
    npass = math.floor(g + 0.5)
    phi = (g - npass) * pitch  # angle of the nearest blade from the block centre
    hw = p[I_HW]
    aphi = abs(phi)
    if aphi >= hw:
        return 0.0, 0.0, npass, 0.0, 0.0
    k = int((-npass) % n_bl)
    r_tip = p[I_RTIP] + tips[k]
    cphi = math.cos(phi)
    pen = r_tip * cphi + (x12 - p[I_EX0]) - (p[I_RTIP] + p[I_CLR])
    if pen <= 0.0:
        return 0.0, 0.0, npass, 0.0, 0.0
    sphi = math.sin(phi)
    pen_rate = -r_tip * w * sphi + vx12
    fn = p[I_KCON] * pen * (1.0 + p[I_CHI] * pen_rate)
    if fn <= 0.0:
        return 0.0, 0.0, npass, 0.0, 0.0
    edge = hw * (1.0 - EDGE_TAPER_FRACTION)
    if aphi > edge:  # rounded block edge: raised-cosine fade of the force to 0 at the edge
        fn *= 0.5 * (1.0 + math.cos(math.pi * (aphi - edge) / (hw - edge)))
    slide = r_tip * w * cphi + vy12  # tip speed along the block face (+y for omega > 0)
    ft = p[I_FRIC] * fn if slide >= 0.0 else -p[I_FRIC] * fn
    return fn, ft, npass, pen, abs(ft * slide)


@nb.njit(cache=True)
def rig_rhs(t, y, p, tips, dydt):
    """dy/dt of the rig; y = 10 displacements (m) then 10 velocities (m/s).

    Returns (F_N, npass, pen, power, loaded): the rub's normal force (N), blade-pass index,
    penetration (m) and friction power (W) (``blade_contact``), and the number of loaded balls
    per bearing row (0: the inner ring floats, the bearing has lost its preload)."""
    x1, y1, x2, y2, x3, y3, xw, yw, xb, yb = y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7], y[8], y[9]
    u1, v1, u2, v2, u3, v3, uw, vw, ub, vb = (
        y[10], y[11], y[12], y[13], y[14], y[15], y[16], y[17], y[18], y[19])
    g = p[I_G]
    # shaft M1-M3
    fsx = -p[I_K1] * (x1 - x3) - p[I_C1] * (u1 - u3)
    fsy = -p[I_K1] * (y1 - y3) - p[I_C1] * (v1 - v3)
    theta, w = shaft_angle(t, p)
    # unbalance on the disk, m e omega(t)^2 (I_UNB holds m e Omega_b^2)
    ang = theta + p[I_UPH]
    rel = w / p[I_W]
    fux = p[I_UNB] * rel * rel * math.cos(ang)
    fuy = p[I_UNB] * rel * rel * math.sin(ang)
    # ball bearing M3 (inner) - Mw (outer), contact damping on the loaded balls
    fbx, fby, loaded = bearing_force(x3 - xw, y3 - yw, u3 - uw, v3 - vw, p[I_CAGE] * theta, p[I_KN],
                                     p[I_APC], p[I_APS], p[I_AP], p[I_BCL], p[I_BZ], p[I_BROWS], p[I_CB])
    # ring-pedestal, pedestal-foundation, casing-pedestal
    ftx = -p[I_KT] * (xw - xb) - p[I_CT] * (uw - ub)
    fty = -p[I_KT] * (yw - yb) - p[I_CT] * (vw - vb)
    ffx = -p[I_KF] * xb - p[I_CF] * ub
    ffy = -p[I_KF] * yb - p[I_CF] * vb
    fcx = -p[I_KC] * (x2 - xb) - p[I_CC] * (u2 - ub)
    fcy = -p[I_KC] * (y2 - yb) - p[I_CC] * (v2 - vb)
    # blade-casing rub
    fn, ft, npass, pen, power = blade_contact(theta, w, x1 - x2, u1 - u2, v1 - v2, p, tips)
    m1, m2, m3, mw, mb = p[I_M1], p[I_M2], p[I_M3], p[I_MW], p[I_MB]
    for i in range(N_DOF):
        dydt[i] = y[N_DOF + i]
    dydt[10] = (fsx + fux - fn) / m1
    dydt[11] = (fsy + fuy - ft) / m1 - g
    dydt[12] = (fcx + fn) / m2
    dydt[13] = (fcy + ft) / m2 - g
    dydt[14] = (-fsx + fbx) / m3
    dydt[15] = (-fsy + fby) / m3 - g
    dydt[16] = (-fbx + ftx) / mw
    dydt[17] = (-fby + fty) / mw - g
    dydt[18] = (-ftx + ffx - fcx) / mb
    dydt[19] = (-fty + ffy - fcy) / mb - g
    return fn, npass, pen, power, loaded


def static_equilibrium(p: RigParams) -> np.ndarray:
    """Displacements (10,) in m of the rig at rest under gravity, no unbalance, no contact.

    The load path is a chain, so each link carries the weight hanging on it; only the Hertzian
    bearing needs a root find (its vertical force for a vertical inner-ring offset)."""
    v = parameter_vector(p)
    g = GRAVITY_M_S2
    m1, m2, m3, mw, mb = p.disk_mass_kg, p.casing_mass_kg, p.shaft_mass_kg, p.ring_mass_kg, p.pedestal_mass_kg
    load = (m1 + m3) * g

    def residual(dy: float) -> float:
        return bearing_force(0.0, dy, 0.0, 0.0, 0.0, v[I_KN], v[I_APC], v[I_APS], v[I_AP], v[I_BCL],
                             v[I_BZ], v[I_BROWS], 0.0)[1] - load

    # the inner ring sinks by dy < 0; start the bracket at the play (none for a preload) and widen
    lo = -(max(p.bearing_clearance_m, 0.0) / math.cos(math.radians(p.bearing_contact_angle_deg)) + 1e-9)
    for _ in range(60):
        if residual(lo) >= 0:
            break
        lo *= 2.0
    else:
        raise ValueError(f"rig: bearing cannot carry the rotor weight ({load:.1f} N)")
    if lo < -1e-2:
        raise ValueError(f"rig: bearing cannot carry the rotor weight ({load:.1f} N)")
    from scipy.optimize import brentq  # here: scipy.optimize is 0.4 s of `rubdx generate`'s start

    dy = brentq(residual, lo, 0.0, xtol=1e-16, rtol=1e-14, maxiter=200)
    yb = -(m1 + m2 + m3 + mw + mb) * g / p.pedestal_stiffness_n_m
    yw = yb - (m1 + m3 + mw) * g / p.ring_stiffness_n_m
    y3 = yw + dy
    y1 = y3 - m1 * g / p.shaft_stiffness_n_m
    y2 = yb - m2 * g / v[I_KC]
    q = np.zeros(N_DOF)
    q[[1, 3, 5, 7, 9]] = [y1, y2, y3, yw, yb]
    return q


def linearized_matrices(p: RigParams, q_eq: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Jacobian blocks about static equilibrium: (A_q, A_v) with d(velocity)/dt = A_q dq + A_v dv.

    Central differences of the compiled right-hand side at t = 0, with unbalance and blade contact
    off (a blade may sit on the block at t = 0; the linear rig is the contact-free one)."""
    if q_eq is None:
        q_eq = static_equilibrium(p)
    vec = parameter_vector(p, unbalance=False)
    vec[I_KCON] = 0.0
    tips = np.asarray(p.tip_errors_m, dtype=np.float64)
    y0 = np.concatenate([q_eq, np.zeros(N_DOF)])
    jac = np.empty((N_DOF, N_STATE))
    f_plus, f_minus = np.empty(N_STATE), np.empty(N_STATE)
    for j in range(N_STATE):
        step = 1e-9 if j < N_DOF else 1e-6
        yp, ym = y0.copy(), y0.copy()
        yp[j] += step
        ym[j] -= step
        rig_rhs(0.0, yp, vec, tips, f_plus)
        rig_rhs(0.0, ym, vec, tips, f_minus)
        jac[:, j] = (f_plus[N_DOF:] - f_minus[N_DOF:]) / (2 * step)
    return jac[:, :N_DOF], jac[:, N_DOF:]


def natural_frequencies_hz(p: RigParams) -> np.ndarray:
    """Damped natural frequencies (Hz, ascending, one per conjugate pair) of the linearised rig."""
    aq, av = linearized_matrices(p)
    a = np.block([[np.zeros((N_DOF, N_DOF)), np.eye(N_DOF)], [aq, av]])
    lam = np.linalg.eigvals(a)
    im = np.sort(lam.imag[lam.imag > 1e-6])
    return im / (2 * np.pi)


def slowest_decay_rate(p: RigParams, matrices: tuple[np.ndarray, np.ndarray] | None = None) -> float:
    """min(-Re lambda) (1/s) over the contact-free linearised rig's modes: the decay rate of its
    least-damped mode (a transient decays as exp(-rate t); zeta omega_n for a lightly damped mode)."""
    aq, av = linearized_matrices(p) if matrices is None else matrices
    a = np.block([[np.zeros((N_DOF, N_DOF)), np.eye(N_DOF)], [aq, av]])
    return float(np.min(-np.linalg.eigvals(a).real))


def max_eigen_rate(p: RigParams, matrices: tuple[np.ndarray, np.ndarray] | None = None) -> float:
    """Largest |lambda| (1/s) of the linearised rig including the blade contact stiffness acting
    (the stiffest state the integrator meets); RK4 is stable for |lambda| h <= 2.78.
    ``matrices``: ``linearized_matrices(p)`` when the caller has them already."""
    aq, av = linearized_matrices(p) if matrices is None else matrices
    # the contact spring couples disk x and casing x while a blade is on the block
    kc = p.contact_stiffness_n_m
    aq = aq.copy()
    aq[0, 0] -= kc / p.disk_mass_kg
    aq[0, 2] += kc / p.disk_mass_kg
    aq[2, 2] -= kc / p.casing_mass_kg
    aq[2, 0] += kc / p.casing_mass_kg
    a = np.block([[np.zeros((N_DOF, N_DOF)), np.eye(N_DOF)], [aq, av]])
    return float(np.max(np.abs(np.linalg.eigvals(a))))


def steady_state_initial(p: RigParams, q_eq: np.ndarray,
                         matrices: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """State (20,) at t = 0 of the linearised rig's steady unbalance response about equilibrium.

    Solves (-w^2 I - i w A_v - A_q) Q = F/M for the harmonic amplitude Q, so the integration
    starts on the forced orbit and the transient to discard is only the nonlinear part."""
    aq, av = linearized_matrices(p, q_eq) if matrices is None else matrices
    w = p.omega_rad_s
    force = np.zeros(N_DOF, dtype=complex)
    f0 = p.eccentricity_m * w**2 * np.exp(1j * p.unbalance_phase_rad)  # per unit disk mass
    force[0], force[1] = f0, -1j * f0
    amp = np.linalg.solve(-w**2 * np.eye(N_DOF) - 1j * w * av - aq, force)
    return np.concatenate([q_eq + amp.real, (1j * w * amp).real])


RIG_CONFIG_ONLY_KEYS = ("tip_error_std_m", "tip_seed")


def rig_params(cfg, **overrides) -> RigParams:
    """``RigParams`` from a ``conf/rig`` mapping plus overrides (keys as in ``RigParams``).

    When ``tip_errors_m`` is not given, the N tip errors are drawn from a normal distribution of
    std ``tip_error_std_m`` (m) with seed ``tip_seed``. Unknown or missing keys are refused by name.
    """
    d = dict(cfg)
    d.update(overrides)
    names = {f.name for f in fields(RigParams)}
    unknown = sorted(set(d) - names - set(RIG_CONFIG_ONLY_KEYS))
    if unknown:
        raise ValueError(f"rig: unknown key(s) {unknown}")
    std = d.pop("tip_error_std_m", None)
    seed = d.pop("tip_seed", None)
    if d.get("tip_errors_m") is None:
        if std is None or seed is None or "n_blades" not in d:
            raise ValueError("rig: give tip_errors_m, or tip_error_std_m, tip_seed and n_blades")
        if not std >= 0:
            raise ValueError(f"rig: tip_error_std_m must be >= 0, got {std}")
        d["tip_errors_m"] = tuple(np.random.default_rng(int(seed)).normal(0.0, std, int(d["n_blades"])))
    else:
        d["tip_errors_m"] = tuple(float(v) for v in d["tip_errors_m"])
    for key in TABLE_FIELDS[1:]:
        if not isinstance(d.get(key), (str, bytes)) and hasattr(d.get(key), "__len__"):
            d[key] = tuple(float(v) for v in d[key])
    missing = sorted(names - set(d))
    if missing:
        raise ValueError(f"rig: missing key(s) {missing}")
    for key in ("n_blades", "bearing_balls_per_row", "bearing_rows"):
        value = d[key]
        if not isinstance(value, (int, float, np.integer, np.floating)) or float(value) != int(value):
            raise ValueError(f"rig: {key} must be a whole number, got {value!r}")
        d[key] = int(value)
    return RigParams(**d)
