"""The paper's rotor-stator rub model: an unbalanced Jeffcott rotor in a rigid-ring casing.

Dimensional form, Eq. (1)-(3): penalty normal force F_N = K_r (r - delta) for r >= delta, Coulomb
friction F_T = f F_N, with the paper's friction lever factor (1 + R/r). Dimensionless form, Eq. (4),
with tau = omega t and lengths in units of the clearance delta. Analytic no-rub steady state, Eq. (7).
The paper's unbalance phase alpha is kept (alpha = 0 gives Eq. 4 exactly).
"""
from __future__ import annotations

from dataclasses import dataclass, asdict

import numba as nb
import numpy as np

from rubdx.datagen.integrator import make_rk4


@dataclass(frozen=True)
class JeffcottParams:
    """Dimensionless parameters of Eq. (4) (definitions below Eq. 3 of the paper)."""

    speed_ratio: float  # Omega = omega / omega_0
    rho: float  # e / delta, unbalance eccentricity over clearance
    d: float  # C_1 / (2 sqrt(m K_r)), rotor damping
    xi: float  # C_r / (2 sqrt(m K_r)), casing radial damping
    beta: float  # sqrt(K_1 / K_r)
    beta1: float = 1.0  # K_x / K_1
    beta2: float = 1.0  # K_y / K_1
    friction: float = 0.1  # Coulomb friction factor f
    gamma: float = 0.0  # R / delta, the paper's friction lever term
    gravity: float = 0.0  # s = g / (delta omega^2)
    alpha_rad: float = 0.0  # unbalance direction angle

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not np.isfinite(value):
                raise ValueError(f"jeffcott.{name} must be finite, got {value}")
        for name in ("speed_ratio", "beta", "beta1", "beta2"):
            if getattr(self, name) <= 0:
                raise ValueError(f"jeffcott.{name} must be > 0, got {getattr(self, name)}")
        for name in ("rho", "d", "xi", "friction", "gamma", "gravity"):
            if getattr(self, name) < 0:
                raise ValueError(f"jeffcott.{name} must be >= 0, got {getattr(self, name)}")

    def vector(self) -> np.ndarray:
        return np.array(
            [self.speed_ratio, self.rho, self.d, self.xi, self.beta, self.beta1, self.beta2,
             self.friction, self.gamma, self.gravity, self.alpha_rad],
            dtype=np.float64,
        )


@dataclass(frozen=True)
class JeffcottDimensional:
    """Dimensional parameters of Eq. (1), SI units."""

    mass_kg: float
    shaft_stiffness_x_n_m: float  # K_x
    shaft_stiffness_y_n_m: float  # K_y
    shaft_damping_n_s_m: float  # C_1
    casing_stiffness_n_m: float  # K_r
    casing_damping_n_s_m: float  # C_r
    clearance_m: float  # delta
    eccentricity_m: float  # e
    speed_rad_s: float  # omega
    friction: float  # f
    rotor_radius_m: float  # R
    gravity_m_s2: float = 0.0
    alpha_rad: float = 0.0

    def vector(self) -> np.ndarray:
        return np.array(
            [self.mass_kg, self.shaft_stiffness_x_n_m, self.shaft_stiffness_y_n_m,
             self.shaft_damping_n_s_m, self.casing_stiffness_n_m, self.casing_damping_n_s_m,
             self.clearance_m, self.eccentricity_m, self.speed_rad_s, self.friction,
             self.rotor_radius_m, self.gravity_m_s2, self.alpha_rad],
            dtype=np.float64,
        )

    def dimensionless(self) -> JeffcottParams:
        """Map to Eq. (4) with the paper's definitions (K_1 = (K_x + K_y) / 2)."""
        m, kr = self.mass_kg, self.casing_stiffness_n_m
        k1 = 0.5 * (self.shaft_stiffness_x_n_m + self.shaft_stiffness_y_n_m)
        omega0 = np.sqrt(k1 / m)
        return JeffcottParams(
            speed_ratio=self.speed_rad_s / omega0,
            rho=self.eccentricity_m / self.clearance_m,
            d=self.shaft_damping_n_s_m / (2 * np.sqrt(m * kr)),
            xi=self.casing_damping_n_s_m / (2 * np.sqrt(m * kr)),
            beta=np.sqrt(k1 / kr),
            beta1=self.shaft_stiffness_x_n_m / k1,
            beta2=self.shaft_stiffness_y_n_m / k1,
            friction=self.friction,
            gamma=self.rotor_radius_m / self.clearance_m,
            gravity=self.gravity_m_s2 / (self.clearance_m * self.speed_rad_s**2),
            alpha_rad=self.alpha_rad,
        )


@nb.njit(cache=True)
def rhs_dimensionless(tau, y, p, extra, dydt):
    """Eq. (4): y = (x, y, x', y') in units of delta, derivatives with respect to tau = omega t."""
    om, rho, d, xi, beta, b1, b2, f, gamma, s, alpha = (
        p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10])
    x, yy, vx, vy = y[0], y[1], y[2], y[3]
    nu = np.sqrt(x * x + yy * yy)
    damp = 2.0 * d / (om * beta)
    ax = rho * np.cos(tau + alpha) - damp * vx - b1 / (om * om) * x
    ay = rho * np.sin(tau + alpha) - s - damp * vy - b2 / (om * om) * yy
    fn = 0.0
    if nu >= 1.0:
        c, sn = x / nu, yy / nu
        kc = 1.0 / (om * om * beta * beta)
        fn = kc * (nu - 1.0)
        lever = 1.0 + gamma / nu
        ax += -2.0 * xi / (om * beta) * vx - kc * (x - c) + f * fn * lever * sn
        ay += -2.0 * xi / (om * beta) * vy - kc * (yy - sn) - f * fn * lever * c
    dydt[0] = vx
    dydt[1] = vy
    dydt[2] = ax
    dydt[3] = ay
    return fn


@nb.njit(cache=True)
def rhs_dimensional(t, y, p, extra, dydt):
    """Eq. (1)-(3): y = (X, Y, X', Y') in m and m/s; returns the normal rub force F_N in N."""
    m, kx, ky, c1, kr, cr, delta, e, w, f, big_r, g, alpha = (
        p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], p[9], p[10], p[11], p[12])
    x, yy, vx, vy = y[0], y[1], y[2], y[3]
    r = np.sqrt(x * x + yy * yy)
    fx = m * w * w * e * np.cos(w * t + alpha) - c1 * vx - kx * x
    fy = m * w * w * e * np.sin(w * t + alpha) - m * g - c1 * vy - ky * yy
    fn = 0.0
    if r >= delta:
        c, sn = x / r, yy / r
        fn = kr * (r - delta)
        ft = f * fn
        lever = 1.0 + big_r / r
        fx += -cr * vx - kr * (x - delta * c) + ft * lever * sn
        fy += -cr * vy - kr * (yy - delta * sn) - ft * lever * c
    dydt[0] = vx
    dydt[1] = vy
    dydt[2] = fx / m
    dydt[3] = fy / m
    return fn


_, integrate_dimensionless = make_rk4(rhs_dimensionless)
_, integrate_dimensional = make_rk4(rhs_dimensional)


def steady_state_amplitude_phase(params: JeffcottParams) -> tuple[float, float]:
    """Eq. (7): amplitude A (units of delta) and phase phi of x = A cos(tau + phi) without rub.

    The quadrant of phi is taken from the signs of numerator and denominator (atan2), so that
    phi -> -pi above the critical speed, as the physics requires.
    """
    om, b, d, b1 = params.speed_ratio, params.beta, params.d, params.beta1
    amp = params.rho * om**2 * b / np.sqrt(((b1 - om**2) * b) ** 2 + 4 * d**2 * om**2)
    phase = np.arctan2(-2 * d * om, b * (b1 - om**2))
    return float(amp), float(phase)


@dataclass(frozen=True)
class JeffcottRun:
    """States after the transient: tau (rad), x, y (units of delta), x', y', normal force."""

    tau: np.ndarray
    states: np.ndarray  # (n, 4): x, y, dx/dtau, dy/dtau
    steps_per_rev: int

    @property
    def x(self) -> np.ndarray:
        return self.states[:, 0]

    @property
    def y(self) -> np.ndarray:
        return self.states[:, 1]


def simulate_jeffcott(
    params: JeffcottParams,
    n_revs: int = 150,
    keep_revs: int = 100,
    steps_per_rev: int = 150,
    y0: tuple[float, float, float, float] | None = None,
) -> JeffcottRun:
    """Integrate Eq. (4) with RK4 for ``n_revs`` shaft periods (2 pi each) at ``steps_per_rev``
    steps per period and keep the last ``keep_revs`` (the paper: 150 periods, step 1/150 period,
    the latter 100 analysed). Starts from the Eq. (7) steady state unless ``y0`` is given."""
    if not (0 < keep_revs <= n_revs) or steps_per_rev < 8:
        raise ValueError("need 0 < keep_revs <= n_revs and steps_per_rev >= 8")
    if y0 is None:
        amp, phase = steady_state_amplitude_phase(params)
        ph = phase + params.alpha_rad
        static_y = -params.gravity * params.speed_ratio**2 / params.beta2
        y0 = (amp * np.cos(ph), amp * np.sin(ph) + static_y, -amp * np.sin(ph), amp * np.cos(ph))
    h = 2 * np.pi / steps_per_rev
    n_steps = n_revs * steps_per_rev
    states = integrate_dimensionless(np.asarray(y0, dtype=np.float64), 0.0, h,
                              n_steps, params.vector(), np.zeros(1))
    if not np.all(np.isfinite(states)):
        raise FloatingPointError(f"Jeffcott integration diverged for {params}")
    keep = keep_revs * steps_per_rev
    tau = h * np.arange(n_steps - keep, n_steps)
    return JeffcottRun(tau=tau, states=states[-keep:], steps_per_rev=steps_per_rev)
