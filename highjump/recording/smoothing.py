"""Quintic smoothing splines of digitised coordinates (Wood & Jennings 1979).

Every series is fitted with FITPACK's smoothing spline, ``scipy.interpolate.make_splrep(t, y,
k=5, s=s)``: among degree-5 splines with ``sum((w (y - f))^2) <= s`` it picks the one with
the smallest sum of squared jumps of the fifth derivative at its knots. Two ways to set ``s``:

* known digitising noise ``sigma`` (per coordinate, m): ``s = n sigma^2``, the expected
  residual sum of squares (the criterion Wood & Jennings cite);
* unknown noise: generalised cross-validation (Craven & Wahba) over a log grid of ``sigma``,
  ``s = n sigma^2``, score ``V = (RSS / n) / (1 - tr(H) / n)^2``.

The trace of the hat matrix ``H`` is computed exactly, not estimated from a rule of thumb: for
the knots FITPACK returned, its fit is the penalised least-squares spline
``c = (B'W B + lam D'D)^-1 B'W y`` (``B`` the B-spline design matrix, ``D`` the fifth-derivative
jumps at the interior knots) for the ``lam`` at which the residual equals FITPACK's; we solve
for that ``lam`` (reproducing FITPACK's coefficients to rounding, checked in the tests) and take
``tr(H)``, the fit's effective degrees of freedom. By default the grid parameter ``sigma`` is
shared by all coordinates of a recording ("pooled" GCV: one digitising noise for all
landmarks, the score of the stacked smoother), which is far steadier than one GCV per
coordinate with the 20-60 frames of a contact phase.

Knots: by default ("data") the knots are fixed at the interior data sites (the knots of the
quintic interpolant), so that for each ``s`` the fit is a linear smoother and ``tr(H)``
counts its degrees of freedom. With FITPACK's own adaptive knots the knot placement itself
follows the noise, ``tr(H)`` undercounts, and GCV picks near-interpolation (on the model's
takeoff with 2 mm noise: sigma ~0.1 mm instead of 2 mm; with data knots 1.6-1.9 mm).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import BSpline, PPoly, make_splrep
from scipy.optimize import brentq

DEGREE = 5
DEFAULT_GCV_SIGMA_GRID_M = np.geomspace(1e-4, 3e-2, 49)  # factor 1.13 between grid points


@dataclass(frozen=True, eq=False)
class SmoothedSeries:
    """One coordinate's quintic smoothing spline, with the data it was fitted to."""

    spline: BSpline
    t: np.ndarray  # fitted samples (NaNs dropped)
    y: np.ndarray
    s: float
    weights: np.ndarray | None = None

    @property
    def n(self) -> int:
        return len(self.t)

    def __call__(self, t, nu: int = 0) -> np.ndarray:
        return self.spline(t, nu)

    @property
    def residual_sum_of_squares(self) -> float:
        r = self.y - self.spline(self.t)
        if self.weights is not None:
            r = r * self.weights
        return float(r @ r)

    def effective_dof(self) -> float:
        """tr(H) of this fit (see the module docstring)."""
        return penalised_form(self.spline, self.t, self.y, self.weights).trace

    def ppoly(self) -> PPoly:
        """The spline as a piecewise polynomial without FITPACK's zero-length end pieces."""
        return spline_to_ppoly(self.spline)


def data_knots(t) -> np.ndarray:
    """The knot vector of the quintic interpolating spline on sites t (FITPACK's choice for
    s = 0): t[0] and t[-1] repeated six times and the interior sites t[3:-3]."""
    t = np.asarray(t, dtype=float)
    half = (DEGREE + 1) // 2
    return np.concatenate([np.full(DEGREE + 1, t[0]), t[half:-half], np.full(DEGREE + 1, t[-1])])


def fit_quintic(t, y, s: float, weights=None, knots: str = "data") -> SmoothedSeries:
    """FITPACK quintic smoothing spline of y(t) with smoothing condition s (NaNs dropped).

    knots="data": the knots of the interpolating spline (every interior data site), fixed,
    so the fit is a linear smoother whose degrees of freedom GCV can count; "adaptive":
    FITPACK chooses (fewer) knots itself.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    ok = np.isfinite(t) & np.isfinite(y)
    w = None
    if weights is not None:
        w = np.asarray(weights, dtype=float)
        ok &= np.isfinite(w)
        w = w[ok]
    t, y = t[ok], y[ok]
    if len(t) < DEGREE + 1:
        raise ValueError(f"a quintic spline needs at least {DEGREE + 1} samples, got {len(t)}")
    if knots == "data":
        kn = data_knots(t) if s > 0 else None  # s = 0: FITPACK interpolates on these knots
    elif knots == "adaptive":
        kn = None
    else:
        raise ValueError(f"knots: expected 'data' or 'adaptive', got {knots!r}")
    with warnings.catch_warnings():
        # FITPACK warns when s is too small to reach on its knots: the returned fit is then
        # (close to) the interpolant, which is what such an s asks for
        warnings.simplefilter("ignore", RuntimeWarning)
        spline = make_splrep(t, y, w=w, k=DEGREE, s=float(s), t=kn)
    return SmoothedSeries(spline, t, y, float(s), w)


def spline_to_ppoly(spline: BSpline) -> PPoly:
    """``PPoly.from_spline`` with the repeated boundary knots' empty intervals removed."""
    pp = PPoly.from_spline(spline)
    keep = np.diff(pp.x) > 0
    x = np.append(pp.x[:-1][keep], pp.x[-1])
    return PPoly(pp.c[:, keep], x)


# --------------------------------------------------------------------------------------
# the fit as a linear smoother: effective degrees of freedom and GCV
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PenalisedForm:
    """FITPACK's fit on its knots as a penalised least-squares spline."""

    lam: float  # penalty weight (relative to tr(B'WB) / tr(D'D))
    coefficients: np.ndarray
    trace: float  # tr(H), the effective degrees of freedom


def penalised_form(spline: BSpline, t, y, weights=None) -> PenalisedForm:
    """Recover ``lam`` and ``tr(H)`` for a FITPACK smoothing spline fitted to (t, y)."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    w2 = np.ones_like(t) if weights is None else np.asarray(weights, dtype=float) ** 2
    k = spline.k
    knots = spline.t
    nc = len(knots) - k - 1
    B = BSpline.design_matrix(t, knots, k).toarray()
    BtW = B.T * w2
    BtB = BtW @ B
    Bty = BtW @ y
    breaks = np.unique(knots)
    if len(breaks) > 2:
        mids = 0.5 * (breaks[:-1] + breaks[1:])
        dk = BSpline(knots, np.eye(nc), k).derivative(k)(mids)  # (intervals, nc)
        D = dk[1:] - dk[:-1]
        DtD = D.T @ D
        DtD *= np.trace(BtB) / np.trace(DtD)
    else:
        DtD = np.zeros_like(BtB)

    def solve(lam, rhs):
        return np.linalg.solve(BtB + lam * DtD, rhs)

    def rss(lam):
        r = y - B @ solve(lam, Bty)
        return float(r @ (w2 * r))

    target = float((y - spline(t)) @ (w2 * (y - spline(t))))
    lam = 0.0
    if np.any(DtD) and target > rss(0.0) * (1 + 1e-9) + 1e-300:
        lo, hi = -16.0, 12.0  # log10(lam) bracket
        if rss(10**hi) <= target:
            lam = 10**hi
        elif rss(10**lo) < target:
            lam = 10 ** brentq(lambda e: math.log(rss(10**e)) - math.log(target), lo, hi,
                               xtol=1e-12)
    coefficients = solve(lam, Bty)
    trace = float(np.trace(solve(lam, BtW) @ B))
    return PenalisedForm(lam, coefficients, trace)


@dataclass(frozen=True)
class GcvResult:
    """Pooled GCV over a grid of digitising sigma (s_j = n_j sigma^2 for each series j)."""

    sigma_m: float  # the chosen sigma
    grid_sigma_m: np.ndarray
    score: np.ndarray  # V(sigma) on the grid
    rss: np.ndarray  # pooled residual sum of squares on the grid
    trace: np.ndarray  # pooled tr(H) on the grid
    n: int  # pooled number of samples
    per_series_sigma_m: tuple = field(default=())  # only for per-series GCV


def _gcv_terms(t, y, s, knots):
    fit = fit_quintic(t, y, s, knots=knots)
    pf = penalised_form(fit.spline, fit.t, fit.y)
    return fit.residual_sum_of_squares, pf.trace, fit.n


def gcv_sigma(series: Sequence[tuple[np.ndarray, np.ndarray]],
              grid_sigma_m=DEFAULT_GCV_SIGMA_GRID_M, knots: str = "data") -> GcvResult:
    """Choose one digitising sigma for all series (t, y) by pooled GCV.

    V(sigma) = (sum_j RSS_j / N) / (1 - sum_j tr(H_j) / N)^2 with N = sum_j n_j. The minimum on
    the grid is refined by a parabola in log(sigma) through it and its neighbours.
    """
    grid = np.asarray(grid_sigma_m, dtype=float)
    clean = []
    for t, y in series:
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        ok = np.isfinite(t) & np.isfinite(y)
        clean.append((t[ok], y[ok]))
    n_total = sum(len(t) for t, _ in clean)
    rss = np.zeros(len(grid))
    trace = np.zeros(len(grid))
    for i, sigma in enumerate(grid):
        for t, y in clean:
            r, tr, _ = _gcv_terms(t, y, len(t) * sigma**2, knots)
            rss[i] += r
            trace[i] += tr
    with np.errstate(divide="ignore"):
        score = (rss / n_total) / (1.0 - trace / n_total) ** 2
    score[trace >= n_total - 1e-9] = np.inf
    i = int(np.argmin(score))
    sigma = grid[i]
    if 0 < i < len(grid) - 1 and np.all(np.isfinite(score[i - 1:i + 2])):
        x = np.log(grid[i - 1:i + 2])
        a, b, _ = np.polyfit(x, score[i - 1:i + 2], 2)
        if a > 0:
            sigma = float(np.exp(np.clip(-b / (2 * a), x[0], x[2])))
    return GcvResult(float(sigma), grid, score, rss, trace, n_total)


def gcv_sigma_per_series(series, grid_sigma_m=DEFAULT_GCV_SIGMA_GRID_M,
                         knots: str = "data") -> GcvResult:
    """GCV separately for each series; ``sigma_m`` is the RMS of the per-series choices."""
    per = [gcv_sigma([s], grid_sigma_m, knots) for s in series]
    sig = np.array([p.sigma_m for p in per])
    return GcvResult(float(np.sqrt(np.mean(sig**2))), per[0].grid_sigma_m,
                     np.sum([p.score for p in per], axis=0), np.sum([p.rss for p in per], 0),
                     np.sum([p.trace for p in per], axis=0), sum(p.n for p in per),
                     tuple(float(v) for v in sig))
