"""Several trials attributed jointly (highjump.diagnosis.trials): the held-out arithmetic on
small exact cases, and the joint projection and attribution on linear stand-ins whose
numbers are fixed by construction."""

import numpy as np
import pytest

from highjump.diagnosis import which
from highjump.diagnosis.trials import JointLinearisation, heldout_gaps
from highjump.runtime.model import CONTACT_FACTOR_SLOTS


class LinearTrial:
    """A trial's linearisation with a known refit space: the channels a refit can move are
    the columns of J (the last three play the stiffness factors)."""

    def __init__(self, J, signatures, factors=(1.0, 1.0, 0.5), seed=0):
        self.J = np.asarray(J, dtype=float)
        u, s, _ = np.linalg.svd(self.J, full_matrices=False)
        self.U = u[:, s > s[0] * 1e-10]
        self.signatures = {k: np.asarray(v, dtype=float) for k, v in signatures.items()}
        self.s0 = np.zeros(self.J.shape[0])
        self.factors = tuple(factors)
        self.controls = np.zeros(max(self.J.shape[1] - len(self.factors), 0))
        self.seed = seed

    project = which.Linearisation.project
    heldout_gains = which.Linearisation.heldout_gains

    def noisy_residual(self, rng):
        return rng.normal(size=self.s0.shape)

    def case_residual(self, magnitudes, seed):
        r = np.random.default_rng(seed).normal(size=self.s0.shape)
        return r + sum((2.0 * m * self.signatures[n] for n, m in magnitudes.items()),
                       np.zeros_like(r))

    def fingerprint(self):
        return f"linear-{self.seed}"

    def bounded_refit(self, residual, effects=()):  # unbounded: the stand-in has no ranges
        A = np.column_stack([self.J] + [self.signatures[n] for n in effects])
        return np.linalg.lstsq(A, residual, rcond=None)[0]


def _trials(n_trials=3, n=60, k=10, seed=0):
    """Trials whose refit spaces are random k-dimensional; the candidates: 'real' (one
    direction per trial) and 'other' (another)."""
    rng = np.random.default_rng(seed)
    out = []
    for t in range(n_trials):
        J = rng.normal(size=(n, k + len(CONTACT_FACTOR_SLOTS)))
        out.append(LinearTrial(J, {"real": 3.0 * rng.normal(size=n),
                                   "other": 3.0 * rng.normal(size=n)}, seed=t))
    return out


def test_heldout_scale_and_gain_follow_the_formula():
    """Two trials, one-dimensional after projection: c_-h from the other trial alone."""
    a = LinearTrial(np.zeros((3, 1)) + [[1.0], [0.0], [0.0]], {"e": [0.0, 2.0, 0.0]})
    b = LinearTrial(np.zeros((3, 1)) + [[1.0], [0.0], [0.0]], {"e": [0.0, 0.0, 1.0]})
    joint = JointLinearisation([a, b], ["a", "b"])
    # residual: trial a holds 0.5 x its signature, trial b 1.5 x its own
    r = np.array([7.0, 1.0, 0.0, 7.0, 0.0, 1.5])  # the first channel of each is refit away
    held = joint.heldout_gains(r)["e"]["heldout_trials"]
    # c for a comes from b: (1 * 1.5) / 1 = 1.5; gain on a = 2*1.5*(2*1) - 1.5^2*4 = -3
    assert held["a"]["scale"] == pytest.approx(1.5)
    assert held["a"]["gain"] == pytest.approx(-3.0)
    # c for b comes from a: (2 * 1) / 4 = 0.5; gain on b = 2*0.5*1.5 - 0.25*1 = 1.25
    assert held["b"]["scale"] == pytest.approx(0.5)
    assert held["b"]["gain"] == pytest.approx(1.25)
    total = joint.heldout_gains(r)["e"]
    assert total["heldout_gain"] == pytest.approx(-1.75)
    assert total["heldout_gain_pct"] == pytest.approx(100 * -1.75 / (1.0 + 1.5 ** 2))


def test_joint_projection_removes_each_trials_refit():
    trials = _trials()
    joint = JointLinearisation(trials, ["a", "b", "c"])
    rng = np.random.default_rng(1)
    change = np.concatenate([t.J @ rng.normal(size=t.J.shape[1]) for t in trials])
    assert np.linalg.norm(joint.project(change)) < 1e-9 * np.linalg.norm(change)
    # a shared effect is not a refit: most of it survives
    d = joint.signatures["real"]
    assert np.linalg.norm(joint.project(d)) > 0.8 * np.linalg.norm(d)


def test_a_shared_effect_is_attributed_with_a_positive_heldout_gain():
    trials = _trials()
    joint = JointLinearisation(trials, ["a", "b", "c"])
    thresholds = which.null_thresholds(joint, 20, 0)
    seen = joint.case_residual({"real": 0.5}, 11)
    result = which.attribute(joint, seen, thresholds)
    assert result["attributed"] == ["real"]
    row = next(r for r in result["ranking"] if r["candidate"] == "real")
    assert row["heldout_gain"] > 0 and row["heldout_gain_pct"] > 50
    gaps = heldout_gaps(joint, seen, result["attributed"])
    assert all(v["gap_after_rms_floor"] < 0.8 * v["gap_null_refit_rms_floor"]
               for v in gaps.values())


def test_noise_alone_is_not_attributed_and_loses_out_of_sample():
    trials = _trials(seed=3)
    joint = JointLinearisation(trials, ["a", "b", "c"])
    thresholds = which.null_thresholds(joint, 20, 0)
    held = []
    for seed in range(20, 40):
        r = joint.case_residual({}, seed)
        assert which.attribute(joint, r, thresholds)["attributed"] == []
        held += [v["heldout_gain"] for v in joint.heldout_gains(r).values()]
    assert np.mean(held) < 0  # fitted on noise, the magnitude makes held-out trials worse


def test_an_effect_present_in_one_trial_only_fails_the_heldout_test():
    """An artefact of one trial (not the athlete's) fits that trial but not the others."""
    trials = _trials(seed=5)
    joint = JointLinearisation(trials, ["a", "b", "c"])
    parts = joint.split(joint.case_residual({}, 50))
    parts[0] = parts[0] + 3.0 * trials[0].signatures["real"]
    r = np.concatenate(parts)
    assert joint.heldout_gains(r)["real"]["heldout_gain"] < 0
    thresholds = which.null_thresholds(joint, 20, 0)
    assert "real" not in which.attribute(joint, r, thresholds)["attributed"]


def test_compensation_reports_each_trial_and_the_spread():
    trials = _trials()
    joint = JointLinearisation(trials, ["a", "b", "c"])
    r = joint.case_residual({"real": 0.5}, 11)
    comp = joint.compensation(r, ["real"])
    assert set(comp) == set(CONTACT_FACTOR_SLOTS)
    for v in comp.values():
        assert set(v["per_trial"]["refit_with_effects"]) == {"a", "b", "c"}
        x = list(v["per_trial"]["refit_without"].values())
        assert v["spread"]["refit_without"] == pytest.approx(max(x) - min(x))


def test_one_trial_is_not_a_joint_linearisation():
    with pytest.raises(ValueError, match="two or more trials"):
        JointLinearisation(_trials(1), ["a"])


@pytest.fixture(scope="module")
def shipped_joint():
    """The shipped quick matches of the main and fast SYNTHETIC trials, linearised jointly."""
    from highjump.diagnosis.run import linearise_trials
    from highjump.studies.objectives import MatchedModel

    quick = "docs/results/quick"
    return linearise_trials(MatchedModel(f"{quick}/match_summary.json"),
                            [MatchedModel(f"{quick}/trial_fast_match_summary.json")], 20, 0,
                            progress=lambda _: None)


def test_shared_effect_in_real_trials_is_named_and_generalises(shipped_joint):
    """Withheld-effect recordings of both trials (each match plus the effect): the visible
    effect is named and its magnitude fitted on one trial helps the other; noise alone is
    named in at most one of ten cases."""
    joint = shipped_joint
    assert joint.names == ["trial_main", "trial_fast"]
    thresholds = which.null_thresholds(joint, 24, 0)
    seen = joint.case_residual({"biarticular_coupling": 0.5}, 3)
    result = which.attribute(joint, seen, thresholds)
    assert result["attributed"][0] == "biarticular_coupling"
    row = next(r for r in result["ranking"] if r["candidate"] == "biarticular_coupling")
    assert row["heldout_gain_pct"] > 50
    for trial in row["heldout_trials"].values():  # each trial's own part fitted elsewhere
        assert 0.5 < trial["scale"] < 1.5 and trial["gain"] > 0
    alarms = [bool(which.attribute(joint, joint.case_residual({}, seed),
                                   thresholds)["attributed"]) for seed in range(4, 14)]
    assert sum(alarms) <= 1  # issue 9's goal: false alarms <= 10 % (measured: 1 of 10)


def test_the_joint_attribution_is_json(shipped_joint):
    import json

    thresholds = which.null_thresholds(shipped_joint, 4, 0)
    r = shipped_joint.case_residual({"biarticular_coupling": 0.5}, 3)
    result = which.attribute(shipped_joint, r, thresholds)
    json.dumps({**result, "heldout_gaps": heldout_gaps(shipped_joint, r,
                                                       result["attributed"])})
