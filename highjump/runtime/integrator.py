"""The integrators over highjump.runtime.dynamics.rhs: classical fourth-order Runge-Kutta at
a fixed step, and a second-order Runge-Kutta-Chebyshev step (RKC2) for the hybrid scheme.

Fixed steps keep every simulation's cost identical (good for parallel batches) and make
results bit-reproducible; the default step comes from the convergence study in the README.

`StepScheme` says how a Simulator steps. "rk4" (the default): RK4 at the step throughout.
"hybrid": RK4 while the contact is eventful and an RKC2 step over `coarse` steps once it is
quiet (highjump.runtime.simulation._step_until_takeoff says when). After the impact RK4's step
is held by stability, not accuracy: the right-hand side has real eigenvalues near -5,000/s (the
generators' SEC dampers and the foot turning between the ground's dampers; RK4 is stable to
h |lambda| < 2.79, 0.56 ms). RKC2 with s stages is stable to h |lambda| <= beta(s), about
(2/3)(s^2 - 1) (damping 2/13; Sommeijer, Shampine & Verwer 1997, J Comput Appl Math 88,
315-326), so 7 stages cover 2.0 ms up to 15,700/s for 8 right-hand sides (the 8th checks the
force laws' regimes at the step's end) where RK4 takes 20. Chosen by measurement (README,
Speed): 1.2-3.2 ms steps were within 1.1 mm of RK4 at 0.05 ms on the standard optima, 4 ms
was 7-16 mm off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from highjump.runtime.dynamics import rhs


class Stages:
    def __init__(self, n: int):
        self.k1, self.k2, self.k3, self.k4, self.tmp = (np.zeros(n) for _ in range(5))

    def arrays(self):
        return self.k1, self.k2, self.k3, self.k4, self.tmp


@njit(cache=True)
def rk4_step(t, y, h, model, controls, work, stages, aux_out, first_known=False):
    """Advance y (in place) from t to t + h; aux_out gets the auxiliaries at (t, y).
    `first_known`: stages[0] and aux_out already hold the right-hand side at (t, y).

    Returns False if any stage failed (mass matrix not positive definite).
    """
    k1, k2, k3, k4, tmp = stages
    aux = work[-1]
    n = y.shape[0]
    ok = True
    if not first_known:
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


def rkc_coefficients(s: int, damping: float = 2.0 / 13.0) -> tuple[np.ndarray, float]:
    """RKC2's coefficients for s >= 2 stages (Sommeijer, Shampine & Verwer 1997, eqs. 2.5-2.8,
    damping eps): rows c, mu, nu, mu~, gamma~ (each of length s + 1), and the real stability
    bound beta (stable for h |lambda| <= beta on the negative real axis)."""
    if s < 2:
        raise ValueError(f"RKC2 needs at least 2 stages, not {s!r}")
    w0 = 1.0 + damping / (s * s)
    t, dt, ddt = np.zeros(s + 1), np.zeros(s + 1), np.zeros(s + 1)  # Chebyshev T_j, T_j', T_j''
    t[0], t[1], dt[1] = 1.0, w0, 1.0
    for j in range(2, s + 1):
        t[j] = 2 * w0 * t[j - 1] - t[j - 2]
        dt[j] = 2 * t[j - 1] + 2 * w0 * dt[j - 1] - dt[j - 2]
        ddt[j] = 4 * dt[j - 1] + 2 * w0 * ddt[j - 1] - ddt[j - 2]
    w1 = dt[s] / ddt[s]
    b = np.zeros(s + 1)
    b[2:] = ddt[2:] / dt[2:] ** 2
    b[0] = b[1] = b[2]
    c = np.zeros(s + 1)
    c[2:] = w1 * ddt[2:] / dt[2:]
    c[1] = c[2] / dt[2]
    mu, nu, mu_t, gamma_t = (np.zeros(s + 1) for _ in range(4))
    mu_t[1] = b[1] * w1
    for j in range(2, s + 1):
        mu[j] = 2 * b[j] * w0 / b[j - 1]
        nu[j] = -b[j] / b[j - 2]
        mu_t[j] = 2 * b[j] * w1 / b[j - 1]
        gamma_t[j] = -(1 - b[j - 1] * t[j - 1]) * mu_t[j]
    return np.stack([c, mu, nu, mu_t, gamma_t]), float((w0 + 1) * ddt[s] / dt[s])


@njit(cache=True)
def rkc_step(t, y, h, coef, model, controls, work, stages, aux_out, first_known=False):
    """Advance y (in place) from t to t + h by RKC2 with coef = rkc_coefficients(s)[0];
    aux_out gets the auxiliaries at (t, y) (`first_known`: stages[0] and aux_out hold them
    already). Returns False if any stage failed; stages[0] keeps F(t, y)."""
    f0, fj, y1, y2, y0 = stages  # F(y0), F(Y_j-1), Y_j-1, Y_j-2, y0
    aux = work[-1]
    n = y.shape[0]
    s = coef.shape[1] - 1
    ok = True
    if not first_known:
        ok = rhs(t, y, f0, model, controls, work)
        for i in range(aux.shape[0]):
            aux_out[i] = aux[i]
    for i in range(n):
        y0[i] = y[i]
        y2[i] = y[i]
        y1[i] = y[i] + coef[3, 1] * h * f0[i]
    for j in range(2, s + 1):
        ok &= rhs(t + coef[0, j - 1] * h, y1, fj, model, controls, work)
        mu, nu, mu_t, gamma_t = coef[1, j], coef[2, j], coef[3, j], coef[4, j]
        for i in range(n):
            yj = ((1.0 - mu - nu) * y0[i] + mu * y1[i] + nu * y2[i] + mu_t * h * fj[i]
                  + gamma_t * h * f0[i])
            y2[i] = y1[i]
            y1[i] = yj
    for i in range(n):
        y[i] = y1[i]
    return ok


@dataclass(frozen=True)
class StepScheme:
    """How a Simulator steps (module docstring). coarse: fine steps an RKC2 step covers (1: RK4
    only); stages: its stages; quiet_steps: fine steps in a row without a contact event before
    a coarse step is tried; force_change_n: largest change of the total vertical ground force
    over one fine step that still counts as quiet; locate_landings: a step in which a foot
    point lands is split at the landing (highjump.runtime.landing)."""

    name: str
    coarse: int = 1
    stages: int = 2
    quiet_steps: int = 0
    force_change_n: float = 0.0
    locate_landings: bool = True

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(settings [coarse, quiet_steps, force_change_n, locate_landings], RKC
        coefficients) for the kernels."""
        coef = rkc_coefficients(max(self.stages, 2))[0]
        return np.array([self.coarse, self.quiet_steps, self.force_change_n,
                         float(self.locate_landings)], dtype=float), coef


# hybrid: measured on the shipped standard match and Opt 1-4 against RK4 at 0.05 ms (README)
SCHEMES = {"rk4": StepScheme("rk4"),
           "hybrid": StepScheme("hybrid", coarse=5, stages=7, quiet_steps=3,
                                force_change_n=100.0)}


def step_scheme(name: str) -> StepScheme:
    if name not in SCHEMES:
        raise ValueError(f"integrator {name!r}: expected one of {sorted(SCHEMES)}")
    return SCHEMES[name]
