"""Anneal a match again on what the diagnosis compares, before the polish.

The paper's score is not the likelihood of the recording: on the end-to-end cases the
reference activations themselves score 4.8-19.9 % with the inputs processed out of the
recording (1.9-6.6 % with the true inputs), no better than the quick matches (2.0-6.4 %), so
the match settles anywhere in that valley. Measured in the diagnosis's own misfit (video and
plate, whitened), the polished matches sit at 3.3-46.9 noise floors rms (median 10.1) where
the truth, polished the same way from the same processed inputs, reaches 1.3-1.7: a local fit
from the match does not find the truth's basin (docs/diagnosis.md). Measured with 20,000
evaluations (cases 0 and 5): polished 2.3-6.8 floors after it against 3.3-21.1 without.

`anneal_fit` runs the project's annealer on that misfit, over the activations, the stiffness
factors and (with the inputs refitted) the 20 input corrections within their prior bound,
the prior in the misfit: rms = sqrt((|r|^2 + |offsets / sigma|^2) / n). The polish then
starts where it ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from highjump.diagnosis import input_nuisance
from highjump.diagnosis.comparison import variant
from highjump.diagnosis.which import parameter_box
from highjump.effects import EffectSet

T0_FLOORS = 2.0  # starting temperature, noise floors rms (the match's T0 is 2 score points)
MIN_TEMPERATURES = 4
FAILED_RMS = 1e3


@dataclass
class Annealed:
    controls: np.ndarray
    factors: tuple
    input_offsets: np.ndarray | None
    rms_before_floor: float
    rms_after_floor: float
    evaluations: int

    def as_dict(self) -> dict:
        """rms with the inputs' prior rows (the annealed objective; the polish reports the
        recording's rows only)."""
        out = {"objective_rms_before_floor": self.rms_before_floor,
               "objective_rms_after_floor": self.rms_after_floor,
               "evaluations": self.evaluations, "factors": list(self.factors)}
        if self.input_offsets is not None:
            out["input_offsets_si"] = dict(zip(input_nuisance.NAMES,
                                               map(float, self.input_offsets), strict=True))
        return out


class ComparisonMisfit:
    """rms misfit (noise floors) of a parameter vector (activations, factors[, inputs])."""

    def __init__(self, comparison, sim, n_controls: int, inputs: bool):
        self.comparison, self.sim, self.n_act = comparison, sim, n_controls
        self.sigma = comparison.input_sigma if inputs else None
        if inputs and self.sigma is None:
            raise ValueError("the comparison has no input sigma to refit the inputs by")
        self._last = (None, None)  # (factors and inputs, their simulator)

    def simulator(self, theta: np.ndarray):
        """The simulator of theta's factors and inputs; the last one is kept, so a trial
        that changes an activation only reuses it and its stored starts."""
        key = np.asarray(theta[self.n_act:], dtype=float).tobytes()
        if self._last[0] != key:
            n_sim = self.n_act + 3
            offsets = theta[n_sim:] if self.sigma is not None else None
            self._last = (key, variant(self.sim, tuple(theta[self.n_act:n_sim]), EffectSet(),
                                       offsets))
        return self._last[1]

    def __call__(self, theta: np.ndarray) -> float:
        s = self.simulator(theta)
        offsets = theta[self.n_act + 3:] if self.sigma is not None else None
        r = self.comparison.residual(s, theta[:self.n_act])
        if r is None:
            return FAILED_RMS
        prior = 0.0 if offsets is None else float(np.sum((offsets / self.sigma) ** 2))
        return math.sqrt((float(r @ r) + prior) / len(r))


def anneal_fit(comparison, sim, controls, factors, evaluations: int, inputs: bool = False,
               seed: int = 0, progress: bool = False) -> Annealed:
    """Anneal (the quick schedule, capped at `evaluations`) from (controls, factors) on the
    comparison's misfit; never returns worse than the start."""
    from highjump.optimise.annealing import anneal
    from highjump.optimise.settings import BUDGETS

    controls = sim.feasible_controls(np.asarray(controls, dtype=float))
    f = ComparisonMisfit(comparison, sim, len(controls), inputs)
    lo, hi = parameter_box(len(factors), f.sigma)
    theta0 = np.concatenate([controls, factors, np.zeros(0 if f.sigma is None else len(f.sigma))])
    theta0 = np.clip(theta0, lo, hi)
    start = f(theta0)
    quick = BUDGETS["quick"]
    # at least MIN_TEMPERATURES temperatures in the budget (quick's NT = 5 needs 1,950
    # evaluations a temperature for 78 parameters; 25,000 give 12)
    per_sweep = quick.ns * len(theta0)
    nt = max(1, min(quick.nt_for(len(theta0)),
                    int(evaluations) // (per_sweep * MIN_TEMPERATURES)))
    settings = quick.settings(len(theta0), T0_FLOORS, maxevl=int(evaluations), nt=nt)
    result = anneal(lambda th: -f(th), theta0, lo, hi, settings, seed=seed, progress=progress,
                    handle_sigint=False, tag="diagnosis: anneal on the compared channels",
                    show_best=lambda v: f"{-v:.2f} floors rms")
    best, rms = np.asarray(result.x, dtype=float), -float(result.f)
    if not rms < start:
        best, rms = theta0, start
    n_sim = len(controls) + len(factors)
    offsets = best[n_sim:] if inputs else None
    fitted = variant(sim, tuple(best[len(controls):n_sim]), EffectSet(), offsets)
    return Annealed(fitted.feasible_controls(best[:len(controls)]),  # for its own touchdown
                    tuple(float(v) for v in best[len(controls):n_sim]),
                    best[n_sim:].copy() if inputs else None, start, rms, int(result.nfev))
