"""Prescribed joint-angle histories (elbow and free knee) as piecewise polynomials.

Each joint's history is a table of breakpoints and local power-basis coefficients, the form
a scipy spline (PPoly) converts to, so the interim history and the recording's quintic
splines are evaluated by the same Numba code. Before the first breakpoint the first piece
is extrapolated, after the last the last piece is.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from scipy.interpolate import PPoly

N_COEFFS = 6  # quintic


@njit(cache=True)
def evaluate(breaks, coefs, n_pieces, t):
    """(angle, rate, acceleration) at time t of one joint's piecewise quintic."""
    i = 0
    while i < n_pieces - 1 and t >= breaks[i + 1]:
        i += 1
    s = t - breaks[i]
    c = coefs[i]
    a = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
    v = c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])))
    acc = 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]))
    return a, v, acc


@njit(cache=True)
def evaluate_all(breaks, coefs, n_pieces, t, out):
    """out = (theta, omega, alpha) for each joint in turn: the generated `r` slots."""
    for j in range(breaks.shape[0]):
        a, v, acc = evaluate(breaks[j], coefs[j], n_pieces[j], t)
        out[3 * j] = a
        out[3 * j + 1] = v
        out[3 * j + 2] = acc


class PrescribedMotion:
    """Histories of the prescribed joints, packed for the Numba right-hand side."""

    def __init__(self, pieces: list[PPoly], joints: tuple[str, ...], source: str):
        if len(pieces) != len(joints):
            raise ValueError("one piecewise polynomial per prescribed joint is needed")
        self.joints = joints
        self.source = source
        m = max(pp.c.shape[1] for pp in pieces)
        self.breaks = np.full((len(pieces), m + 1), np.inf)
        self.coefs = np.zeros((len(pieces), m, N_COEFFS))
        self.n_pieces = np.zeros(len(pieces), dtype=np.int64)
        for j, pp in enumerate(pieces):
            order = pp.c.shape[0]
            if order > N_COEFFS:
                raise ValueError(f"{joints[j]}: polynomial order {order - 1} exceeds quintic")
            n = pp.c.shape[1]
            self.breaks[j, : n + 1] = pp.x
            # PPoly stores the highest power first; we store ascending powers
            self.coefs[j, :n, :order] = pp.c[::-1].T
            self.n_pieces[j] = n

    def at(self, t: float) -> np.ndarray:
        out = np.empty(3 * len(self.joints))
        evaluate_all(self.breaks, self.coefs, self.n_pieces, t, out)
        return out


def quintic_to_rest(theta0, omega0, theta1, duration):
    """Coefficients (ascending) of the quintic from (theta0, omega0, 0) to (theta1, 0, 0)."""
    T = duration
    A = np.array([[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4],
                  [6 * T, 12 * T**2, 20 * T**3]])
    b = np.array([theta1 - theta0 - omega0 * T, -omega0, 0.0])
    c3, c4, c5 = np.linalg.solve(A, b)
    return np.array([theta0, omega0, 0.0, c3, c4, c5])


def interim_motion(table1: dict, spec: dict) -> PrescribedMotion:
    """The interim elbow and free-knee history used until the recording provides splines.

    Each joint starts at Table 1's angle and rate and follows a quintic to rest at a target
    angle by a target time (spec, in the data file); a joint with a final stage then moves
    rest to rest to its final angle by the final time; then it holds.
    """
    pieces = []
    for joint in ("elbow", "free_knee"):
        th0, om0 = table1[joint]
        th1, t1, *final = spec[joint]
        stages = [quintic_to_rest(th0, om0, th1, t1)]
        times = [0.0, t1]
        if final:
            th2, t2 = final
            if not t2 > t1:
                raise ValueError(f"{joint}: final time {t2} s must come after the target "
                                 f"time {t1} s")
            stages.append(quintic_to_rest(th1, 0.0, th2, t2 - t1))  # rest to rest
            times.append(t2)
            th1 = th2
        hold = np.zeros(N_COEFFS)
        hold[0] = th1
        stages.append(hold)
        times.append(max(10.0, times[-1] + 1.0))
        pieces.append(PPoly(np.column_stack(stages)[::-1], np.array(times)))
    return PrescribedMotion(pieces, ("elbow", "free_knee"),
                            source="interim: quintic from Table 1 to rest, then hold")
