"""Several trials of one athlete on one track: effects shared, each trial held out in turn.

One trial cannot attribute well: its 55 activations and 3 stiffness factors absorb most of an
effect's signature (highjump.diagnosis.which). An effect of the athlete (a tendon, a lag, a
coupling) is the same in every trial, while the activations are the trial's own. So, at each
trial's own match, linearised:

- every trial keeps its own refit (its activations and stiffness factors: the projections P_k
  of each trial's `which.Linearisation`, side by side);
- a candidate effect has one magnitude for all trials: the stacked signature d = (d_1, d_2, ..)
  with one scale c, fitted on all trials together for the gain (`which.gains` on the stack);
- held out: for each trial h, c is fitted on the other trials only and the gain measured on h,

      c_-h = clip(sum_{k != h} Pd_k . Pr_k / sum_{k != h} |Pd_k|^2, 0, MAX_SCALE)
      g_h  = |Pr_h|^2 - |Pr_h - c_-h Pd_h|^2,

  and the held-out gain is sum_h g_h (its share of sum_h |Pr_h|^2 in per cent). An effect
  that is really there makes each held-out trial better; noise fitted on some trials makes the
  others worse on average (E g_h = -E c^2 |Pd_h|^2 < 0 when c is independent of r_h), so
  `which.attribute` requires a positive held-out gain as well as a gain above threshold.
- the stiffness factors belong to the track, so the refits' factors should agree across
  trials once the right effect is in: `compensation` reports each trial's linear refit with and
  without the chosen effects and their spread across trials.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from highjump.diagnosis.which import MAX_SCALE, Linearisation
from highjump.runtime.model import CONTACT_FACTOR_SLOTS

TRIAL_SEED_STRIDE = 1_000_003  # each trial's noise from its own seed


class JointLinearisation:
    """The trials' linearisations as one: the interface `which` and `validate` use."""

    def __init__(self, trials: list[Linearisation], names: list[str]):
        if len(trials) < 2:
            raise ValueError("a joint linearisation needs two or more trials")
        self.trials, self.names = list(trials), list(names)
        common = [n for n in trials[0].signatures
                  if all(n in t.signatures for t in trials[1:])]
        self.signatures = {n: np.concatenate([t.signatures[n] for t in trials])
                           for n in common}
        self.s0 = np.concatenate([t.s0 for t in trials])
        sizes = [len(t.s0) for t in trials]
        self._cuts = np.cumsum([0, *sizes])
        # each candidate's part no refit of each trial mimics (fixed: computed once)
        self._projected = {n: [t.project(p) for t, p in zip(trials, self.split(d),
                                                            strict=True)]
                           for n, d in self.signatures.items()}

    def split(self, v: np.ndarray) -> list[np.ndarray]:
        return [v[a:b] for a, b in zip(self._cuts[:-1], self._cuts[1:], strict=True)]

    def project(self, v: np.ndarray) -> np.ndarray:
        return np.concatenate([t.project(p) for t, p in zip(self.trials, self.split(v),
                                                            strict=True)])

    def noisy_residual(self, rng) -> np.ndarray:
        return np.concatenate([t.noisy_residual(rng) for t in self.trials])

    def recorded_residual(self) -> np.ndarray:
        return np.concatenate([t.recorded_residual() for t in self.trials])

    def case_residual(self, magnitudes: dict, seed: int) -> np.ndarray:
        """Every trial recorded with the same effects (each with noise of its own seed)."""
        return np.concatenate([t.case_residual(magnitudes, seed + TRIAL_SEED_STRIDE * k)
                               for k, t in enumerate(self.trials)])

    def fingerprint(self) -> str:
        h = hashlib.sha256(",".join(self.names).encode())
        for t in self.trials:
            h.update(t.fingerprint().encode())
        return h.hexdigest()[:16]

    def heldout_gains(self, residual: np.ndarray) -> dict:
        """Each candidate's held-out gain: its magnitude fitted without trial h, its gain
        measured on h, summed over h (noise floors squared) and as a share of the residual
        no refit absorbs (per cent); per trial as well."""
        pr = [t.project(p) for t, p in zip(self.trials, self.split(residual), strict=True)]
        total = sum(float(p @ p) for p in pr)
        out = {}
        for name, pd in self._projected.items():
            dots = np.array([float(a @ b) for a, b in zip(pd, pr, strict=True)])
            norms = np.array([float(a @ a) for a in pd])
            per_trial = {}
            for h, trial in enumerate(self.names):
                rest = np.arange(len(self.trials)) != h
                den = norms[rest].sum()
                c = min(max(0.0, dots[rest].sum() / den), MAX_SCALE) if den > 0 else 0.0
                per_trial[trial] = {"scale": float(c),
                                    "gain": float(2.0 * c * dots[h] - c * c * norms[h])}
            g = sum(v["gain"] for v in per_trial.values())
            out[name] = {"heldout_gain": g,
                         "heldout_gain_pct": 100.0 * g / total if total > 0 else math.nan,
                         "heldout_trials": per_trial}
        return out

    def compensation(self, residual: np.ndarray, chosen: list[str]) -> dict:
        """Each trial's stiffness factors after its bounded linear refit without and with the
        chosen effects (at one shared scale), and their spread (max - min) across trials."""
        if not chosen:
            return {}
        parts = self.split(residual)
        scale = dict(zip(chosen, fit_scales(self, residual, chosen), strict=True))
        per_factor = {name: {"matched": [], "refit_without": [], "refit_with_effects": []}
                      for name in CONTACT_FACTOR_SLOTS}
        for t, r in zip(self.trials, parts, strict=True):
            k0 = len(t.controls)
            effect = sum((scale[c] * t.signatures[c] for c in chosen), np.zeros_like(r))
            alone = t.bounded_refit(r)
            with_fx = t.bounded_refit(r - effect)
            for i, name in enumerate(CONTACT_FACTOR_SLOTS):
                per_factor[name]["matched"].append(t.factors[i])
                per_factor[name]["refit_without"].append(t.factors[i] + float(alone[k0 + i]))
                per_factor[name]["refit_with_effects"].append(
                    t.factors[i] + float(with_fx[k0 + i]))
        out = {}
        for name, v in per_factor.items():
            out[name] = {**{k: float(np.mean(x)) for k, x in v.items()},
                         "per_trial": {k: dict(zip(self.names, map(float, x), strict=True))
                                       for k, x in v.items()},
                         "spread": {k: float(np.ptp(x)) for k, x in v.items()}}
        return out


def fit_scales(lin: JointLinearisation, residual: np.ndarray, chosen: list[str],
               trials=None) -> np.ndarray:
    """The shared scales of the chosen effects, fitted together on the residual beyond what
    each trial's refit absorbs, over `trials` (indices; None: all): least squares, clipped to
    0..MAX_SCALE."""
    keep = range(len(lin.trials)) if trials is None else trials
    parts = lin.split(residual)
    e = np.concatenate([lin.trials[k].project(parts[k]) for k in keep])
    A = np.column_stack([np.concatenate([lin._projected[c][k] for k in keep])
                         for c in chosen])
    c, *_ = np.linalg.lstsq(A, e, rcond=None)
    return np.clip(c, 0.0, MAX_SCALE)


def heldout_gaps(lin: JointLinearisation, residual: np.ndarray, chosen: list[str]) -> dict:
    """How far the gap shrinks on each held-out trial: the residual no refit of that trial
    absorbs (rms, noise floors) without the chosen effects and with them at the scales fitted
    on the other trials only."""
    parts = lin.split(residual)
    out = {}
    for h, trial in enumerate(lin.names):
        null = lin.trials[h].project(parts[h])
        after = null
        if chosen:
            c = fit_scales(lin, residual, chosen, [k for k in range(len(lin.trials)) if k != h])
            after = null - sum(ci * lin._projected[n][h] for ci, n in zip(c, chosen,
                                                                          strict=True))
        n = math.sqrt(len(null))
        out[trial] = {"gap_before_rms_floor": float(np.linalg.norm(parts[h]) / n),
                      "gap_null_refit_rms_floor": float(np.linalg.norm(null) / n),
                      "gap_after_rms_floor": float(np.linalg.norm(after) / n)}
    return out
