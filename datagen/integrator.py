"""Fixed-step classical 4th-order Runge-Kutta, shared by every model of ``datagen``.

A right-hand side is a numba-compiled function ``rhs(t, y, p, extra, dydt) -> float`` that writes
dy/dt into ``dydt`` and returns the model's normal contact force at ``(t, y)`` in N (0 when there
is no contact). ``p`` is the model's flat float64 parameter vector, ``extra`` a per-record float64
array (blade tip errors for the rig, unused by the Jeffcott model).

``make_rk4(rhs)`` compiles the stepper for one right-hand side (a closure rather than a function
argument, so that numba can cache the machine code on disk between processes).
"""
from __future__ import annotations

from typing import Callable

import numba as nb
import numpy as np


def make_rk4(rhs: Callable) -> tuple[Callable, Callable]:
    """Return ``(step, integrate_states)`` compiled for ``rhs``.

    step(t, y, h, p, extra, k1, k2, k3, k4, ytmp): advance ``y`` in place by one RK4 step;
    ``k1`` must already hold rhs(t, y) (the caller evaluates it to read its outputs at ``t``).
    integrate_states(y0, t0, h, n_steps, p, extra): states at every step, (n_steps, len(y0));
    row i holds y(t0 + i h).
    """

    @nb.njit(cache=True)
    def step(t, y, h, p, extra, k1, k2, k3, k4, ytmp):
        n = y.shape[0]
        for i in range(n):
            ytmp[i] = y[i] + 0.5 * h * k1[i]
        rhs(t + 0.5 * h, ytmp, p, extra, k2)
        for i in range(n):
            ytmp[i] = y[i] + 0.5 * h * k2[i]
        rhs(t + 0.5 * h, ytmp, p, extra, k3)
        for i in range(n):
            ytmp[i] = y[i] + h * k3[i]
        rhs(t + h, ytmp, p, extra, k4)
        c = h / 6.0
        for i in range(n):
            y[i] += c * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])

    @nb.njit(cache=True)
    def integrate_states(y0, t0, h, n_steps, p, extra):
        n = y0.shape[0]
        out = np.empty((n_steps, n))
        y = y0.copy()
        k1 = np.empty(n)
        k2 = np.empty(n)
        k3 = np.empty(n)
        k4 = np.empty(n)
        ytmp = np.empty(n)
        for s in range(n_steps):
            t = t0 + s * h
            for i in range(n):
                out[s, i] = y[i]
            rhs(t, y, p, extra, k1)
            step(t, y, h, p, extra, k1, k2, k3, k4, ytmp)
        return out

    return step, integrate_states
