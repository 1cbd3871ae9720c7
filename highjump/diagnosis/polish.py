"""Polish a match on what the diagnosis compares, before it is linearised there.

The attribution (highjump.diagnosis.which) is linearised at the match and projects out what a
refit of the 55 activations and 3 stiffness factors can absorb. That projection is the right
null model only where the match is the least-squares fit of the same whitened residual; the
annealed match minimises the paper's score instead (other channels, other weights), and with a
force plate it never saw the ground force at all. Measured on the shipped quick matches of the
three trials with their plates: the linear refit leaves 22 floors rms, most of it what a
nonlinear refit absorbs, and a wrong effect (wobbling damping) is attributed on it.

`polish`: a bounded trust-region Gauss-Newton fit (`box_gauss_newton`) of the activations and
stiffness factors to the whitened residual, started at the match, Jacobians by forward
differences with the linearisation's steps. No effect is added: the null model is fitted,
the candidates are then tested at the polished point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from highjump.diagnosis import input_nuisance
from highjump.diagnosis.comparison import variant
from highjump.diagnosis.which import ACTIVATION_STEP, FACTOR_STEP, INPUT_STEP, parameter_box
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
    input_offsets: np.ndarray | None = None  # input_nuisance.NAMES order (SI)

    def as_dict(self) -> dict:
        out = {"rms_before_floor": self.rms_before_floor,
               "rms_after_floor": self.rms_after_floor,
               "factors": list(self.factors), "evaluations": self.evaluations,
               "jacobians": self.jacobians, "status": self.status}
        if self.input_offsets is not None:
            out["input_offsets_si"] = dict(zip(input_nuisance.NAMES,
                                                   map(float, self.input_offsets),
                                                   strict=True))
        return out


def polish(comparison, sim, controls, factors, max_evaluations: int = 12,
           progress=None, inputs: bool = False, start_offsets=None) -> Polished:
    """Fit activations and stiffness factors to `comparison`'s recording from (controls,
    factors); at most `max_evaluations` residual evaluations (each Jacobian costs 58 more
    simulations). `inputs`: refit the measured inputs too (the touchdown state and the
    prescribed histories' corrections, 20 more parameters, each within PRIOR_BOUND of its
    measurement sigma, the prior as residual rows offset / sigma;
    highjump.diagnosis.input_nuisance); `start_offsets`: where the inputs start (default
    the processed values)."""
    # feasible for the touchdown the start's inputs give (an annealed start has its own)
    start_sim = sim if start_offsets is None or not inputs else variant(
        sim, tuple(factors), EffectSet(), np.asarray(start_offsets, dtype=float))
    controls = start_sim.feasible_controls(np.asarray(controls, dtype=float))
    n_act, n_fac = len(controls), len(factors)
    in_sigma = None
    if inputs:
        in_sigma = comparison.input_sigma
        if in_sigma is None:
            raise ValueError("the comparison has no input sigma to refit the inputs by")
    lo, hi = parameter_box(n_fac, in_sigma)
    start = (np.zeros(0 if in_sigma is None else len(in_sigma)) if start_offsets is None
             or not inputs else np.asarray(start_offsets, dtype=float))
    theta0 = np.clip(np.concatenate([controls, factors, start]), lo, hi)
    n_sim = n_act + n_fac  # parameters past these are the inputs'
    recorded = comparison.recorded_vector()
    bias = comparison.bias if comparison.bias is not None else 0.0
    cache: dict = {}
    counts = {"jac": 0}

    def simulator(theta):
        offsets = theta[n_sim:] if inputs else None
        return variant(sim, tuple(theta[n_act:n_sim]), EffectSet(), offsets)

    def model(theta):
        key = theta.tobytes()
        if key not in cache:
            s = simulator(theta)
            cache[key] = (s, comparison.vector(s, s.feasible_controls(theta[:n_act])))
        return cache[key]

    def residual(theta):
        _, v = model(theta)
        r = (np.full_like(recorded, FAILED_RESIDUAL) if v is None
             else recorded - (v + bias))
        return r if not inputs else np.concatenate([r, theta[n_sim:] / in_sigma])

    def jacobian(theta):
        s, v0 = model(theta)
        r0 = residual(theta)
        cols = np.zeros((len(r0), len(theta)))
        n_rec = len(recorded)
        for i in range(len(theta)):
            if i < n_act:
                h = ACTIVATION_STEP * (UPPER_BOUNDS[i] - LOWER_BOUNDS[i])
            elif i < n_sim:
                h = FACTOR_STEP * theta[i]
            else:
                h = INPUT_STEP * in_sigma[i - n_sim]
            if theta[i] + h > hi[i]:
                h = -h
            t = theta.copy()
            t[i] += h
            if i < n_act:  # activations do not change the simulator: reuse it
                v = comparison.vector(s, s.feasible_controls(t[:n_act]))
            else:
                _, v = model(t)
            if v is not None and v0 is not None:
                cols[:n_rec, i] = -(v - v0) / h
            if i >= n_sim:
                cols[n_rec + i - n_sim, i] = 1.0 / in_sigma[i - n_sim]
        counts["jac"] += 1
        if progress:
            progress(f"polish: Jacobian {counts['jac']}, residual "
                     f"{np.linalg.norm(r0[:n_rec]) / math.sqrt(n_rec):.2f} floors rms")
        return cols

    r_start = residual(theta0)
    best, r_best, evaluations, status = box_gauss_newton(residual, jacobian, theta0, r_start,
                                                         lo, hi, max_evaluations)
    if np.linalg.norm(r_best) > np.linalg.norm(r_start):  # never worse than the match
        best, r_best = theta0, r_start
    n_rec = len(recorded)
    n = math.sqrt(n_rec)
    # feasible for the polished inputs' touchdown state, as the fit evaluated them (the
    # processed touchdown's bound clipped other initial levels: 7.9 -> 134 floors rms)
    return Polished(simulator(best).feasible_controls(best[:n_act]),
                    tuple(float(f) for f in best[n_act:n_sim]),
                    float(np.linalg.norm(r_start[:n_rec]) / n),
                    float(np.linalg.norm(r_best[:n_rec]) / n),
                    evaluations, counts["jac"], status,
                    best[n_sim:].copy() if inputs else None)


def box_gauss_newton(residual, jacobian, theta, r, lo, hi, max_evaluations: int,
                     radius: float = 0.05, min_radius: float = 1e-4):
    """Gauss-Newton in a box trust region: each step solves the linearised problem exactly
    within the bounds and within `radius` x each parameter's range (scipy lsq_linear),
    is kept if the residual falls by at least a tenth of the predicted fall, and the radius
    grows (x2) or shrinks (/4) with the agreement. The match sits with many activation
    parameters at their bounds: scipy's trf (interior scaling) took 80 Jacobians to go from
    25.6 to 16.9 floors rms on the shipped main trial with its plate; dogbox stopped at once.
    Returns (theta, residual, evaluations, status)."""
    width = hi - lo
    f = float(r @ r)
    evaluations, jac = 0, None
    while evaluations < max_evaluations:
        if jac is None:
            jac = jacobian(theta)
        lb = np.maximum(lo - theta, -radius * width)
        ub = np.minimum(hi - theta, radius * width)
        step = lsq_linear(jac, -r, bounds=(lb, ub), method="bvls").x
        predicted = f - float(np.sum((r + jac @ step) ** 2))
        if predicted <= 1e-9 * f:
            return theta, r, evaluations, "converged: no bounded step predicts a fall"
        trial = np.clip(theta + step, lo, hi)
        r_new = residual(trial)
        evaluations += 1
        f_new = float(r_new @ r_new)
        ratio = (f - f_new) / predicted
        if ratio > 0.1:
            theta, r, f, jac = trial, r_new, f_new, None
            if ratio > 0.75 and np.max(np.abs(step) / width) > 0.9 * radius:
                radius = min(2.0 * radius, 1.0)
        else:
            radius /= 4.0
            if radius < min_radius:
                return theta, r, evaluations, "converged: the trust region shrank to nothing"
    return theta, r, evaluations, "stopped: the evaluation budget is spent"
