"""Runs that start from a stored run's start (highjump.runtime.prefix_cache) equal full runs
to the last bit, and do reuse what they may."""

import math
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from highjump.optimise import BUDGETS, optimiser_named, run_optimiser
from highjump.physics.activation import (
    ACTIVATION_PARAMETER_NAMES,
    LOWER_BOUNDS,
    UPPER_BOUNDS,
    parameter_index,
)
from highjump.runtime.batch import BatchSimulator
from highjump.runtime.prefix_cache import (
    StoredRun,
    TrajectoryCache,
    _differs,
    first_changed_step,
)
from highjump.runtime.simulation import Simulator
from highjump.studies.objectives import MatchedModel, perturbed, study_evaluator
from highjump.studies.run import read_summary, study_solution

QUICK = Path(__file__).resolve().parents[1] / "docs" / "results" / "quick"


def _x(name):  # a shipped result's 55 activation parameters
    return study_solution(read_summary(QUICK / f"{name}_summary.json"))


@pytest.fixture(scope="module")
def model():
    return MatchedModel(QUICK / "match_summary.json")


@pytest.fixture(scope="module")
def plain(model):
    sim = model.simulator
    return Simulator(sim.model, sim.touchdown, step_s=sim.step_s, athlete=sim.athlete,
                     reuse=False)


def _same(a, b):
    sa, sb = a.summary(), b.summary()
    assert sa.keys() == sb.keys()
    for k in sa:
        assert sa[k] == sb[k] or (sa[k] != sa[k] and sb[k] != sb[k]), k
    assert a.histories.keys() == b.histories.keys()
    for k in a.histories:
        assert np.array_equal(a.histories[k], b.histories[k], equal_nan=True), k


def _moved(x, name, by):
    y = x.copy()
    i = parameter_index(name)
    y[i] = np.clip(y[i] + by, LOWER_BOUNDS[i], UPPER_BOUNDS[i])
    return y


@njit
def _scan_from_touchdown(a, b, dt, n_limit):
    ea, eb = np.empty(10), np.empty(10)
    for n in range(n_limit):
        t = n * dt
        if (_differs(t, a, b, ea, eb) or _differs(t + 0.5 * dt, a, b, ea, eb)
                or _differs(t + dt, a, b, ea, eb)):
            return n
    if _differs(n_limit * dt, a, b, ea, eb):  # where the takeoff outputs are evaluated
        return n_limit - 1
    return n_limit


def test_the_bound_never_skips_a_changed_step():
    """first_changed_step starts its scan at an analytic bound; it must find the step a scan
    from touchdown finds, for every kind of parameter."""
    x = _x("opt1")
    rng = np.random.default_rng(3)
    for k in range(4000):
        y = x.copy()
        for i in rng.integers(55, size=1 + k % 3):  # one to three parameters
            y[i] += rng.normal(0, 0.05) * (UPPER_BOUNDS[i] - LOWER_BOUNDS[i])
            if k % 2:  # inside the bounds; otherwise times before touchdown, zero ramps
                y[i] = np.clip(y[i], LOWER_BOUNDS[i], UPPER_BOUNDS[i])
            elif ACTIVATION_PARAMETER_NAMES[i].endswith("time_s") and k % 8 == 0:
                y[i] = 0.0
        assert first_changed_step(x, y, 4e-4, 500) == _scan_from_touchdown(x, y, 4e-4, 500)


def test_each_kind_of_change_gives_the_full_run_bit_for_bit(model, plain):
    sim = Simulator(plain.model, plain.touchdown, step_s=plain.step_s, athlete=plain.athlete)
    x = _x("match")
    _same(sim.run(x), plain.run(x))
    changes = [("hip_extensor.fall_start_s", 0.01), ("knee_flexor.onset_s", -0.01),
               ("knee_extensor.rise_time_s", 0.005), ("ankle_flexor.initial_level", 0.05),
               ("hip_flexor.fall_time_s", 0.01), ("shoulder_flexor.upper_level", -0.1),
               ("knee_extensor.onset_s", 0.003)]
    for name, by in changes:
        y = _moved(x, name, by)
        before = sim.cache.steps_reused
        result = sim.run(y)
        _same(result, plain.run(y))
        reused = sim.cache.steps_reused - before
        if name.endswith("initial_level"):
            assert reused == 0  # the activations differ from touchdown on
        elif name.endswith(("fall_start_s", "onset_s")):  # unchanged before the earlier time
            earliest = min(x[parameter_index(name)], y[parameter_index(name)],
                           result.contact_time_s)
            assert reused * sim.step_s >= earliest - 3 * sim.step_s
        x = y
    assert sim.cache.reused_share > 0.2


def test_a_change_after_takeoff_is_the_stored_run(plain):
    sim = Simulator(plain.model, plain.touchdown, step_s=plain.step_s, athlete=plain.athlete)
    x = _x("match")
    first = sim.run(x)
    late = x.copy()
    for g in ("hip_flexor", "knee_flexor", "ankle_flexor", "shoulder_flexor"):
        late[parameter_index(f"{g}.onset_s")] = 0.29  # all after the 0.18 s contact
    base = sim.run(late)
    again = _moved(late, "knee_flexor.rise_time_s", 0.02)
    before = sim.cache.steps_reused
    result = sim.run(again)
    assert sim.cache.steps_reused - before == math.ceil(result.contact_time_s / sim.step_s)
    _same(result, base)
    _same(result, plain.run(again))
    assert first.ok and base.ok


def test_other_contact_stiffness_starts_from_touchdown(plain):
    sim = Simulator(plain.model, plain.touchdown, step_s=plain.step_s, athlete=plain.athlete)
    x = _x("match")
    matched = plain.model.contact.copy()
    try:
        sim.run(x)
        plain.model.set_contact_factors([1.1, 1.0, 0.9])
        y = _moved(x, "hip_extensor.fall_start_s", 0.01)
        before = sim.cache.steps_reused
        _same(sim.run(y), plain.run(y))
        assert sim.cache.steps_reused == before
    finally:
        plain.model.contact[:] = matched


def test_batches_with_reuse_equal_batches_without(model, plain):
    reuse = BatchSimulator(plain, threads=2)
    fresh = BatchSimulator(plain, threads=2, reuse=False)
    x = _x("opt3")
    rng = np.random.default_rng(0)
    for _ in range(4):  # Opt 4's batches: a point's four perturbations and a neighbour's
        y = _moved(x, ACTIVATION_PARAMETER_NAMES[rng.integers(55)], 0.01)
        X = np.array(perturbed(x) + perturbed(y))
        for a, b in zip(reuse.run_many(X), fresh.run_many(X), strict=True):
            _same(a, b)
        x = y
    assert reuse.cache.reused_share > 0.2


def test_an_annealing_run_is_the_same_with_and_without_reuse(model):
    x0 = _x("opt1")
    results = []
    for reuse in (True, False):
        m = MatchedModel(QUICK / "match_summary.json")
        m._batch = BatchSimulator(m.simulator, reuse=reuse)
        annealer = optimiser_named("anneal")
        opt = annealer.cls.for_budget(x0, LOWER_BOUNDS, UPPER_BOUNDS, BUDGETS["quick"], seed=4,
                                      objective_scale=0.002, maxevl=300)
        results.append(run_optimiser(opt, study_evaluator(m, 1, 2), progress=False))
    assert np.array_equal(results[0].x, results[1].x)
    assert results[0].f == results[1].f


def _stored(controls, n=10):
    rows = n + 1
    return StoredRun(np.asarray(controls, dtype=float), np.zeros(3), np.zeros(2), 0, n,
                     np.zeros((rows, 3)), np.zeros((rows, 2)), np.zeros((rows, 2)))


def test_the_cache_keeps_its_capacity_most_recent_first():
    with pytest.raises(ValueError, match="capacity"):
        TrajectoryCache(capacity=0)
    cache = TrajectoryCache(capacity=2)
    x = _x("match")
    late = _moved(x, "hip_extensor.fall_start_s", 0.01)
    runs = [_stored(x), _stored(late), _stored(_moved(x, "knee_extensor.initial_level", 0.1))]
    for r in runs:
        cache.add(r)
    assert cache.runs == [runs[2], runs[1]]  # the oldest is gone
    # a change from `late` at a time after the stored 10 steps: that run, whole
    stored, n0 = cache.best_start(_moved(late, "hip_flexor.fall_time_s", 0.01), np.zeros(3),
                                  np.zeros(2), 4e-4)
    assert stored is runs[1] and n0 == 10
    assert cache.runs[0] is runs[1]  # used: most recent again
    # another initial state or model: nothing to start from
    assert cache.best_start(late, np.ones(3), np.zeros(2), 4e-4) == (None, 0)
    assert cache.best_start(late, np.zeros(3), np.ones(2), 4e-4) == (None, 0)
    assert cache.reused_share == 0.0
    cache.count(5, 10)
    cache.count(0, 10)
    assert cache.reused_share == 0.25


def test_remembered_starts_follow_ramps_that_begin_before_touchdown(plain):
    """Opt 4's -5 ms perturbations move fall starts before touchdown: same initial levels,
    other activations at t = 0, so another feasible start (a memo keyed on the levels alone
    gave the distributed sweep other heights than the serial one)."""
    sim = Simulator(plain.model, plain.touchdown, step_s=plain.step_s, athlete=plain.athlete)
    x = _x("match")
    early = x.copy()
    for g in ("knee_flexor", "ankle_flexor"):
        early[parameter_index(f"{g}.fall_start_s")] = -0.004
        early[parameter_index(f"{g}.initial_level")] = max(x[parameter_index(
            f"{g}.initial_level")], 0.3)  # a level the fall can lower at t = 0
    x = x.copy()
    x[[parameter_index(f"{g}.initial_level") for g in ("knee_flexor", "ankle_flexor")]] = \
        early[[parameter_index(f"{g}.initial_level") for g in ("knee_flexor", "ankle_flexor")]]
    for controls in (x, early, x, early):
        feasible, y0 = sim.start(controls)
        expected = sim.feasible_controls(controls)
        assert np.array_equal(feasible, expected)
        assert np.array_equal(y0, sim.initial_state(expected))
        _same(sim.run(controls), plain.run(controls))
    assert not np.array_equal(sim.start(x)[1], sim.start(early)[1])


@pytest.mark.parametrize("step_s, integrator", [(4e-4, "rk4"), (1e-4, "rk4"),
                                                (1e-4, "hybrid")])
def test_a_change_near_a_toe_that_touches_again_equals_a_full_run(step_s, integrator):
    """The standard Opt 3 of session 19 (fixture): its toe rises 10 um, touches again for 2 ms
    and leaves for good at 178.8 ms (at 0.1 ms a step's end sees the foot out and rising at
    176.5 ms, a takeoff pending until the toe touches again). Changes of the ramps that end
    the contact (fall starts and onsets moved by 0.2-3 ms around 160-180 ms, and late onsets
    brought to 177.3-177.5 ms, just after the toe touches again) start from stored runs;
    each result equals a full run to the last bit, histories included (the hybrid's marks of
    undone coarse steps: none is tried while a takeoff is pending), serially and in a batch."""
    folder = Path(__file__).parent / "fixtures" / "flight_limit" / "hover"
    hover = MatchedModel(folder / "match_summary.json")
    from highjump.physics.activation import load_activations

    x = load_activations(folder / "opt3_activations.toml")
    s = hover.simulator
    cached = Simulator(s.model, s.touchdown, step_s=step_s, athlete=s.athlete,
                       integrator=integrator)
    full = Simulator(s.model, s.touchdown, step_s=step_s, athlete=s.athlete, reuse=False,
                     integrator=integrator)
    batch = BatchSimulator(cached, threads=1)
    assert 0.1785 < full.run(x).contact_time_s < 0.1791  # the touch again, then liftoff
    cached.run(x)
    moves = []
    for name in ACTIVATION_PARAMETER_NAMES:
        if not name.endswith(("fall_start_s", "onset_s")):
            continue
        i = parameter_index(name)
        if not 0.15 < x[i] < 0.185:
            continue
        for by in (-0.003, -0.0002, 0.0002, 0.003):
            moves.append(np.clip(_moved(x, name, by), LOWER_BOUNDS, UPPER_BOUNDS))
    for t in (0.17733, 0.17743, 0.17753):
        y = x.copy()
        y[parameter_index("free_hip_extensor.onset_s")] = t
        moves.append(y)
    assert len(moves) >= 8
    reused_before = cached.cache.steps_reused
    for y in moves:
        _same(cached.run(y), full.run(y))
    assert cached.cache.steps_reused > reused_before  # the starts were reused
    for a, y in zip(batch.run_many(np.array(moves)), moves, strict=True):
        b = full.run(y, keep_histories=False)
        assert a.summary() == b.summary()


def test_a_run_starts_before_a_pending_takeoff():
    """A takeoff is confirmed 2 ms after the foot leaves (simulation.confirmation_steps): a
    stored run is the new one only if their controls agree through those steps, and a run
    that differs there starts at the last step that begins with a foot point in the ground
    (the loop's pending takeoff is not stored)."""
    from highjump.runtime.prefix_cache import before_liftoff
    from highjump.runtime.simulation import confirmation_steps

    nan = np.nan
    anchors = np.array([[nan, 0.0], [0.2, 0.0], [0.2, nan], [nan, nan], [nan, nan]])
    assert before_liftoff(anchors, 4) == 2 and before_liftoff(anchors, 1) == 1
    assert before_liftoff(np.full((3, 2), nan), 2) == 0
    assert confirmation_steps(4e-4) == 5 and confirmation_steps(1e-4) == 20

    matched = MatchedModel(QUICK / "match_summary.json").simulator
    sim = Simulator(matched.model, matched.touchdown, step_s=matched.step_s)
    sig = sim.signature(matched.model.packed())
    x = _x("match")
    late = x.copy()
    for g in ("hip_flexor", "knee_flexor", "ankle_flexor", "shoulder_flexor"):
        late[parameter_index(f"{g}.onset_s")] = 0.29  # all after the 0.18 s contact
    stored = sim.run(late)
    n = len(stored.histories["time_s"]) - 1
    inside = late.copy()  # a ramp that starts 1 ms after the takeoff step: in the window
    inside[parameter_index("knee_flexor.onset_s")] = (n + 2.5) * sim.step_s
    y0, confirm = stored.histories["state"][0], confirmation_steps(sim.step_s)
    run, n0 = sim.cache.best_start(inside, y0, sig, sim.step_s, sim._scheme_arrays[0], confirm)
    assert run is not None and n0 < n
    assert not np.all(np.isnan(run.hist_anchor[n0]))  # a foot point in the ground there
    after = late.copy()  # after the window: the stored run itself
    after[parameter_index("knee_flexor.onset_s")] = (n + 6.5) * sim.step_s
    _, n_after = sim.cache.best_start(after, y0, sig, sim.step_s, sim._scheme_arrays[0],
                                      confirm)
    assert n_after == n
