"""The ask/tell optimisers, their one driver and the registry: bit-identity with the code
before the interface (tests/fixtures/optimiser_reference.json), interruption and resume,
a third optimiser, and checkpoints refused across optimisers."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from highjump.optimise import (
    OPTIMISERS,
    Annealer,
    AnnealSettings,
    CheckpointMismatch,
    CmaEs,
    OptimisationInterrupted,
    Optimiser,
    SerialEvaluator,
    anneal,
    cmaes,
    optimiser_named,
    run_optimiser,
)
from highjump.optimise.registry import RegisteredOptimiser
from highjump.optimise.testfunctions import neg_ackley, neg_ellipsoid, neg_rastrigin

FIXTURES = Path(__file__).parent / "fixtures"
REFERENCE = json.loads((FIXTURES / "optimiser_reference.json").read_text())["cases"]
OLD_CHECKPOINTS = json.loads(
    (FIXTURES / "optimiser_reference_checkpoints.json").read_text())["checkpoints"]
CHEAP = [name for name in REFERENCE if not name.startswith("study_")]
STUDY = [name for name in REFERENCE if name.startswith("study_")]


def rastrigin_with_holes(x):
    """NaN (infeasible) where x[0] > 2 (as the reference script): exercises -inf handling."""
    return math.nan if x[0] > 2.0 else neg_rastrigin(x)


OBJECTIVES = {f.__name__: f for f in (neg_rastrigin, neg_ackley, neg_ellipsoid,
                                      rastrigin_with_holes)}


class Replay:
    """The recorded values of the reference run, in call order (no physics needed)."""

    def __init__(self, values):
        self.values, self.calls = values, 0

    def __call__(self, x):
        if self.calls >= len(self.values):
            raise AssertionError("more evaluations than the reference run made")
        self.calls += 1
        return self.values[self.calls - 1]


class Recorder:
    """Duck-typed evaluator with ``workers`` points per batch; hashes every completed batch."""

    def __init__(self, f, workers, interrupt_at=None):
        self.inner, self.workers = SerialEvaluator(f), workers
        self.points, self.values, self.interrupt_at = [], [], interrupt_at

    def evaluate_batch(self, X):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if self.interrupt_at is not None and len(self.values) + len(X) >= self.interrupt_at:
            self.interrupt_at = None
            raise KeyboardInterrupt  # a Ctrl-C inside the evaluation: the batch is lost
        v = self.inner.evaluate_batch(X)
        self.points.append(np.ascontiguousarray(X).tobytes())
        self.values.extend(v.tolist())
        return v


def build(name: str) -> tuple[Optimiser, object]:
    """The optimiser and objective of reference case ``name``, through the new classes."""
    case, ref = REFERENCE[name]["case"], REFERENCE[name]["reference"]
    f = Replay(ref["values"]) if case["objective"] == "replay" else OBJECTIVES[case["objective"]]
    args = case["x0"], case["lower"], case["upper"]
    if case["method"] == "anneal":
        return Annealer(*args, AnnealSettings(**case["settings"]), **case["kw"]), f
    return CmaEs(*args, **case["kw"]), f


def sha256(chunks) -> str:
    h = hashlib.sha256()
    for chunk in chunks:
        h.update(chunk)
    return h.hexdigest()


def outcome(result, *recs: Recorder) -> dict:
    """What the fixture holds; the evaluations of ``recs`` (one run or its parts) joined."""
    values = [v for rec in recs for v in rec.values]
    return {"x": result.x.tolist(), "f": result.f, "nfev": result.nfev,
            "n_wasted": result.n_wasted, "termination": result.termination,
            "vm": result.vm.tolist(), "n_history": len(result.history),
            "history_f_best": [h["f_best"] for h in result.history], "calls": len(values),
            "points_sha256": sha256(p for rec in recs for p in rec.points),
            "values_sha256": sha256([np.array(values).tobytes()])}


def expected(name: str) -> dict:
    return {k: v for k, v in REFERENCE[name]["reference"].items() if k != "values"}


def assert_same_run(got: dict, name: str, want: dict | None = None) -> None:
    """Bit for bit for the annealer. CMA-ES (pycma) goes through numpy's OpenBLAS, whose
    kernels are chosen for the CPU: the fixture was made on an Intel Xeon with AVX-512 and
    on another CPU (an AMD EPYC, session 15) the same code differs in the last bits (1e-13
    relative in the best values, 4e-9 in a study's solution), so there its run must agree in
    every count and to 1e-6 in every number; the evaluated points' digests are not compared."""
    want = expected(name) if want is None else want
    if got == want or REFERENCE[name]["case"]["method"] != "cmaes":
        assert got == want
        return
    assert got.keys() == want.keys()
    for key, ref in want.items():
        if key.endswith("sha256"):
            continue
        if isinstance(ref, float) or (isinstance(ref, list) and ref
                                      and isinstance(ref[0], float)):
            np.testing.assert_allclose(got[key], ref, rtol=1e-6, atol=1e-12, err_msg=key)
        else:
            assert got[key] == ref, key


@pytest.mark.parametrize("name", CHEAP + STUDY)
def test_driver_reproduces_the_pre_interface_runs_bit_for_bit(name):
    opt, f = build(name)
    rec = Recorder(f, REFERENCE[name]["case"]["workers"])
    assert_same_run(outcome(run_optimiser(opt, rec, progress=False), rec), name)


@pytest.mark.parametrize("name", ["anneal_rastrigin_batch3", "cmaes_holes_maxevl"])
def test_old_entry_points_reproduce_the_pre_interface_runs(name):
    case = REFERENCE[name]["case"]
    rec = Recorder(OBJECTIVES[case["objective"]], case["workers"])
    args = rec, case["x0"], case["lower"], case["upper"]
    r = (anneal(*args, AnnealSettings(**case["settings"]), progress=False, **case["kw"])
         if case["method"] == "anneal" else cmaes(*args, progress=False, **case["kw"]))
    assert_same_run(outcome(r, rec), name)


@pytest.mark.parametrize("name, how", [
    ("anneal_rastrigin_batch3", "callback"), ("anneal_rastrigin_batch3", "ctrl-c"),
    ("cmaes_holes_maxevl", "callback"), ("cmaes_holes_maxevl", "ctrl-c"),
])
def test_interrupted_after_k_evaluations_and_resumed_is_the_uninterrupted_run(
        tmp_path, name, how):
    ck, workers, k = tmp_path / "run.json", REFERENCE[name]["case"]["workers"], 301
    opt, f = build(name)
    first = Recorder(f, workers, interrupt_at=k if how == "ctrl-c" else None)
    with pytest.raises(OptimisationInterrupted) as info:
        run_optimiser(opt, first, progress=False, checkpoint=ck, handle_sigint=False,
                      callback=(lambda s: s.nfev >= k) if how == "callback" else None)
    assert info.value.result.termination == "interrupted" and info.value.checkpoint == str(ck)
    assert 0 < info.value.result.nfev <= k + 8 and "resume=" in str(info.value)
    opt, f = build(name)  # as a new process would, from scratch
    second = Recorder(f, workers)
    r = run_optimiser(opt, second, progress=False, resume=ck)
    # the batches both runs completed are the reference's, in order, and so is the result
    assert_same_run(outcome(r, first, second), name)
    assert json.loads(ck.read_text())["state"]["termination"] == r.termination


@pytest.mark.parametrize("name", sorted(OLD_CHECKPOINTS))
def test_checkpoints_written_before_the_interface_still_resume(tmp_path, name):
    ck = tmp_path / "old.json"
    ck.write_text(json.dumps(OLD_CHECKPOINTS[name]))
    opt, f = build(name)
    rec = Recorder(f, REFERENCE[name]["case"]["workers"])
    got = outcome(run_optimiser(opt, rec, progress=False, resume=ck), rec)
    ref = expected(name)
    for key in ("calls", "points_sha256", "values_sha256"):
        got.pop(key), ref.pop(key)
    assert_same_run(got, name, ref)


@pytest.mark.parametrize("name", ["anneal_rastrigin_batch3", "cmaes_holes_maxevl"])
def test_a_plain_ask_tell_loop_with_a_json_state_round_trip_is_the_driver_run(name):
    opt, f = build(name)
    case, workers = REFERENCE[name]["case"], REFERENCE[name]["case"]["workers"]
    rec = Recorder(f, workers)
    while not opt.stop():
        X = opt.ask(workers)
        opt.tell(X, rec.evaluate_batch(X))
        if opt.nfev >= 200:  # from here on, every step continues in a new object
            saved = json.loads(json.dumps(opt.state()))
            args = case["x0"], case["lower"], case["upper"]
            opt = (Annealer.from_state(saved, *args, AnnealSettings(**case["settings"]),
                                       **case["kw"]) if case["method"] == "anneal"
                   else CmaEs.from_state(saved, *args, **case["kw"]))
    assert_same_run(outcome(opt.result, rec), name)


def test_a_checkpoint_of_one_optimiser_is_refused_by_another(tmp_path):
    lb, ub = [-1.0] * 3, [1.0] * 3
    made = {}
    for opt in (Annealer([0.5] * 3, lb, ub, AnnealSettings(t0=1.0, maxevl=50)),
                CmaEs([0.5] * 3, lb, ub, maxevl=50)):
        made[opt.name] = tmp_path / f"{opt.name}.json"
        run_optimiser(opt, neg_ellipsoid, progress=False, checkpoint=made[opt.name])
    with pytest.raises(CheckpointMismatch, match=r"written by the 'anneal' optimiser, not by "
                                                 r"'cmaes'.*--optimiser anneal"):
        run_optimiser(CmaEs([0.5] * 3, lb, ub, maxevl=50), neg_ellipsoid, progress=False,
                      resume=made["anneal"])
    with pytest.raises(CheckpointMismatch, match="written by the 'cmaes' optimiser"):
        run_optimiser(Annealer([0.5] * 3, lb, ub, AnnealSettings(t0=1.0, maxevl=50)),
                      neg_ellipsoid, progress=False, resume=made["cmaes"])


def test_checkpoint_every_n_evaluations(tmp_path):
    ck, seen = tmp_path / "run.json", []
    opt = Annealer([4.0, -3.0], [-5.12] * 2, [5.12] * 2, AnnealSettings(t0=10.0, maxevl=400))

    def look(status):
        if ck.exists():
            seen.append(json.loads(ck.read_text())["state"]["nfev"])

    run_optimiser(opt, neg_rastrigin, progress=False, checkpoint=ck, checkpoint_every=math.inf,
                  checkpoint_every_evaluations=100, callback=look)
    assert sorted(set(seen)) == [100, 200, 300]


class RandomSearch(Optimiser):
    """A toy third optimiser: uniform points, ``workers`` per ask, best kept."""

    name, label = "random-search", "random"

    def __init__(self, x0, lower, upper, *, seed=0, maxevl=100):
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.seed, self.maxevl, self.rng = seed, maxevl, np.random.default_rng(seed)
        self.x, self.f, self.n = np.asarray(x0, float), -math.inf, 0

    @classmethod
    def for_budget(cls, x0, lower, upper, budget, *, seed, objective_scale, maxevl=None,
                   parameter_order=None):
        return cls(x0, lower, upper, seed=seed, maxevl=maxevl or budget.maxevl)

    def ask(self, workers=1):
        self._state = self.state()
        m = min(workers, self.maxevl - self.n)
        return self.rng.uniform(self.lower, self.upper, (m, self.lower.size))

    def tell(self, X, f):
        i = int(np.argmax(f))
        if f[i] > self.f:
            self.x, self.f = X[i].copy(), float(f[i])
        self.n += len(X)

    def stop(self):
        return {"maxevl": self.maxevl} if self.n >= self.maxevl else {}

    @property
    def result(self):
        from highjump.optimise import OptimResult

        return OptimResult(self.name, self.x.copy(), self.f, self.n, 0, self.upper - self.lower,
                           [], "maxevl" if self.stop() else "running", "")

    nfev = property(lambda self: self.n)
    max_evaluations = property(lambda self: self.maxevl)

    def fingerprint(self):
        return {"lower": self.lower.tolist(), "seed": self.seed, "maxevl": self.maxevl}

    def state(self):
        return {"x": self.x.tolist(), "f": self.f, "nfev": self.n, "termination": None,
                "rng": self.rng.bit_generator.state}

    def load_state(self, state):
        self.x, self.f, self.n = np.array(state["x"]), float(state["f"]), int(state["nfev"])
        self.rng.bit_generator.state = state["rng"]


def test_a_third_optimiser_registered_works_through_the_driver_and_the_cli(
        tmp_path, monkeypatch):
    from highjump.cli import build_parser
    from highjump.optimise import BUDGETS

    monkeypatch.setitem(OPTIMISERS, RandomSearch.name, RegisteredOptimiser(
        RandomSearch.name, RandomSearch, "uniform random points (a test)",
        ".random-search.checkpoint.json"))
    entry = optimiser_named("random-search")

    def make():
        return entry.cls.for_budget([0.0] * 3, [-1.0] * 3, [1.0] * 3, BUDGETS["quick"],
                                    seed=4, objective_scale=1.0, maxevl=60)

    full = run_optimiser(make(), SerialEvaluator(neg_ellipsoid), progress=False)
    ck = tmp_path / "rs.json"
    with pytest.raises(OptimisationInterrupted):
        run_optimiser(make(), neg_ellipsoid, progress=False, checkpoint=ck,
                      callback=lambda s: s.nfev >= 25)
    resumed = run_optimiser(make(), neg_ellipsoid, progress=False, resume=ck)
    assert (resumed.x.tolist(), resumed.f, resumed.nfev) == (full.x.tolist(), full.f, 60)
    with pytest.raises(CheckpointMismatch, match="'random-search' optimiser"):
        run_optimiser(CmaEs([0.0] * 3, [-1.0] * 3, [1.0] * 3), neg_ellipsoid, resume=ck)

    parser = build_parser()
    assert parser.parse_args(["optimise", "1", "--optimiser", "random-search"]).optimiser == \
        "random-search"
    with pytest.raises(SystemExit):
        parser.parse_args(["optimise", "1", "--optimiser", "nelder-mead"])
    with pytest.raises(ValueError, match="'anneal', 'cmaes', 'random-search', not 'x'"):
        optimiser_named("x")
