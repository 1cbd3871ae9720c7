"""Polish a match on what the diagnosis compares, before it is linearised there.

The attribution (highjump.diagnosis.which) is linearised at the match and projects out what a
refit of the 55 activations and 3 stiffness factors can absorb. That projection is the right
null model only where the match is the least-squares fit of the same whitened residual; the
annealed match minimises the paper's score instead (other channels, other weights), and with a
force plate it never saw the ground force at all. Measured on the shipped quick matches of the
three trials with their plates: the linear refit leaves 22 floors rms, most of it what a
nonlinear refit absorbs, and a wrong effect (wobbling damping) is attributed on it.

`polish`: a bounded trust-region least-squares fit (scipy `least_squares`, method "trf") of the
activations and stiffness factors to the whitened residual, started at the match, Jacobians by
forward differences with the linearisation's steps. No effect is added: the null model is fitted,
the candidates are then tested at the polished point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from highjump.diagnosis.comparison import variant
from highjump.diagnosis.which import ACTIVATION_STEP, FACTOR_BOUNDS, FACTOR_STEP
from highjump.effects import EffectSet
from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS

FAILED_RESIDUAL = 1e4  # floors, every entry, where a simulation fails: the fit steps back


@dataclass
class Polished:
    controls: np.ndarray
    factors: tuple
    rms_before_floor: float
    rms_after_floor: float
    evaluations: int
    jacobians: int
    status: str

    def as_dict(self) -> dict:
        return {"rms_before_floor": self.rms_before_floor,
                "rms_after_floor": self.rms_after_floor,
                "factors": list(self.factors), "evaluations": self.evaluations,
                "jacobians": self.jacobians, "status": self.status}


def polish(comparison, sim, controls, factors, max_evaluations: int = 12,
           progress=None) -> Polished:
    """Fit activations and stiffness factors to `comparison`'s recording from (controls,
    factors); at most `max_evaluations` residual evaluations (each Jacobian costs 58 more
    simulations)."""
    controls = sim.feasible_controls(np.asarray(controls, dtype=float))
    n_act = len(controls)
    lo = np.concatenate([LOWER_BOUNDS, np.full(len(factors), FACTOR_BOUNDS[0])])
    hi = np.concatenate([UPPER_BOUNDS, np.full(len(factors), FACTOR_BOUNDS[1])])
    theta0 = np.clip(np.concatenate([controls, factors]), lo, hi)
    recorded = comparison.recorded_vector()
    bias = comparison.bias if comparison.bias is not None else 0.0
    cache: dict = {}
    counts = {"jac": 0}

    def model(theta):
        key = theta.tobytes()
        if key not in cache:
            s = variant(sim, tuple(theta[n_act:]), EffectSet())
            cache[key] = (s, comparison.vector(s, s.feasible_controls(theta[:n_act])))
        return cache[key]

    def residual(theta):
        _, v = model(theta)
        if v is None:
            return np.full_like(recorded, FAILED_RESIDUAL)
        return recorded - (v + bias)

    def jacobian(theta):
        s, v0 = model(theta)
        r0 = residual(theta)
        cols = np.zeros((len(r0), len(theta)))
        for i in range(len(theta)):
            if i < n_act:
                h = ACTIVATION_STEP * (UPPER_BOUNDS[i] - LOWER_BOUNDS[i])
            else:
                h = FACTOR_STEP * theta[i]
            if theta[i] + h > hi[i]:
                h = -h
            t = theta.copy()
            t[i] += h
            if i < n_act:  # activations do not change the simulator: reuse it
                v = comparison.vector(s, s.feasible_controls(t[:n_act]))
            else:
                _, v = model(t)
            if v is not None and v0 is not None:
                cols[:, i] = -(v - v0) / h
        counts["jac"] += 1
        if progress:
            progress(f"polish: Jacobian {counts['jac']}, residual "
                     f"{np.linalg.norm(r0) / math.sqrt(len(r0)):.2f} floors rms")
        return cols

    r_start = residual(theta0)
    fit = least_squares(residual, theta0, jac=jacobian, bounds=(lo, hi), method="trf",
                        x_scale=hi - lo, max_nfev=max_evaluations)
    best = fit.x
    r_best = residual(best)
    if np.linalg.norm(r_best) > np.linalg.norm(r_start):  # never worse than the match
        best, r_best = theta0, r_start
    n = math.sqrt(len(r_start))
    return Polished(sim.feasible_controls(best[:n_act]), tuple(float(f) for f in best[n_act:]),
                    float(np.linalg.norm(r_start) / n), float(np.linalg.norm(r_best) / n),
                    int(fit.nfev), counts["jac"], str(fit.message))
