"""Each candidate refitted with the effect in the model, against the null refit.

The linear attribution (highjump.diagnosis.which) compares the residual a refit cannot absorb
with each candidate's signature at the match: one Gauss-Newton step. End to end the match has
already absorbed part of the effect through the activations, far from where the signature was
taken, so the residual is effect-shaped only after the refit is repeated with the effect in
the model (measured on the end-to-end cases: the true activation lag ranked second, a
force-length misfit below three wrong candidates).

Here every candidate E (at its magnitude in `which.candidates`) is simulated in the model and
the trial's activations, stiffness factors and (with the inputs refitted) touchdown state and
prescribed-history corrections are refitted to the recording: Levenberg-Marquardt from the
linearisation's Jacobian, updated by Broyden's rank-one rule after every run (one simulation
an iteration, no new finite differences), each parameter within the bounds of
`which.Linearisation.change_bounds` (the match's ranges; the inputs within 4 sigma of the
linearisation's point, no prior term, as in its linear refit). The null model gets the
same budget from the same point. A candidate's gain is the fall of the misfit (noise floors
squared, summed over trials) from the null refit to its own: the same free parameters, the
same budget, only the effect differs.

Attributed (first pick): the candidate with the largest gain relative to its threshold that
lowers the misfit of *every* trial (an effect of the athlete is in every trial; a noise
pattern fitted on one is not) and beats the threshold (`which` thresholds; in the end-to-end
validation also raised by the no-effect cases' nonlinear gains).

Measured (session 14, the 12 end-to-end cases from quick matches, 30 runs a trial): 1 of 9
false alarms and nothing named: the true effect added to a match that has absorbed it makes
every trial worse. It is a test for fits in the recording's basin (highjump.diagnosis.
anneal_fit), not a way there.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import lsq_linear

from highjump.diagnosis.comparison import variant
from highjump.diagnosis.which import candidates
from highjump.effects import EffectSet

SIMULATIONS = 30      # runs per refit (measured: 12 leave the null and the truth unconverged)
DAMPING_START = 1e-4  # Levenberg-Marquardt damping, relative to each column's norm squared


def misfit_at(lin, effects: EffectSet, delta: np.ndarray) -> np.ndarray | None:
    """The whitened residual (recording - simulation) with `effects` in the model and the
    parameters moved by `delta` from the linearisation's point; None where the run fails."""
    n_act, n_fac = len(lin.controls), len(lin.factors)
    factors = tuple(float(f) for f in np.asarray(lin.factors) + delta[n_act:n_act + n_fac])
    offsets = delta[n_act + n_fac:] if lin.input_sigma is not None else None
    return lin.comparison.residual(variant(lin.sim, factors, effects, offsets),
                                   lin.controls + delta[:n_act])


def chord_refit(lin, effects: EffectSet, simulations: int = SIMULATIONS) -> dict:
    """Refit one trial with `effects` in the model (see the module docstring) in at most
    `simulations` runs: the misfit (|residual|^2, noise floors squared) before and after,
    the steps taken, the factors."""
    lo, hi = lin.change_bounds()
    delta = np.zeros(lin.J.shape[1])
    r = misfit_at(lin, effects, delta)
    if r is None:
        return {"ok": False, "misfit_start": math.nan, "misfit": math.nan, "steps": 0}
    start = best = float(r @ r)
    J = lin.J.copy()
    scale = np.maximum(np.linalg.norm(J, axis=0), 1e-12)
    damping, steps = DAMPING_START, 0
    for _ in range(simulations):
        # |J d - r|^2 = |R d - Q'r|^2 + const: the bounded solve on the small triangle
        q, tri = np.linalg.qr(J)
        A = np.vstack([tri, np.diag(math.sqrt(damping) * scale)])
        b = np.concatenate([q.T @ r, np.zeros(len(delta))])
        step = lsq_linear(A, b, bounds=(lo - delta, hi - delta), method="bvls").x
        if not np.any(step):
            break
        r_try = misfit_at(lin, effects, delta + step)
        if r_try is None:
            damping *= 4.0
            continue
        # Broyden: J maps a change of the parameters to minus the change of the residual
        J += np.outer(-(r_try - r) - J @ step, step) / float(step @ step)
        if float(r_try @ r_try) < best:
            delta, r, best = delta + step, r_try, float(r_try @ r_try)
            damping, steps = damping / 3.0, steps + 1
        else:
            damping *= 4.0
    n_act = len(lin.controls)
    factors = np.asarray(lin.factors) + delta[n_act:n_act + len(lin.factors)]
    return {"ok": True, "misfit_start": start, "misfit": best, "steps": steps,
            "rms_floor": math.sqrt(best / len(r)), "factors": [float(f) for f in factors]}


def trials_of(lin) -> tuple[list, list[str]]:
    """(linearisations, trial names) of a single or joint linearisation."""
    if hasattr(lin, "trials"):
        return list(lin.trials), list(lin.names)
    return [lin], ["trial"]


def nonlinear_gains(lin, simulations: int = SIMULATIONS, names=None, progress=None) -> dict:
    """Every candidate's refit against the null refit, per trial and summed (None where a
    refit's run fails): {"null": {trial: refit}, "candidates": {name: {"gain", "per_trial",
    "refits"}}}."""
    trials, trial_names = trials_of(lin)
    cands = candidates()
    names = list(names or lin.signatures)  # those that simulate at every trial's match
    null = {t: chord_refit(lt, EffectSet(), simulations)
            for lt, t in zip(trials, trial_names, strict=True)}
    out = {}
    for name in names:
        effects = EffectSet.from_magnitudes(cands[name])
        refits = {t: chord_refit(lt, effects, simulations)
                  for lt, t in zip(trials, trial_names, strict=True)}
        ok = all(f["ok"] for f in refits.values()) and all(f["ok"] for f in null.values())
        per_trial = {t: (null[t]["misfit"] - refits[t]["misfit"]) if ok else None
                     for t in trial_names}
        out[name] = {"gain": float(sum(per_trial.values())) if ok else None,
                     "per_trial": per_trial, "refits": refits}
        if progress:
            progress(f"nonlinear refit: {name}")
    return {"simulations": simulations, "null": null, "candidates": out}


def attribute(result: dict, thresholds: dict[str, float]) -> dict:
    """The first pick of `nonlinear_gains`' result under `thresholds` (see the module
    docstring), and the ranking by gain relative to threshold."""
    rows = []
    for name, c in result["candidates"].items():
        th = thresholds.get(name, 0.0)
        gain = c["gain"]
        every = gain is not None and all(g > 0.0 for g in c["per_trial"].values())
        rows.append({"candidate": name, "gain": gain, "threshold": th,
                     "every_trial_better": every, "passes": every and gain > th,
                     "per_trial": c["per_trial"]})
    rows.sort(key=lambda r: (r["gain"] is None,  # a failed refit last
                             0.0 if r["gain"] is None
                             else -r["gain"] / max(r["threshold"], 1e-12)))
    passing = [r for r in rows if r["passes"]]
    return {"ranking": rows, "attributed": [passing[0]["candidate"]] if passing else []}


def summary(lin, thresholds: dict[str, float], simulations: int = SIMULATIONS,
            progress=None) -> dict:
    """The nonlinear attribution as the diagnosis and the validation report it."""
    result = nonlinear_gains(lin, simulations, progress=progress)
    picked = attribute(result, thresholds)
    return {"simulations": simulations, "attributed": picked["attributed"],
            "top": [r["candidate"] for r in picked["ranking"][:2]],
            "ranking": picked["ranking"],
            "null_rms_floor": {t: f.get("rms_floor") for t, f in result["null"].items()},
            "refit_rms_floor": {n: {t: f.get("rms_floor") for t, f in c["refits"].items()}
                                for n, c in result["candidates"].items()}}
