"""The match's polish before the diagnosis (highjump.diagnosis.polish): on a linear stand-in
for the simulation the bounded least-squares fit lands on the exact solution, and it never
returns a point worse than the match."""

import numpy as np
import pytest

from highjump.diagnosis import polish as P
from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS


class _Sim:
    def __init__(self, factors=(1.0, 1.0, 1.0), offsets=None):
        self.factors = tuple(factors)
        self.offsets = offsets

    def feasible_controls(self, x):
        return np.asarray(x, dtype=float)


class _Linear:
    """Channels = A theta (theta = activations then factors), whitened already."""

    bias = None
    input_sigma = None

    def __init__(self, A, recorded, B=None):
        self.A, self.recorded, self.B = A, recorded, B  # B: how the touchdown offsets act

    def recorded_vector(self):
        return self.recorded

    def vector(self, sim, controls):
        v = self.A @ np.concatenate([controls, sim.factors])
        return v if sim.offsets is None else v + self.B @ sim.offsets


def _problem(seed=0):
    rng = np.random.default_rng(seed)
    lo = np.concatenate([LOWER_BOUNDS, [0.5] * 3])
    hi = np.concatenate([UPPER_BOUNDS, [1.5] * 3])
    A = rng.normal(size=(120, 58)) / (hi - lo)
    truth = lo + (hi - lo) * rng.uniform(0.3, 0.7, 58)
    start = lo + (hi - lo) * rng.uniform(0.3, 0.7, 58)
    return A, truth, start


def test_polish_lands_on_the_least_squares_point_of_a_linear_model(monkeypatch):
    monkeypatch.setattr(P, "variant", lambda sim, f, e, o=None: _Sim(f, o))
    A, truth, start = _problem()
    comp = _Linear(A, A @ truth)
    out = P.polish(comp, _Sim(), start[:55], tuple(start[55:]), max_evaluations=20)
    assert out.rms_before_floor > 0.1 and out.rms_after_floor < 1e-6
    span = (UPPER_BOUNDS - LOWER_BOUNDS).max()
    np.testing.assert_allclose(out.controls, truth[:55], atol=1e-6 * span)
    np.testing.assert_allclose(out.factors, truth[55:], atol=1e-6)


def test_polish_never_returns_worse_than_the_match(monkeypatch):
    """A residual that only grows away from the start (the start is the optimum): the
    polish gives the start back."""
    monkeypatch.setattr(P, "variant", lambda sim, f, e, o=None: _Sim(f, o))
    A, _, start = _problem(1)
    comp = _Linear(A, A @ start)
    out = P.polish(comp, _Sim(start[55:]), start[:55], tuple(start[55:]), max_evaluations=5)
    assert out.rms_after_floor <= out.rms_before_floor < 1e-9
    np.testing.assert_allclose(out.controls, start[:55], atol=1e-9)


def _rosenbrock_boxed():
    """Rosenbrock's residuals (10 (y - x^2), 1 - x) in a box that excludes (1, 1): the
    bounded least-squares optimum lies on the bound x = 0.8, where y = x^2 = 0.64 (the first
    residual vanishes, the second is the distance 0.2 to the bound)."""
    def residual(th):
        return np.array([10.0 * (th[1] - th[0] ** 2), 1.0 - th[0]])

    def jacobian(th):
        return np.array([[-20.0 * th[0], 10.0], [-1.0, 0.0]])

    return residual, jacobian, np.array([-1.5, -1.0]), np.array([0.8, 2.0])


def test_box_gauss_newton_finds_the_bounded_optimum():
    residual, jacobian, lo, hi = _rosenbrock_boxed()
    start = np.array([-1.2, 1.0])
    theta, r, n, status = P.box_gauss_newton(residual, jacobian, start, residual(start),
                                             lo, hi, max_evaluations=200)
    np.testing.assert_allclose(theta, [0.8, 0.64], atol=1e-8)
    np.testing.assert_allclose(r, [0.0, 0.2], atol=1e-7)
    assert status.startswith("converged") and n < 200


def test_box_gauss_newton_stops_at_its_budget_and_keeps_its_best():
    residual, jacobian, lo, hi = _rosenbrock_boxed()
    start = np.array([-1.2, 1.0])
    f0 = float(residual(start) @ residual(start))
    theta, r, n, status = P.box_gauss_newton(residual, jacobian, start, residual(start),
                                             lo, hi, max_evaluations=3)
    assert n == 3 and status.startswith("stopped")
    assert float(r @ r) <= f0
    np.testing.assert_allclose(r, residual(theta))


def test_touchdown_refit_is_the_prior_weighted_least_squares_point(monkeypatch):
    """With the touchdown refitted, a linear stand-in's polish lands on the minimum of
    |residual|^2 + |offset / sigma|^2 (inside the bounds), the exact ridge solution."""
    from highjump.diagnosis import input_nuisance as TN

    monkeypatch.setattr(P, "variant", lambda sim, f, e, o=None: _Sim(f, o))
    A, truth, start = _problem(2)
    rng = np.random.default_rng(3)
    n_td = TN.N_PARAMETERS
    sigma = np.full(n_td, 0.01)
    B = rng.normal(size=(A.shape[0], n_td)) * 20.0
    recorded = A @ truth + B @ (0.5 * sigma * rng.normal(size=n_td))
    comp = _Linear(A, recorded, B)
    comp.input_sigma = sigma
    out = P.polish(comp, _Sim(), start[:55], tuple(start[55:]), max_evaluations=30,
                   inputs=True)
    # the exact answer: augmented least squares in all 72 parameters
    M = np.block([[A, B], [np.zeros((n_td, 58)), np.diag(1.0 / sigma)]])
    exact = np.linalg.lstsq(M, np.concatenate([recorded, np.zeros(n_td)]), rcond=None)[0]
    assert np.all(np.abs(exact[58:]) < TN.PRIOR_BOUND * sigma)  # interior: bounds inactive
    np.testing.assert_allclose(out.input_offsets, exact[58:], atol=1e-6 * sigma[0])
    np.testing.assert_allclose(out.factors, exact[55:58], atol=1e-6)
    assert set(out.as_dict()["input_offsets_si"]) == set(TN.NAMES)


def test_refit_options_round_trip_and_refuse_bad_values():
    from types import SimpleNamespace

    from highjump.diagnosis.options import RefitOptions

    args = SimpleNamespace(force_plates=True, polish=12, refit_inputs=True, step_floor=False,
                           nonlinear_refit=30, anneal_fit=500)
    opts = RefitOptions.from_args(args)
    assert opts.as_dict() == {"force_plates": True, "polish": 12, "refit_inputs": True,
                              "step_floor": False, "nonlinear": 30, "anneal": 500}
    assert "annealed again" in opts.phrases() and "refitted with the effect" in opts.phrases()
    assert RefitOptions.coerce(opts.as_dict()) == opts
    assert RefitOptions.coerce(None) == RefitOptions()
    assert "polished" in opts.phrases() and "inputs" in opts.phrases()
    assert RefitOptions().phrases() == ""
    with pytest.raises(ValueError, match="unknown refit options"):
        RefitOptions.coerce({"polsh": 3})
    with pytest.raises(ValueError, match="polish = -1"):
        RefitOptions(polish=-1)
    with pytest.raises(ValueError, match="anneal = 2.5"):
        RefitOptions(anneal=2.5)


class _ProcessedTouchdownSim(_Sim):
    """The processed touchdown (no offsets) bounds the first initial level; the refitted
    touchdown (any offsets) does not: feasibility depends on the inputs."""

    def feasible_controls(self, x):
        x = np.array(x, dtype=float)
        if self.offsets is None:
            x[0] = min(x[0], LOWER_BOUNDS[0])
        return x


def test_polished_controls_are_feasible_for_the_polished_inputs(monkeypatch):
    """The polish evaluates each point with the touchdown its inputs give; the controls it
    returns must be those (measured before the fix: 7.9 floors rms in the polish, 134 at the
    returned point, the initial levels clipped for the processed touchdown)."""
    from highjump.diagnosis import input_nuisance as TN

    monkeypatch.setattr(P, "variant",
                        lambda sim, f, e, o=None: _ProcessedTouchdownSim(f, o))
    A, truth, start = _problem(4)
    n_td = TN.N_PARAMETERS
    B = np.random.default_rng(5).normal(size=(A.shape[0], n_td))
    comp = _Linear(A, A @ truth, B)
    comp.input_sigma = np.full(n_td, 1.0)
    out = P.polish(comp, _ProcessedTouchdownSim(), start[:55], tuple(start[55:]),
                   max_evaluations=20, inputs=True)
    fitted = _ProcessedTouchdownSim(out.factors, out.input_offsets)
    r = comp.recorded_vector() - comp.vector(fitted, fitted.feasible_controls(out.controls))
    assert out.controls[0] > LOWER_BOUNDS[0]  # not clipped by the processed touchdown
    assert np.sqrt(r @ r / len(r)) == pytest.approx(out.rms_after_floor, rel=1e-9)


def test_the_polish_starts_at_the_given_input_offsets(monkeypatch):
    """An annealed start (its own inputs, its initial levels feasible for them) is where the
    polish starts: not clipped for the processed touchdown."""
    from highjump.diagnosis import input_nuisance as TN

    monkeypatch.setattr(P, "variant",
                        lambda sim, f, e, o=None: _ProcessedTouchdownSim(f, o))
    A, truth, start = _problem(6)
    assert start[0] > LOWER_BOUNDS[0]
    n_td = TN.N_PARAMETERS
    B = np.random.default_rng(7).normal(size=(A.shape[0], n_td))
    comp = _Linear(A, A @ truth, B)
    comp.input_sigma = np.full(n_td, 1.0)
    offsets = np.linspace(-1.0, 1.0, n_td)
    out = P.polish(comp, _ProcessedTouchdownSim(), start[:55], tuple(start[55:]),
                   max_evaluations=1, inputs=True, start_offsets=offsets)
    r = A @ truth - A @ start - B @ offsets
    assert out.rms_before_floor == pytest.approx(np.sqrt(r @ r / len(r)), rel=1e-12)
