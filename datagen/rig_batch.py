"""Batched RK4 of the rig (``datagen.rig``): a batch of records, each with its own parameters,
integrated in lock-step with the records in the innermost loop, so that LLVM vectorises across them.

Same physics as ``rig.rig_rhs`` (same equations, same contact and bearing logic), written for SIMD:
- one flat workspace holds every quantity as a row of ``LANES`` records at a compile-time offset
  (parameters, state, stage state, slope, slope sum, time-only terms, scratch): layout
  (quantity, record), unit stride over the records, and constant distances between the rows a loop
  reads and writes, so LLVM vectorises without runtime alias checks (with separate arrays those
  checks cost more than a small batch's work, and past ~10 written rows LLVM gave up vectorising);
- terms that depend only on time (shaft angle and speed with the speed fluctuation, the unbalance
  force, the cage angle, which blade is at the block, its angle and tip error, the block-edge
  taper) are computed once per distinct time of the RK4 step: t + h/2 serves stages 2 and 3,
  t + h serves stage 4 and the next step's stage 1; per record (records may run at different
  speeds, so each has its own phase);
- only the blade inside the rub window is evaluated (one blade can be on the block at a time,
  ``RigParams`` enforces that geometry); the contact and the bearing's balls are branch-free
  (selects and max(0, .)); the ball loop is outside the record loop, and a record with fewer balls
  masks the rest; divisions by masses are precomputed inverses;
- sin/cos are a branch-free Cody-Waite reduction and fdlibm's minimax polynomials (``_sincos``):
  pure +, -, *, so a vector lane and a scalar iteration give the same bits (numba cannot vectorise
  libm's sin/cos without SVML, and SVML's vector results differ from the scalar ones);
- RK4 keeps one slope row set and the running sum k1 + 2 k2 + 2 k3, added in the same order as
  ``integrator.make_rk4``'s step (a smaller working set: at 16 lanes it fits the L1 cache).

Bytes independent of batching: nothing is compiled with fastmath (no reassociation, no FMA
contraction), and every operation is correctly rounded IEEE arithmetic (+, -, *, /, sqrt, floor,
min, max, selects) on the record's own lane, so a record's result is the same sequence of roundings
whichever lane, vector body or remainder iteration computes it: it depends neither on the batch
size nor on its position or its neighbours (tests/test_batch.py checks the bytes). Unused lanes
hold copies of the first record (finite arithmetic, never read back).

Records of a batch may need different numbers of steps (per-record transient): the caller orders
them by decreasing step count, every record starts at its own t = 0 at step 0 and records its
own window, and the loops run over the records still active, so a batch does no work for records
that are done (a record alone runs entirely in the loops' scalar remainder code: the same bits).
Against the scalar reference (``simulate._integrate_batch``) the results differ by rounding only
(the inverses, the polynomial sin/cos, the stage-4 time (s + 1) h instead of s h + h), ~1e-16
relative per operation; benchmarks/bench_simulator.py shows the agreement of whole records.

This module is longer than 400 lines for one reason: the workspace layout and the one compiled
kernel that reads it (state, stages, contact, bearing, RK4 sum) must stay in step, row for row.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from rubdx.datagen.rig import (EDGE_TAPER_FRACTION, I_AP, I_APC, I_APS, I_BCL, I_BROWS, I_BZ, I_C1, I_CAGE,
                               I_CB, I_CC, I_CF, I_CHI, I_CLR, I_CT, I_EX0, I_FRIC, I_G, I_HW, I_K1, I_KC,
                               I_KCON, I_KF, I_KN, I_KT, I_M1, I_M2, I_M3, I_MB, I_MW, I_NBL, I_RTIP,
                               I_SPE, I_SPPH, I_SPW, I_TH0, I_UNB, I_UPH, I_W, IX2_ACC, N_DOF, N_PARAMS,
                               N_STATE)

_JIT = dict(cache=True, error_model="numpy", boundscheck=False)  # never fastmath: see the docstring

# --- per-record derived quantities appended to the parameter vector (rows of PB) -------------
(J_IM1, J_IM2, J_IM3, J_IMW, J_IMB, J_EPSWF, J_SINPH, J_PITCH, J_EDGE, J_TAPER, J_RCL, J_BSTEPC,
 J_BSTEPS, J_WS, J_NBLF) = range(N_PARAMS, N_PARAMS + 15)
N_BPARAMS = N_PARAMS + 15

# --- time-only terms, rows of a (N_TT, B) slot ---------------------------------------------------
(T_W, T_FUX, T_FUY, T_CC, T_CS, T_NPASS, T_RC, T_RWS, T_RWC, T_GATE, T_TH) = range(11)
N_TT = 11

# Cody-Waite split of pi/2 (fdlibm __ieee754_rem_pio2: 33 + 33 + 53 bits), exact n * PIO2_1 for |n| < 2^20
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_INV_PIO2 = 6.36619772367581382433e-01
_ROUND = 6755399441055744.0  # 1.5 * 2^52: (x + R) - R rounds x to the nearest integer (|x| < 2^51)
# fdlibm __kernel_sin / __kernel_cos minimax coefficients on [-pi/4, pi/4]
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@nb.njit(inline="always", **_JIT)
def _sincos(x):
    """(sin x, cos x) for |x| < 1e5 rad, within ~1 ulp of libm; branch-free (selects only)."""
    n = (x * _INV_PIO2 + _ROUND) - _ROUND
    r = ((x - n * _PIO2_1) - n * _PIO2_2) - n * _PIO2_3
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    c = (1.0 - 0.5 * z) + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    q = n - 4.0 * np.floor(n * 0.25)  # quadrant 0..3
    odd = (q == 1.0) | (q == 3.0)
    sv = c if odd else s
    cv = s if odd else c
    sv = -sv if q >= 2.0 else sv
    cv = -cv if (q == 1.0) | (q == 2.0) else cv
    return sv, cv


def batch_parameters(P: np.ndarray) -> np.ndarray:
    """(N_BPARAMS, n) per-record parameter rows from the (n, N_PARAMS) ``parameter_vector`` rows, with
    the inverses and time-only constants the batched kernel reads."""
    n = P.shape[0]
    PB = np.zeros((N_BPARAMS, n))
    PB[:N_PARAMS] = P.T
    for j, i in ((J_IM1, I_M1), (J_IM2, I_M2), (J_IM3, I_M3), (J_IMW, I_MW), (J_IMB, I_MB)):
        PB[j] = 1.0 / P[:, i]
    for r in range(n):
        p = P[r]
        PB[J_EPSWF, r] = p[I_SPE] / p[I_SPW]
        PB[J_SINPH, r] = math.sin(p[I_SPPH])
        PB[J_PITCH, r] = 2.0 * math.pi / p[I_NBL]
        edge = p[I_HW] * (1.0 - EDGE_TAPER_FRACTION)
        PB[J_EDGE, r] = edge
        PB[J_TAPER, r] = math.pi / (p[I_HW] - edge)
        PB[J_RCL, r] = p[I_RTIP] + p[I_CLR]
        step = 2.0 * math.pi / p[I_BZ]
        PB[J_BSTEPC, r], PB[J_BSTEPS, r] = math.cos(step), math.sin(step)
        PB[J_WS, r] = p[I_APS] * p[I_APS]
        PB[J_NBLF, r] = p[I_NBL]
    return PB


# --- the workspace: one flat float64 array of NROWS rows of LANES records ---------------------
# Every quantity is a row at a compile-time offset, so LLVM sees constant distances between the
# rows a loop reads and writes (no runtime alias checks, which cost more than the loop body at small
# batches and made it give up vectorising loops that write many rows).
LANES = 32  # records per batch at most (the row length)
R_PB = 0
R_Y = R_PB + N_BPARAMS
R_Y0 = R_Y + N_STATE
R_YT = R_Y0 + N_STATE
R_K = R_YT + N_STATE  # the stage's slope
R_KS = R_K + N_STATE  # running k1 + 2 k2 + 2 k3 (the same sums, in the same order, as rig_step)
R_TA = R_KS + N_STATE  # time-only terms at t (stage 1)
R_TH = R_TA + N_TT  # at t + h/2 (stages 2, 3)
R_TF = R_TH + N_TT  # at t + h (stage 4, and stage 1 of the next step)
R_S = R_TF + N_TT  # scratch
(S_BX, S_BY, S_BVX, S_BVY, S_BC, S_BS, S_FBX, S_FBY, S_FT, S_FN, S_PEN, S_PW, S_LD) = range(R_S, R_S + 13)
NROWS = R_S + 13
L = LANES


def _make_time_terms(rt):
    """time_terms(t, W, tips, nv): the time-only terms at ``t`` into rows rt.. (tips (n_blades, LANES))."""

    @nb.njit(**_JIT)
    def time_terms(t, W, tips, nv):
        for r in range(nv):  # shaft angle and speed, unbalance force, cage angle
            wb = W[(R_PB + I_W) * L + r]
            sa, ca = _sincos(W[(R_PB + I_SPW) * L + r] * t + W[(R_PB + I_SPPH) * L + r])
            theta = wb * (t + W[(R_PB + J_EPSWF) * L + r] * (sa - W[(R_PB + J_SINPH) * L + r]))
            w = wb * (1.0 + W[(R_PB + I_SPE) * L + r] * ca)
            rel = w / wb
            su, cu = _sincos(theta + W[(R_PB + I_UPH) * L + r])
            f = W[(R_PB + I_UNB) * L + r] * rel * rel
            W[(rt + T_TH) * L + r] = theta
            W[(rt + T_W) * L + r] = w
            W[(rt + T_FUX) * L + r] = f * cu
            W[(rt + T_FUY) * L + r] = f * su
            sc, cc = _sincos(W[(R_PB + I_CAGE) * L + r] * theta)
            W[(rt + T_CC) * L + r] = cc
            W[(rt + T_CS) * L + r] = sc
        for r in range(nv):  # the blade nearest the block: pass index, angle from the centre, edge taper
            pitch = W[(R_PB + J_PITCH) * L + r]
            g = (W[(R_PB + I_TH0) * L + r] + W[(rt + T_TH) * L + r]) / pitch
            npass = np.floor(g + 0.5)
            phi = (g - npass) * pitch
            W[(rt + T_NPASS) * L + r] = npass
            aphi = abs(phi)
            hw = W[(R_PB + I_HW) * L + r]
            edge = W[(R_PB + J_EDGE) * L + r]
            sp, cp = _sincos(phi)
            _, ct = _sincos(W[(R_PB + J_TAPER) * L + r] * (aphi - edge))
            taper = 0.5 * (1.0 + ct) if aphi > edge else 1.0
            W[(rt + T_GATE) * L + r] = taper if aphi < hw else 0.0
            W[(rt + T_RC) * L + r] = cp  # times r_tip below
            W[(rt + T_RWS) * L + r] = sp
        for r in range(nv):  # the blade's tip error: a gather, kept out of the loops above
            nbl = W[(R_PB + J_NBLF) * L + r]
            m = -W[(rt + T_NPASS) * L + r]
            k = m - nbl * np.floor((m + 0.5) / nbl)
            ki = min(max(int(k), 0), tips.shape[0] - 1)
            r_tip = W[(R_PB + I_RTIP) * L + r] + tips[ki, r]
            cp, sp, w = W[(rt + T_RC) * L + r], W[(rt + T_RWS) * L + r], W[(rt + T_W) * L + r]
            W[(rt + T_RC) * L + r] = r_tip * cp
            W[(rt + T_RWS) * L + r] = -r_tip * w * sp
            W[(rt + T_RWC) * L + r] = r_tip * w * cp

    return time_terms


BALL_UNROLL = 4  # balls per pass of the record loop (written out in ``rhs``)


@nb.njit(inline="always", **_JIT)
def _ball(jf, c, s, fx, fy, ld, apc, ws, ap, bcl, kn, cb, nz, cs, sn, bx, by, bvx, bvy):
    """Ball jf at cage angle (c, s) = (cos, sin): its force added to (fx, fy), loaded count ld;
    returns them with the angle advanced to the next ball (``bearing.bearing_force``, branch-free;
    a ball jf >= nz does not exist and is masked)."""
    u = apc + bx * c + by * s
    a = math.sqrt(u * u + ws)
    defl = a - ap - bcl
    dpos = max(defl, 0.0)
    ca = u / a
    q = kn * dpos * math.sqrt(dpos) + cb * ca * (bvx * c + bvy * s)
    on = (defl > 0.0) & (jf < nz)
    q = q * ca if on & (q > 0.0) else 0.0
    fx -= q * c
    fy -= q * s
    ld += 1.0 if on else 0.0
    return c * cs - s * sn, s * cs + c * sn, fx, fy, ld


def _make_rhs(ry, rk, rt):
    """rhs(W, nv): dY/dt of the state rows ry.. into rows rk.. with the time-only terms of rows rt..;
    the rub's normal force, penetration, friction power and loaded balls per row into S_FN, S_PEN,
    S_PW, S_LD. Same equations as ``rig.rig_rhs``; branch-free; each loop over the records."""

    @nb.njit(**_JIT)
    def rhs(W, nv):
        for i in range(N_DOF):  # d(displacement)/dt = velocity
            for r in range(nv):
                W[(rk + i) * L + r] = W[(ry + N_DOF + i) * L + r]
        for r in range(nv):  # bearing's relative motion, cage angle, ball-loop accumulators
            W[S_BX * L + r] = W[(ry + 4) * L + r] - W[(ry + 6) * L + r]
            W[S_BY * L + r] = W[(ry + 5) * L + r] - W[(ry + 7) * L + r]
            W[S_BVX * L + r] = W[(ry + 14) * L + r] - W[(ry + 16) * L + r]
            W[S_BVY * L + r] = W[(ry + 15) * L + r] - W[(ry + 17) * L + r]
            W[S_BC * L + r] = W[(rt + T_CC) * L + r]
            W[S_BS * L + r] = W[(rt + T_CS) * L + r]
            W[S_FBX * L + r] = 0.0
            W[S_FBY * L + r] = 0.0
            W[S_LD * L + r] = 0.0
        zmax = 0
        for r in range(nv):
            zmax = max(zmax, int(W[(R_PB + I_BZ) * L + r]))
        for j in range(0, zmax, BALL_UNROLL):  # balls j.. j+3 of every record (masked beyond its count)
            for r in range(nv):
                c = W[S_BC * L + r]
                s = W[S_BS * L + r]
                fx = W[S_FBX * L + r]
                fy = W[S_FBY * L + r]
                ld = W[S_LD * L + r]
                apc = W[(R_PB + I_APC) * L + r]
                ws = W[(R_PB + J_WS) * L + r]
                ap = W[(R_PB + I_AP) * L + r]
                bcl = W[(R_PB + I_BCL) * L + r]
                kn = W[(R_PB + I_KN) * L + r]
                cb = W[(R_PB + I_CB) * L + r]
                nz = W[(R_PB + I_BZ) * L + r]
                cs = W[(R_PB + J_BSTEPC) * L + r]
                sn = W[(R_PB + J_BSTEPS) * L + r]
                bx = W[S_BX * L + r]
                by = W[S_BY * L + r]
                bvx = W[S_BVX * L + r]
                bvy = W[S_BVY * L + r]
                c, s, fx, fy, ld = _ball(float(j), c, s, fx, fy, ld, apc, ws, ap, bcl, kn, cb, nz, cs, sn,
                                         bx, by, bvx, bvy)
                c, s, fx, fy, ld = _ball(float(j + 1), c, s, fx, fy, ld, apc, ws, ap, bcl, kn, cb, nz, cs, sn,
                                         bx, by, bvx, bvy)
                c, s, fx, fy, ld = _ball(float(j + 2), c, s, fx, fy, ld, apc, ws, ap, bcl, kn, cb, nz, cs, sn,
                                         bx, by, bvx, bvy)
                c, s, fx, fy, ld = _ball(float(j + 3), c, s, fx, fy, ld, apc, ws, ap, bcl, kn, cb, nz, cs, sn,
                                         bx, by, bvx, bvy)
                W[S_BC * L + r] = c
                W[S_BS * L + r] = s
                W[S_FBX * L + r] = fx
                W[S_FBY * L + r] = fy
                W[S_LD * L + r] = ld
        for r in range(nv):  # blade-casing rub of the blade in the window (gate 0 outside it)
            x12 = W[(ry + 0) * L + r] - W[(ry + 2) * L + r]
            pen = W[(rt + T_RC) * L + r] + (x12 - W[(R_PB + I_EX0) * L + r]) - W[(R_PB + J_RCL) * L + r]
            rate = W[(rt + T_RWS) * L + r] + (W[(ry + 10) * L + r] - W[(ry + 12) * L + r])
            fn = W[(R_PB + I_KCON) * L + r] * pen * (1.0 + W[(R_PB + I_CHI) * L + r] * rate)
            gate = W[(rt + T_GATE) * L + r]
            touch = (gate > 0.0) & (pen > 0.0) & (fn > 0.0)
            fn = fn * gate if touch else 0.0
            slide = W[(rt + T_RWC) * L + r] + (W[(ry + 11) * L + r] - W[(ry + 13) * L + r])
            mu = W[(R_PB + I_FRIC) * L + r]
            ft = mu * fn if slide >= 0.0 else -mu * fn
            W[S_FN * L + r] = fn
            W[S_FT * L + r] = ft
            W[S_PEN * L + r] = pen if touch else 0.0
            W[S_PW * L + r] = abs(ft * slide)
        for r in range(nv):  # disk, casing, shaft at the bearing, ring, pedestal
            x1, y1 = W[(ry + 0) * L + r], W[(ry + 1) * L + r]
            x2, y2 = W[(ry + 2) * L + r], W[(ry + 3) * L + r]
            x3, y3 = W[(ry + 4) * L + r], W[(ry + 5) * L + r]
            xw, yw = W[(ry + 6) * L + r], W[(ry + 7) * L + r]
            xb, yb = W[(ry + 8) * L + r], W[(ry + 9) * L + r]
            u1, v1 = W[(ry + 10) * L + r], W[(ry + 11) * L + r]
            u2, v2 = W[(ry + 12) * L + r], W[(ry + 13) * L + r]
            u3, v3 = W[(ry + 14) * L + r], W[(ry + 15) * L + r]
            uw, vw = W[(ry + 16) * L + r], W[(ry + 17) * L + r]
            ub, vb = W[(ry + 18) * L + r], W[(ry + 19) * L + r]
            g = W[(R_PB + I_G) * L + r]
            k1, c1 = W[(R_PB + I_K1) * L + r], W[(R_PB + I_C1) * L + r]
            fsx = -k1 * (x1 - x3) - c1 * (u1 - u3)
            fsy = -k1 * (y1 - y3) - c1 * (v1 - v3)
            kt, ct = W[(R_PB + I_KT) * L + r], W[(R_PB + I_CT) * L + r]
            ftx = -kt * (xw - xb) - ct * (uw - ub)
            fty = -kt * (yw - yb) - ct * (vw - vb)
            kf, cf = W[(R_PB + I_KF) * L + r], W[(R_PB + I_CF) * L + r]
            ffx = -kf * xb - cf * ub
            ffy = -kf * yb - cf * vb
            kc, cc = W[(R_PB + I_KC) * L + r], W[(R_PB + I_CC) * L + r]
            fcx = -kc * (x2 - xb) - cc * (u2 - ub)
            fcy = -kc * (y2 - yb) - cc * (v2 - vb)
            fn = W[S_FN * L + r]
            ft = W[S_FT * L + r]
            nrow = W[(R_PB + I_BROWS) * L + r]
            fbx = nrow * W[S_FBX * L + r]
            fby = nrow * W[S_FBY * L + r]
            im1 = W[(R_PB + J_IM1) * L + r]
            im2 = W[(R_PB + J_IM2) * L + r]
            W[(rk + 10) * L + r] = (fsx + W[(rt + T_FUX) * L + r] - fn) * im1
            W[(rk + 11) * L + r] = (fsy + W[(rt + T_FUY) * L + r] - ft) * im1 - g
            W[(rk + 12) * L + r] = (fcx + fn) * im2
            W[(rk + 13) * L + r] = (fcy + ft) * im2 - g
            W[(rk + 14) * L + r] = (-fsx + fbx) * W[(R_PB + J_IM3) * L + r]
            W[(rk + 15) * L + r] = (-fsy + fby) * W[(R_PB + J_IM3) * L + r] - g
            W[(rk + 16) * L + r] = (-fbx + ftx) * W[(R_PB + J_IMW) * L + r]
            W[(rk + 17) * L + r] = (-fby + fty) * W[(R_PB + J_IMW) * L + r] - g
            W[(rk + 18) * L + r] = (-ftx + ffx - fcx) * W[(R_PB + J_IMB) * L + r]
            W[(rk + 19) * L + r] = (-fty + ffy - fcy) * W[(R_PB + J_IMB) * L + r] - g

    return rhs


def _make_axpy(stage):
    """axpy(W, h, nv) after stage 1, 2 or 3: YT = Y + (h/2, h/2, h) K and the slope sum KS."""
    a_half = stage < 3

    @nb.njit(**_JIT)
    def axpy(W, h, nv):
        a = 0.5 * h if a_half else h
        for i in range(N_STATE):
            for r in range(nv):
                k = W[(R_K + i) * L + r]
                W[(R_YT + i) * L + r] = W[(R_Y + i) * L + r] + a * k
                W[(R_KS + i) * L + r] = k if stage == 1 else W[(R_KS + i) * L + r] + 2.0 * k

    return axpy


time_terms_h = _make_time_terms(R_TH)
time_terms_f = _make_time_terms(R_TF)
rhs_1 = _make_rhs(R_Y, R_K, R_TA)
rhs_h = _make_rhs(R_YT, R_K, R_TH)  # stages 2 and 3
rhs_4 = _make_rhs(R_YT, R_K, R_TF)
axpy_1 = _make_axpy(1)
axpy_2 = _make_axpy(2)
axpy_3 = _make_axpy(3)


@nb.njit(**_JIT)
def _rk4_update(W, h, nv):
    """Y += h/6 (K1 + 2 K2 + 2 K3 + K4); the stage-4 time terms become the next step's stage-1 ones."""
    c = h / 6.0
    for i in range(N_STATE):
        for r in range(nv):
            W[(R_Y + i) * L + r] += c * (W[(R_KS + i) * L + r] + W[(R_K + i) * L + r])
    for i in range(N_TT):
        for r in range(nv):
            W[(R_TA + i) * L + r] = W[(R_TF + i) * L + r]


def workspace(PB: np.ndarray, Y0: np.ndarray) -> np.ndarray:
    """The flat workspace of a batch of n <= LANES records: parameter rows PB (N_BPARAMS, n) and start
    states Y0 (N_STATE, n); the unused lanes hold copies of record 0 (finite, never read back)."""
    n = PB.shape[1]
    if not 1 <= n <= LANES:
        raise ValueError(f"a batch holds 1..{LANES} records, got {n}")
    W = np.zeros((NROWS, LANES))
    W[R_PB:R_PB + N_BPARAMS, :n] = PB
    W[R_PB:R_PB + N_BPARAMS, n:] = PB[:, :1]
    W[R_Y0:R_Y0 + N_STATE, :n] = Y0
    W[R_Y0:R_Y0 + N_STATE, n:] = Y0[:, :1]
    W[R_Y:R_Y + N_STATE] = W[R_Y0:R_Y0 + N_STATE]
    return W.reshape(-1)


def lane_tips(tips: np.ndarray) -> np.ndarray:
    """Tip errors (n_blades_max, n) padded to (n_blades_max, LANES) as ``workspace`` pads."""
    out = np.empty((tips.shape[0], LANES))
    out[:, :tips.shape[1]] = tips
    out[:, tips.shape[1]:] = tips[:, :1]
    return out


@nb.njit(**_JIT)
def integrate_batch(W, tips, rows, h, n_acc, n_steps, s_rec0, s_rec1, s_out0, pass0, n_pass, keep_every,
                    q_eq, runaway_m, acc_out, disp_out, contact_out, peak_out, pen_out, work_out,
                    loaded_out, status_out):
    """Integrate the records of the workspace W (``workspace``) in lock-step, record r for
    n_steps[r] steps of h from its own t = 0; n_steps must not increase with r. Outputs as the scalar
    reference ``simulate._integrate_batch``, record r in row rows[r] of the *_out arrays (the
    per-record inputs s_rec0 ... q_eq are indexed by r)."""
    n_rec = rows.shape[0]
    peak = np.zeros(n_rec)
    pmax = np.zeros(n_rec)
    work = np.zeros(n_rec)
    minld = np.full(n_rec, 1 << 30)
    status = np.zeros(n_rec, dtype=np.int64)
    nact = n_rec
    nv = nact  # the loops run over the active records; a remainder of < 4 runs the scalar code (same bits)
    time_terms_f(0.0, W, tips, nv)
    for i in range(N_TT):
        for r in range(nv):
            W[(R_TA + i) * L + r] = W[(R_TF + i) * L + r]
    s_max = n_steps[0] if n_rec > 0 else 0
    for s in range(s_max):
        while nact > 0 and n_steps[nact - 1] <= s:
            nact -= 1
            nv = nact
        if nact == 0:
            break
        t = s * h
        rhs_1(W, nv)
        for r in range(nact):  # the stage-1 outputs at t = s h, each record in its own window
            if status[r] != 0:
                continue
            if s >= s_out0[r]:
                acc_out[rows[r], s - s_out0[r]] = W[(R_K + IX2_ACC) * L + r]
            if s >= s_rec0[r] and s < s_rec1[r]:
                li = int(W[S_LD * L + r])
                if li < minld[r]:
                    minld[r] = li
                f = W[S_FN * L + r]
                if f > 0.0:
                    idx = int(W[(R_TA + T_NPASS) * L + r]) - pass0[r]
                    if idx >= 0 and idx < n_pass[r]:
                        contact_out[rows[r], idx] += f * h  # the pass's normal-force impulse, N s
                        work[r] += W[S_PW * L + r] * h
                    if f > peak[r]:
                        peak[r] = f
                    pe = W[S_PEN * L + r]
                    if pe > pmax[r]:
                        pmax[r] = pe
                if keep_every > 0 and (s - s_rec0[r]) % keep_every == 0:
                    j = (s - s_rec0[r]) // keep_every
                    if j < disp_out.shape[2]:
                        disp_out[rows[r], 0, j] = W[(R_Y + 0) * L + r] - q_eq[r, 0]
                        disp_out[rows[r], 1, j] = W[(R_Y + 1) * L + r] - q_eq[r, 1]
            dev = abs(W[(R_Y + 0) * L + r] - q_eq[r, 0]) + abs(W[(R_Y + 1) * L + r] - q_eq[r, 1])
            if not dev < runaway_m:  # also catches NaN; the record idles from its start state
                status[r] = 1
                for i in range(N_STATE):
                    W[(R_Y + i) * L + r] = W[(R_Y0 + i) * L + r]
        time_terms_h(t + 0.5 * h, W, tips, nv)
        time_terms_f((s + 1) * h, W, tips, nv)
        axpy_1(W, h, nv)
        rhs_h(W, nv)
        axpy_2(W, h, nv)
        rhs_h(W, nv)
        axpy_3(W, h, nv)
        rhs_4(W, nv)
        _rk4_update(W, h, nv)
    for r in range(n_rec):
        peak_out[rows[r]] = peak[r]
        pen_out[rows[r]] = pmax[r]
        work_out[rows[r]] = work[r]
        loaded_out[rows[r]] = minld[r]
        status_out[rows[r]] = status[r]
