"""Double-row angular-contact ball bearing as nonlinear Hertzian point contacts (paper Sec. 2.4).

Each ball j of a row sits at the cage angle theta_j = omega_c t + 2 pi j / Z. A radial relative
displacement (dx, dy) of the inner ring moves the inner-raceway curvature centre by
dr_j = dx cos theta_j + dy sin theta_j, so the distance between the curvature centres becomes
A_j = sqrt((A_p sin alpha_0)^2 + (A_p cos alpha_0 + dr_j)^2) and the contact deflection
delta_j = A_j - A_p - c (c the radial internal clearance). Hertz (Harris, Rolling Bearing
Analysis, 1991): Q_j = K_n delta_j^1.5 when delta_j > 0, nothing when the ball separates. The radial
component Q_j cos alpha_j, with cos alpha_j = (A_p cos alpha_0 + dr_j) / A_j, acts along theta_j.
Both rows are identical under radial load without tilt (the rig model has no tilt degree of
freedom), so the row force is doubled. Cage speed (Harris): omega_c = omega/2 (1 - D cos a0 / d_m).
"""
from __future__ import annotations

import math

import numba as nb


def cage_speed_ratio(ball_diameter_m: float, pitch_radius_m: float, contact_angle_rad: float) -> float:
    """omega_c / omega for a stationary outer ring (Harris, fundamental train frequency)."""
    return 0.5 * (1.0 - ball_diameter_m * math.cos(contact_angle_rad) / (2.0 * pitch_radius_m))


@nb.njit(cache=True, inline="always")
def bearing_force(dx, dy, cage_angle, kn, ap_cos, ap_sin, ap, clearance, n_balls, n_rows):
    """Force (fx, fy) in N on the inner ring for inner-minus-outer displacement (dx, dy) in m.

    kn: Hertz constant in N/m^1.5; ap_cos, ap_sin: A_p cos(alpha_0), A_p sin(alpha_0) in m.
    """
    fx = 0.0
    fy = 0.0
    step = 2.0 * math.pi / n_balls
    cs, sn = math.cos(step), math.sin(step)
    c, s = math.cos(cage_angle), math.sin(cage_angle)
    ws = ap_sin * ap_sin
    for _ in range(int(n_balls)):
        u = ap_cos + dx * c + dy * s
        a = math.sqrt(u * u + ws)
        defl = a - ap - clearance
        if defl > 0.0:
            q = kn * defl * math.sqrt(defl) * u / a
            fx -= q * c
            fy -= q * s
        c, s = c * cs - s * sn, s * cs + c * sn
    return n_rows * fx, n_rows * fy
