"""Double-row angular-contact ball bearing as nonlinear Hertzian point contacts (paper Sec. 2.4).

Each ball j of a row sits at the cage angle theta_j = theta_c + 2 pi j / Z. A radial relative
displacement (dx, dy) of the inner ring moves the inner-raceway curvature centre by
dr_j = dx cos theta_j + dy sin theta_j, so the distance between the curvature centres becomes
A_j = sqrt((A_p sin alpha_0)^2 + (A_p cos alpha_0 + dr_j)^2) and the contact deflection
delta_j = A_j - A_p - c. Here c is the internal clearance measured ALONG THE CONTACT NORMAL (m):
a radial shift dr changes A_j by dr cos(alpha_0) near rest, so c > 0 is a radial play of
c / cos(alpha_0) per side (1.22 c at 35 deg), and c < 0 is a PRELOAD: every ball is compressed
by |c| along its contact line at rest, as the axial preload of a mounted angular-contact pair does
(an axial preload displacement a_p compresses each ball by a_p sin(alpha_0); Harris, Rolling Bearing
Analysis, 4th ed. 2001, Ch. 8 "preloading"). Hertz (Harris 1991/2001): Q_j = K_n delta_j^1.5 when
delta_j > 0, nothing when the ball separates. Contact damping acts only on a loaded ball:
Q_j += c_ball d(delta_j)/dt, with d(delta_j)/dt = (u_j / A_j)(dvx cos theta_j + dvy sin theta_j), and the
ball force never pulls (Q_j >= 0). The radial component Q_j cos alpha_j, cos alpha_j = u_j / A_j,
acts along theta_j. Both rows are identical under radial load without tilt (the rig model has no
tilt degree of freedom), so the row force is doubled. Cage speed (Harris): omega_c = omega/2 (1 - D cos a0 / d_m),
less a slip (``datagen.rig``).
"""
from __future__ import annotations

import math

import numba as nb


def cage_speed_ratio(ball_diameter_m: float, pitch_radius_m: float, contact_angle_rad: float) -> float:
    """omega_c / omega for a stationary outer ring (Harris, fundamental train frequency)."""
    return 0.5 * (1.0 - ball_diameter_m * math.cos(contact_angle_rad) / (2.0 * pitch_radius_m))


def ball_damping_n_s_m(bearing_damping_n_s_m: float, n_balls: int, n_rows: int, contact_angle_rad: float) -> float:
    """Per-ball contact-normal damping that gives the bearing a radial damping of
    ``bearing_damping_n_s_m`` when every ball is loaded (sum of c cos^2(alpha) cos^2(theta_j) over
    the balls = c Z rows cos^2(alpha) / 2)."""
    return bearing_damping_n_s_m / (0.5 * n_balls * n_rows * math.cos(contact_angle_rad) ** 2)


@nb.njit(cache=True, inline="always")
def bearing_force(dx, dy, dvx, dvy, cage_angle, kn, ap_cos, ap_sin, ap, clearance, n_balls, n_rows, c_ball):
    """Force (fx, fy) in N on the inner ring for inner-minus-outer displacement (dx, dy) in m and
    velocity (dvx, dvy) in m/s, and the number of loaded balls per row.

    kn: Hertz constant in N/m^1.5; ap_cos, ap_sin: A_p cos(alpha_0), A_p sin(alpha_0) in m;
    clearance: along the contact normal, negative for a preload (m); c_ball: per-ball contact
    damping (N s/m), acting only while the ball is loaded.
    """
    fx = 0.0
    fy = 0.0
    loaded = 0
    step = 2.0 * math.pi / n_balls
    cs, sn = math.cos(step), math.sin(step)
    c, s = math.cos(cage_angle), math.sin(cage_angle)
    ws = ap_sin * ap_sin
    for _ in range(int(n_balls)):
        u = ap_cos + dx * c + dy * s
        a = math.sqrt(u * u + ws)
        defl = a - ap - clearance
        if defl > 0.0:
            loaded += 1
            ca = u / a
            q = kn * defl * math.sqrt(defl) + c_ball * ca * (dvx * c + dvy * s)
            if q > 0.0:
                q *= ca
                fx -= q * c
                fy -= q * s
        c, s = c * cs - s * sn, s * cs + c * sn
    return n_rows * fx, n_rows * fy, loaded
