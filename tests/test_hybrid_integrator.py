"""The hybrid step scheme (highjump.runtime.integrator): RKC2's coefficients against the method's
analytic properties, its takeoffs against fine-step RK4, and the stored-start reuse still
exact with it."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from highjump.checks.energy import energy_budget
from highjump.physics.activation import load_activations
from highjump.runtime.batch import BatchSimulator
from highjump.runtime.integrator import SCHEMES, rkc_coefficients, step_scheme
from highjump.runtime.simulation import Simulator, confirmation_steps
from highjump.studies.objectives import MatchedModel

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
STANDARD = RESULTS / "standard"
NAMES = ("match", "opt1", "opt2", "opt3", "opt4")


def _amplification(z: complex, s: int) -> complex:
    """RKC2's stability function R(z): one step of y' = lambda y from y = 1, z = h lambda."""
    coef = rkc_coefficients(s)[0]
    y0, y2, y1 = 1.0, 1.0, 1.0 + coef[3, 1] * z
    for j in range(2, s + 1):
        mu, nu, mu_t, gamma_t = coef[1:, j]
        y2, y1 = y1, (1 - mu - nu) * y0 + mu * y1 + nu * y2 + mu_t * z * y1 + gamma_t * z * y0
    return y1


@pytest.mark.parametrize("s", [2, 4, 5, 8])
def test_rkc2_is_second_order_and_stable_to_its_bound(s):
    beta = rkc_coefficients(s)[1]
    # the real stability interval: about (2/3)(s^2 - 1)(1 - 2 eps / 15) with damping eps = 2/13
    # (Verwer, Sommeijer & Hundsdorfer 2004, J Comput Phys 201, 61-79, eq. 2.11)
    assert beta == pytest.approx(2 / 3 * (s * s - 1) * (1 - 2 / 15 * 2 / 13), rel=0.01)
    for z in np.linspace(-beta, 0.0, 401):
        assert abs(_amplification(z, s)) <= 1.0 + 1e-12
    assert abs(_amplification(-1.1 * beta, s)) > 1.0  # and not much beyond it
    # local error of order 3: halving z divides R(z) - exp(z) by about 8
    e1, e2 = (abs(_amplification(z, s) - math.exp(z)) for z in (-0.02, -0.01))
    assert 7.5 < e1 / e2 < 8.5
    c = rkc_coefficients(s)[0][0]
    assert c[s] == pytest.approx(1.0) and np.all((c >= 0) & (c <= 1 + 1e-12))


def test_an_unknown_scheme_is_refused_by_name():
    with pytest.raises(ValueError, match="'rk5'.*hybrid"):
        step_scheme("rk5")
    assert SCHEMES["rk4"].coarse == 1


@pytest.fixture(scope="module")
def standard():
    model = MatchedModel(STANDARD / "match_summary.json")
    controls = {n: model.match_parameters if n == "match"
                else load_activations(STANDARD / f"{n}_activations.toml") for n in NAMES}
    return model, controls


def _simulator(model, step_s=None, integrator="rk4", reuse=True):
    sim = model.simulator
    return Simulator(sim.model, sim.touchdown, step_s=step_s or sim.step_s, athlete=sim.athlete,
                     reuse=reuse, integrator=integrator)


def test_hybrid_takeoffs_agree_with_fine_rk4(standard):
    """The shipped standard match and optima: peak height within 1 mm of RK4 at 0.05 ms (the
    issue's accuracy goal; RK4 at the default 0.4 ms is within 0.6), the contact time and the
    peak ground force as RK4 at the same step gives them (events are taken by RK4), and most
    of the contact in coarse steps."""
    model, controls = standard
    fine, rk4, hybrid = (_simulator(model, 5e-5), _simulator(model),
                         _simulator(model, integrator="hybrid"))
    for name, x in controls.items():
        ref, a, b = fine.run(x, keep_histories=False), rk4.run(x), hybrid.run(x)
        assert ref.ok and a.ok and b.ok, name
        assert abs(b.peak_height_m - ref.peak_height_m) < 1e-3, name
        # the foot leaves for good within a step of fine RK4's (the hybrid's own error:
        # measured up to 0.28 ms), RK4 at its step within a fifth of one (the standard Opt 3
        # of session 19, whose toe touches again, included)
        assert abs(b.contact_time_s - ref.contact_time_s) <= 1.01 * rk4.step_s, name
        assert abs(a.contact_time_s - ref.contact_time_s) <= 0.2 * rk4.step_s, name
        assert b.peak_vertical_force_n == pytest.approx(a.peak_vertical_force_n, rel=0.01)
        coarse_share = np.mean(b.histories["interpolated"])
        assert coarse_share > 0.4, name  # 4 of every 5 rows inside a coarse step
        # the rows inside coarse steps: between the steps' states, the auxiliaries kept
        inside = np.flatnonzero(b.histories["interpolated"])
        assert np.all(np.isfinite(b.histories["state"][inside]))
        assert "interpolated" not in a.histories


def test_hybrid_runs_from_stored_starts_equal_full_runs(standard):
    model, controls = standard
    plain = _simulator(model, integrator="hybrid", reuse=False)
    cached = _simulator(model, integrator="hybrid")
    x = controls["opt3"].copy()
    rng = np.random.default_rng(5)
    reused = 0
    for k in range(12):
        if k:  # one parameter moved at a time, as the annealer does
            i = rng.integers(55)
            x[i] = x[i] * (1.0 + rng.normal(0.0, 0.05))
        a, b = cached.run(x), plain.run(x)
        sa, sb = a.summary(), b.summary()
        assert sa == sb or (sa["status"] == sb["status"] and not a.ok)
        for key in b.histories:
            assert np.array_equal(a.histories[key], b.histories[key], equal_nan=True), key
    reused = cached.cache.steps_reused
    assert reused > 0.2 * cached.cache.steps_total
    # batches on two threads, the second from the first's stored starts, give the serial runs
    batch = BatchSimulator(cached, threads=2)
    X = np.array([controls[n] for n in NAMES])
    for _ in range(2):
        for r, x in zip(batch.run_many(X), X, strict=True):
            assert r.summary() == plain.run(x, keep_histories=False).summary()
        X[:, rng.integers(55)] *= 1.02
    assert batch.cache.steps_reused > 0


def test_a_run_starts_before_every_coarse_step_that_read_its_changed_step():
    """start_row: the first changed step inside an accepted coarse step (NaN rows) or inside
    the span of an undone attempt (its quiet count had reached the threshold) moves the
    start back to that step's first row; elsewhere the run starts at the changed step."""
    from highjump.runtime.prefix_cache import start_row

    ctl = np.zeros((30, 2))
    ctl[:, 0] = np.arange(30) % 4   # quiet counts 0..3, threshold 3: attempts at 3, 7, 11, ...
    ctl[8:12, 0] = np.nan           # an accepted coarse step from row 7 (rows 8-11 inside)
    assert start_row(ctl, 10, 5, 3.0) == 7   # inside the accepted step
    assert start_row(ctl, 5, 5, 3.0) == 3    # inside the undone attempt at 3 (its span 3-7)
    assert start_row(ctl, 3, 5, 3.0) == 3    # the attempt's own row
    assert start_row(ctl, 2, 5, 3.0) == 2    # before any attempt
    assert start_row(ctl, 5, 1, 3.0) == 5    # RK4: no coarse steps
    assert start_row(ctl, 0, 5, 3.0) == 0


def test_the_energy_budget_refuses_interpolated_histories(standard):
    model, controls = standard
    sim = _simulator(model, integrator="hybrid")
    result = sim.run(controls["match"])
    with pytest.raises(ValueError, match="integrator='rk4'"):
        energy_budget(sim, controls["match"], result.histories)


def test_a_hybrid_study_reports_rk4_heights(tmp_path):
    from highjump.studies.run import run_study

    s = run_study(1, match_summary=RESULTS / "quick" / "match_summary.json", results=tmp_path,
                  workers=1, progress=False, evaluations=120, integrator="hybrid",
                  finish_evaluations=60)
    assert s["integrator"] == "hybrid"
    rk4 = MatchedModel(RESULTS / "quick" / "match_summary.json")
    x = np.array(list(s["parameters"].values()))
    best = rk4.outcome(x, 1)
    assert s["peak_height_m"] == best.peak_height_m
    assert s["objective_m"] == best.score_m  # the best run's score is RK4's
    runs = s["runs"]
    for name in ("main", "repeat_a", "repeat_b"):  # short runs near the match: they agree
        assert abs(runs[name]["hybrid_disagreement_m"]) < 5e-3
    # the RK4 finish: from the best rescored run, never below it, not counted as a repeat
    finish = runs["finish_rk4"]
    start = max(("main", "repeat_a", "repeat_b"), key=lambda r: runs[r]["objective_m"])
    assert finish["start"] == start and finish["integrator"] == "rk4"
    assert finish["start_objective_m"] == runs[start]["objective_m"]
    assert finish["objective_m"] >= runs[start]["objective_m"]
    assert finish["evaluations"] <= 60 + 2  # the limit, give or take the annealer's batch
    assert s["objective_m"] == max(r["objective_m"] for r in runs.values())
    heights = [runs[name]["nominal"]["peak_height_m"] for name in ("main", "repeat_a",
                                                                   "repeat_b")]
    assert s["repeat_spread_peak_height_m"] == max(heights) - min(heights)
    saved = json.loads((tmp_path / "studies" / "opt1" / "summary.json").read_text())
    assert saved["integrator"] == "hybrid" and saved["best_run"] == s["best_run"]


def test_the_benchmark_counts_right_hand_sides_per_accepted_step(standard):
    from bench.integrators import rhs_per_takeoff

    model, controls = standard
    a = _simulator(model).run(controls["match"])
    b = _simulator(model, integrator="hybrid").run(controls["match"])
    dt = model.simulator.step_s
    steps = math.ceil(a.contact_time_s / dt)  # the liftoff lies in the last step
    assert rhs_per_takeoff(a) == 4 * (steps + confirmation_steps(dt))
    scheme = SCHEMES["hybrid"]
    coarse = int(np.sum(b.histories["interpolated"])) // (scheme.coarse - 1)
    undone = int(np.sum(b.histories["coarse_undone"]))
    assert coarse > 0 and undone > 0  # the standard match has both
    assert rhs_per_takeoff(b) < 0.67 * rhs_per_takeoff(a)  # measured 0.653 (session 20)


def test_a_generator_taking_up_its_slack_is_stepped_by_rk4():
    """The first hybrid study's Opt 1 (fixture): the hip flexor's SEC takes up its slack at
    100 ms, and an RKC2 step across that switch overshot to 300 N m where RK4 gives 70,
    scoring 1.850 m against RK4's 1.818 (an optimiser found it within one standard run). With
    the regimes checked the hybrid is within 1 mm of fine RK4 there, and the flexor's torque
    follows RK4's."""
    folder = Path(__file__).parent / "fixtures" / "hybrid_regime"
    model = MatchedModel(folder / "match_summary.json")
    x = load_activations(folder / "opt1_activations.toml")
    fine = _simulator(model, 5e-5).run(x, keep_histories=False)
    rk4, hybrid = _simulator(model).run(x), _simulator(model, integrator="hybrid").run(x)
    assert abs(hybrid.peak_height_m - fine.peak_height_m) < 1e-3
    assert abs(rk4.peak_height_m - fine.peak_height_m) < 1e-3
    assert np.mean(hybrid.histories["interpolated"]) > 0.4  # coarse steps were taken
    n = min(len(rk4.histories["time_s"]), len(hybrid.histories["time_s"]))
    hip_flexor = 4 + 5  # AUX_TORQUES, generator 5
    gap = np.abs(rk4.histories["aux"][:n, hip_flexor] - hybrid.histories["aux"][:n, hip_flexor])
    assert np.max(gap) < 20.0  # N m (the unchecked scheme: 240)


def test_a_run_the_schemes_disagree_on_is_named(capsys):
    """rescore_with_rk4 keeps RK4's score and names a run whose hybrid score was off."""
    from highjump.studies.run import rescore_with_rk4

    model = MatchedModel(RESULTS / "quick" / "match_summary.json")
    x = model.match_parameters
    true = model.outcome(x, 1).score_m
    runs = {"main": {"objective_m": true + 0.01, "x": x.tolist()},
            "repeat_a": {"objective_m": true, "x": x.tolist()}}
    rescore_with_rk4(model, 1, runs)
    assert runs["main"]["objective_m"] == true
    assert runs["main"]["hybrid_disagreement_m"] == pytest.approx(0.01)
    err = capsys.readouterr().err
    assert "opt1 main" in err and "+0.0100 m" in err and "repeat_a" not in err
