"""Classical fixed-step fourth-order Runge-Kutta over highjump.runtime.dynamics.rhs.

Fixed steps keep every simulation's cost identical (good for parallel batches) and make
results bit-reproducible; the default step comes from the convergence study in the README.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from highjump.runtime.dynamics import rhs


class Stages:
    def __init__(self, n: int):
        self.k1, self.k2, self.k3, self.k4, self.tmp = (np.zeros(n) for _ in range(5))

    def arrays(self):
        return self.k1, self.k2, self.k3, self.k4, self.tmp


@njit(cache=True)
def rk4_step(t, y, h, model, controls, work, stages, aux_out):
    """Advance y (in place) from t to t + h; aux_out gets the auxiliaries at (t, y).

    Returns False if any stage failed (mass matrix not positive definite).
    """
    k1, k2, k3, k4, tmp = stages
    aux = work[-1]
    n = y.shape[0]
    ok = rhs(t, y, k1, model, controls, work)
    for i in range(aux.shape[0]):
        aux_out[i] = aux[i]
    for i in range(n):
        tmp[i] = y[i] + 0.5 * h * k1[i]
    ok &= rhs(t + 0.5 * h, tmp, k2, model, controls, work)
    for i in range(n):
        tmp[i] = y[i] + 0.5 * h * k2[i]
    ok &= rhs(t + 0.5 * h, tmp, k3, model, controls, work)
    for i in range(n):
        tmp[i] = y[i] + h * k3[i]
    ok &= rhs(t + h, tmp, k4, model, controls, work)
    for i in range(n):
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return ok


@njit(cache=True)
def rk4_steps(t0, y, h, model, controls, work, stages, aux_out, states):
    """rk4_step from t0 for len(states) - 1 steps, each state into a row of `states` (row 0
    the start); returns False if any stage of any step failed."""
    states[0] = y
    ok = True
    for k in range(states.shape[0] - 1):
        ok &= rk4_step(t0 + k * h, y, h, model, controls, work, stages, aux_out)
        states[k + 1] = y
    return ok
