"""How far the gap shrinks, not linearised: re-match a trial with the attributed effects in.

The linearised attribution (highjump.diagnosis.which) says how much of the residual an effect
can remove to first order. Here the trial is matched again, by the same annealer and objective
as `highjump match`, from the trial's own match (its activations and stiffness factors), twice
per seed: once with the paper's model (the null refit) and once with the effects added, with
the same budget and the same seeds, so that the difference is the effect and not the
optimiser's path (issue 9: the annealer's spread between seeds swamps every effect unless the
candidates get common warm starts and equal budgets). Each refit is scored as the match is
(the paper's difference score, per cent) and as the diagnosis is (the residual against the
recording in units of the noise floor, rms over the compared channels).
"""

from __future__ import annotations

import math

import numpy as np

from highjump.diagnosis.comparison import variant
from highjump.effects import EffectSet
from highjump.match.objective import LOWER, UPPER, MatchObjective
from highjump.optimise import BUDGETS, SerialEvaluator, anneal

REFIT_T0 = 0.2  # % of score: a 0.2 % worse trial first accepted with p = 0.37 (a refit)
REFIT_EVALUATIONS = 4000


def refit(matched, effects: EffectSet, comparison, evaluations: int = REFIT_EVALUATIONS,
          seed: int = 0) -> dict:
    """One refit of `matched` (a studies.objectives.MatchedModel) with `effects`, from its
    match; scored by the match objective and against `comparison` (its trial's)."""
    objective = MatchObjective(matched.recording, effects=effects)
    x0 = np.concatenate([matched.match_parameters, matched.factors])
    settings = BUDGETS["quick"].settings(len(x0), REFIT_T0, maxevl=evaluations)
    result = anneal(SerialEvaluator(objective), x0, LOWER, UPPER, settings, seed=seed,
                    progress=False)
    x = np.asarray(result.x, dtype=float)
    base = objective.build()[0]
    sim = variant(base, tuple(x[55:]), effects)
    vector = comparison.vector(sim, sim.feasible_controls(x[:55]))
    score = objective.evaluate(x)["difference"]
    return {"score_pct": None if score is None else float(score.score_pct),
            "rms_floor": (None if vector is None else float(np.linalg.norm(
                comparison.recorded_vector() - vector) / math.sqrt(len(vector)))),
            "stiffness_factors": [float(v) for v in x[55:]],
            "evaluations": int(result.nfev)}


def refit_gap(matched, comparison, magnitudes: dict, seeds=(0, 1),
              evaluations: int = REFIT_EVALUATIONS, progress=None) -> dict:
    """Null refits and refits with the effects at `magnitudes` (0..1), same budget and seeds;
    the medians and every run."""
    runs = {"null": [], "with_effects": []}
    for seed in seeds:
        for key, effects in (("null", EffectSet()),
                             ("with_effects", EffectSet.from_magnitudes(magnitudes))):
            if progress:
                progress(f"refit {key}, seed {seed} ({evaluations} evaluations)")
            runs[key].append(refit(matched, effects, comparison, evaluations, seed))

    def median(key, field):
        values = [r[field] for r in runs[key] if r[field] is not None]
        return float(np.median(values)) if values else None

    return {"magnitudes": dict(magnitudes), "seeds": list(seeds), "evaluations": evaluations,
            "null_score_pct": median("null", "score_pct"),
            "with_effects_score_pct": median("with_effects", "score_pct"),
            "null_rms_floor": median("null", "rms_floor"),
            "with_effects_rms_floor": median("with_effects", "rms_floor"),
            "runs": runs}
