"""Candidates refitted with the effect in the model (highjump.diagnosis.nonlinear): on a
recording the model plus an effect made at other activations, the true effect's refit
recovers the recording where the null refit cannot; the pick needs every trial."""

import numpy as np
import pytest

from highjump.diagnosis import nonlinear, which
from highjump.diagnosis.comparison import Comparison
from highjump.effects import EffectSet
from highjump.match.objective import read_recording
from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS
from highjump.studies.objectives import MatchedModel

MATCH = "docs/results/quick/match_summary.json"
TRUTH = "activation_dynamics"


@pytest.fixture(scope="module")
def lin():
    m = MatchedModel(MATCH)
    sim = m.simulator
    x = sim.feasible_controls(m.match_parameters)
    comp = Comparison.build(sim, x, read_recording(m.recording), m.processed, draws=20)
    return which.Linearisation(comp, sim, x, m.factors)


MOVES = (0.01, 0.02, 0.03)  # of each activation's range, from the match


def recording_with_effect(lin, move_share: float) -> np.ndarray:
    """The recording the model plus the true effect gives at activations moved from the
    match by up to `move_share` of each range (noise-free), as the linearisation's
    comparison sees it (= that simulation + the processing's bias)."""
    rng = np.random.default_rng(5)
    move = move_share * (UPPER_BOUNDS - LOWER_BOUNDS) * rng.uniform(-1, 1, len(lin.controls))
    delta = np.concatenate([np.clip(lin.controls + move, LOWER_BOUNDS, UPPER_BOUNDS)
                            - lin.controls, np.zeros(len(lin.factors))])
    r = nonlinear.misfit_at(lin, EffectSet.from_magnitudes(which.candidates()[TRUTH]), delta)
    return lin.comparison.recorded_vector() - r


@pytest.fixture(scope="module")
def recorded_with_effect(lin):
    return recording_with_effect(lin, MOVES[0])


def _with_recording(lin, monkeypatch, recorded):
    """The comparison's recording replaced (make every recording before the first call:
    each is made against the comparison's recording)."""
    monkeypatch.setattr(lin.comparison, "recorded_vector", lambda: recorded)


def test_the_true_effects_refit_recovers_its_recording_and_ranks_first(lin, monkeypatch):
    """At each of three moves the true effect's refit (30 simulations) removes over 95 % of
    the misfit; at two of the three at least it ends below the null refit, ranks first
    against two other candidates and alone is attributed. Which refit wins at one move
    follows the last bits of the arithmetic, because the activations can nearly absorb an
    activation lag: measured (session 16, AMD EPYC) truth / null 23.5 / 14.7 floors^2 at 1 %
    (session 15's code there: 14 / 482), 21.4 / 74.6 at 2 %, 31.2 / 324 at 3 %."""
    names = [TRUTH, "series_elasticity:low", "wobbling_stiffness:high"]
    right = 0
    for recorded in [recording_with_effect(lin, move) for move in MOVES]:
        _with_recording(lin, monkeypatch, recorded)
        result = nonlinear.nonlinear_gains(lin, names=names)
        assert set(result["candidates"]) == set(names)
        truth = result["candidates"][TRUTH]["refits"]["trial"]
        assert truth["ok"] and truth["steps"] >= 1
        assert truth["misfit"] < 0.05 * truth["misfit_start"]
        picked = nonlinear.attribute(result, {n: which.MIN_GAIN for n in names})
        right += (truth["misfit"] < result["null"]["trial"]["misfit"]
                  and picked["ranking"][0]["candidate"] == TRUTH
                  and picked["attributed"] == [TRUTH])
    assert right >= 2


def test_a_candidate_must_lower_every_trials_misfit_and_beat_its_threshold():
    result = {"candidates": {
        "a": {"gain": 90.0, "per_trial": {"main": 100.0, "fast": -10.0}},
        "b": {"gain": 40.0, "per_trial": {"main": 20.0, "fast": 20.0}},
        "c": {"gain": 8.0, "per_trial": {"main": 4.0, "fast": 4.0}},
        "failed": {"gain": None, "per_trial": {"main": None, "fast": None}}}}
    out = nonlinear.attribute(result, {"a": 10.0, "b": 10.0, "c": 10.0, "failed": 10.0})
    assert out["attributed"] == ["b"]
    assert [r["candidate"] for r in out["ranking"]] == ["a", "b", "c", "failed"]
    assert [r["passes"] for r in out["ranking"]] == [False, True, False, False]
    assert nonlinear.attribute(result, {"a": 10.0, "b": 50.0, "c": 10.0})["attributed"] == []


def test_annealing_on_the_compared_channels_lowers_the_misfit_and_never_worsens_it(
        lin, recorded_with_effect, monkeypatch):
    from highjump.diagnosis.anneal_fit import ComparisonMisfit, anneal_fit

    monkeypatch.setattr(lin.comparison, "recorded_vector", lambda: recorded_with_effect)
    misfit = ComparisonMisfit(lin.comparison, lin.sim, len(lin.controls), inputs=False)
    start = np.concatenate([lin.controls, lin.factors])
    r = nonlinear.misfit_at(lin, EffectSet(), np.zeros(len(start)))
    assert misfit(start) == pytest.approx(float(np.sqrt(r @ r / len(r))), rel=1e-12)
    fit = anneal_fit(lin.comparison, lin.sim, lin.controls, lin.factors, 300)
    assert fit.evaluations == 300 and fit.input_offsets is None
    assert fit.rms_before_floor == pytest.approx(misfit(start))
    assert fit.rms_after_floor < fit.rms_before_floor
    assert misfit(np.concatenate([fit.controls, fit.factors])) == pytest.approx(
        fit.rms_after_floor, rel=1e-9)
    # the kept simulator (an activation changed after a factor) gives what a fresh one does
    moved = start.copy()
    moved[56] *= 1.05
    misfit(moved)
    moved[30] = 0.5 * (LOWER_BOUNDS[30] + UPPER_BOUNDS[30])
    fresh = ComparisonMisfit(lin.comparison, lin.sim, len(lin.controls), inputs=False)
    assert misfit(moved) == fresh(moved)
