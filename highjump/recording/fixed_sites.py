"""The data-knot smoothing spline of `smoothing.fit_quintic`, precomputed for fixed sample times.

A diagnosis processes thousands of simulated recordings sampled at one recording's frames.
On fixed sites the fit with the smoothing condition s is the penalised least-squares spline
``c = (B'B + lam D'D)^-1 B'y`` (smoothing.penalised_form) at the ``lam`` where the residual
sum of squares equals s. In the Demmler-Reinsch basis (the SVD ``J B^-1 = W diag(sqrt l) V'``,
J the jumps, ``z = V'y``) the fit shrinks each component, ``b_i = z_i / (1 + lam l_i)``, and
the residual is ``sum_i (z_i lam l_i / (1 + lam l_i))^2`` (B is square on data knots:
nothing outside its range), so finding lam is a one-dimensional root search on precomputed
numbers. FITPACK stops its own search once the residual is within 0.1 % of s, and on
near-quintic paths (s above the quintic's own residual) returns a rougher spline than its
criterion asks; this one solves the criterion to rounding (measured in the tests).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.interpolate import BSpline

from highjump.recording.smoothing import DEGREE, SmoothedSeries, data_knots

_LOG_LAM = (-16.0, 12.0)  # bracket of log10(lam), as smoothing.penalised_form
_BISECTIONS = 60


class FixedSitesSmoother:
    """Quintic smoothing splines on data knots for any series sampled at the sites `t`."""

    def __init__(self, t):
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or len(t) < DEGREE + 1 or np.any(np.diff(t) <= 0):
            raise ValueError(f"need at least {DEGREE + 1} increasing sites, got {t!r}")
        self.t = t
        self.knots = data_knots(t)
        n = len(t)
        basis = BSpline.design_matrix(t, self.knots, DEGREE).toarray()
        breaks = np.unique(self.knots)
        mids = 0.5 * (breaks[:-1] + breaks[1:])
        dk = BSpline(self.knots, np.eye(n), DEGREE).derivative(DEGREE)(mids)
        jumps = dk[1:] - dk[:-1]
        scale = np.sqrt(np.trace(basis.T @ basis) / np.sum(jumps**2))  # as penalised_form
        # the penalty on the fitted values f = B c is |J B^-1 f|^2; its SVD keeps the small
        # singular values accurate where an eigendecomposition of the square loses them
        _, sv, vt = np.linalg.svd(scale * np.linalg.solve(basis.T, jumps.T).T)
        eig = np.zeros(n)
        eig[:len(sv)] = sv**2
        eig[n - (DEGREE + 1):] = 0.0  # the quintics are not penalised
        self.eigenvalues = eig
        self._project = vt                             # y -> z
        self._coefficients = np.linalg.solve(basis, vt.T)  # shrunk z -> spline coefficients
        self._designs: dict = {}

    def design(self, times, nu: int = 0) -> np.ndarray:
        """(len(times), n): the fits' nu-th derivatives at `times` are design @ coefficients
        (extrapolated past the sites as the fitted splines are); remembered per times."""
        times = np.asarray(times, dtype=float)
        key = (times.tobytes(), nu)
        if key not in self._designs:
            basis = BSpline(self.knots, np.eye(len(self.t)), DEGREE, extrapolate=True)
            self._designs[key] = basis(times, nu)
        return self._designs[key]


    def lam(self, z: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Per column of z, the lam whose residual is s (0: interpolate; inf: the quintic
        polynomial, when s is at least its residual)."""
        lam = _bisect_log_lam(np.ascontiguousarray(z, dtype=np.float64),
                              np.ascontiguousarray(s, dtype=np.float64), self.eigenvalues)
        lam[s <= 0.0] = 0.0
        lam[s >= np.sum(z[self.eigenvalues > 0] ** 2, axis=0)] = np.inf
        return lam

    def coefficients(self, y: np.ndarray, s) -> np.ndarray:
        """Spline coefficients (n, k) of the columns of y (n, k), smoothing conditions s (k,)."""
        y = np.asarray(y, dtype=float)
        if y.ndim != 2 or y.shape[0] != len(self.t) or not np.all(np.isfinite(y)):
            raise ValueError(f"y: expected finite ({len(self.t)}, k), got shape {y.shape}")
        s = np.broadcast_to(np.asarray(s, dtype=float), (y.shape[1],)).copy()
        z = self._project @ y
        lam = self.lam(z, s)
        with np.errstate(invalid="ignore"):
            shrink = 1.0 / (1.0 + lam[None, :] * self.eigenvalues[:, None])
        shrink[:, np.isinf(lam)] = (self.eigenvalues == 0.0)[:, None]
        return self._coefficients @ (z * shrink)

    def series(self, y: np.ndarray, s) -> list[SmoothedSeries]:
        """One SmoothedSeries per column of y, as fit_quintic(t, column, s) returns."""
        s = np.broadcast_to(np.asarray(s, dtype=float), (np.shape(y)[1],))
        c = self.coefficients(y, s)
        return [SmoothedSeries(BSpline(self.knots, c[:, j], DEGREE, extrapolate=True),
                               self.t, np.asarray(y[:, j], dtype=float), float(s[j]))
                for j in range(c.shape[1])]


@njit(cache=True)
def _bisect_log_lam(z, s, eig):
    """Bisection on log10(lam) per column: rss(lam) = sum_i (z_i f_i / (1 + f_i))^2 with
    f_i = lam l_i grows with lam; the sum runs over rows in order, as numpy's does along
    axis 0 of two or more columns, so the result is numpy's to the last bit there (a single
    column numpy sums pairwise: equal to rounding)."""
    n, k = z.shape
    out = np.empty(k)
    for j in range(k):
        lo, hi = _LOG_LAM
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            lam = 10.0 ** mid
            rss = 0.0
            for i in range(n):
                f = lam * eig[i]
                e = z[i, j] * f / (1.0 + f)
                rss += e * e
            if rss < s[j]:
                lo = mid
            else:
                hi = mid
        out[j] = 10.0 ** (0.5 * (lo + hi))
    return out
