"""The end of a contact: the instant the foot leaves the ground for good, and the takeoff
values taken there (the loop that finds the takeoff step is highjump.runtime.simulation).

A run's status codes, the confirmation that the foot stays out (`confirmation_steps`), the
liftoff inside a step (a bracketed Newton iteration on the lower foot point's height,
`liftoff_state`), the row of takeoff outputs the batch kernel and `Simulator.run` share
(`takeoff_outputs`), and the `TakeoffResult` built from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from highjump.generated import full as eom
from highjump.physics import prescribed
from highjump.runtime.dynamics import N_AUX, N_STATE, NQ, rhs
from highjump.runtime.integrator import rk4_step

FLIGHT_WINDOW_S = 0.1
# the foot has left for good once no point is back in the ground this long after it left (a
# toe that rises a few um and touches again is still on the ground; _step_until_takeoff)
LIFTOFF_CONFIRMATION_S = 0.002


@njit(cache=True)
def confirmation_steps(dt: float) -> int:
    """Steps a run goes on after the takeoff step to confirm it (the prefix cache's bound)."""
    return int(math.ceil(LIFTOFF_CONFIRMATION_S / dt - 1e-9))

TAKEOFF, NOT_FINITE, NOT_POSITIVE_DEFINITE, TOO_DEEP, NO_TAKEOFF, FREE_FOOT_DOWN = range(6)
STATUS = {
    TAKEOFF: "takeoff",
    NOT_FINITE: "state became non-finite (NaN or inf)",
    NOT_POSITIVE_DEFINITE: "mass matrix not positive definite",
    TOO_DEEP: "a foot point penetrated the ground beyond the depth bound",
    NO_TAKEOFF: "no takeoff within the time limit",
    FREE_FOOT_DOWN: "the free (swing) foot reached the ground, which the model has no contact "
                    "for: not a one-footed takeoff",
}



@dataclass
class TakeoffResult:
    ok: bool
    status: str
    contact_time_s: float = math.nan  # touchdown to the liftoff (takeoff_step_liftoff)
    peak_height_m: float = math.nan
    takeoff_com_m: tuple = (math.nan, math.nan)
    takeoff_com_velocity_m_s: tuple = (math.nan, math.nan)
    angular_momentum_kg_m2_s: float = math.nan  # forward somersault component, -H_z
    knee_takeoff_deg: float = math.nan
    ankle_takeoff_deg: float = math.nan
    knee_flight_max_deg: float = math.nan  # extrapolated from the liftoff
    ankle_flight_max_deg: float = math.nan
    # largest total ground force over the contact (N): vertical, and horizontal magnitude
    peak_vertical_force_n: float = math.nan
    peak_horizontal_force_n: float = math.nan
    histories: dict = field(default_factory=dict, repr=False)

    def summary(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "histories"}


def flight_extrapolated_max(theta, omega, alpha, window=FLIGHT_WINDOW_S) -> float:
    """Largest angle over the first `window` s of flight at constant angular acceleration."""
    candidates = [theta, theta + omega * window + 0.5 * alpha * window**2]
    if alpha != 0.0:
        tau = -omega / alpha
        if 0.0 < tau < window:
            candidates.append(theta + omega * tau + 0.5 * alpha * tau**2)
    return max(candidates)


@njit(cache=True)
def contact_peaks(hist_aux, n, out):
    """out = (largest total vertical, largest |total horizontal|) ground force (N) over the
    auxiliaries of steps 0..n (rhs's toe and heel forces at the start of each step)."""
    fy_max = 0.0
    fx_max = 0.0
    for k in range(n + 1):
        fy = hist_aux[k, 1] + hist_aux[k, 3]
        fx = abs(hist_aux[k, 0] + hist_aux[k, 2])
        fy_max = max(fy_max, fy)
        fx_max = max(fx_max, fx)
    out[0] = fy_max
    out[1] = fx_max


# takeoff_outputs' row: BODY_OUTPUTS, knee and ankle (angle, rate, acceleration; rad), all at
# the liftoff; the liftoff instant (s)
_N_BODY = len(eom.BODY_OUTPUTS)
_KNEE, _ANKLE = eom.COORDINATES.index("theta_knee"), eom.COORDINATES.index("theta_ankle")
_LIFTOFF = _N_BODY + 6
N_TAKEOFF_OUTPUTS = _N_BODY + 7
LIFTOFF_TOLERANCE_S = 1e-9
LIFTOFF_ITERATIONS = 8


@njit(cache=True)
def _lowest_point(t, y, model, r, kin):
    """(height, vertical velocity) of the lower foot point of state y at t (m, m/s)."""
    prescribed.evaluate_all(model.pp_breaks, model.pp_coefs, model.pp_n, t, r)
    eom.contact_kinematics(y[:NQ], y[NQ:2 * NQ], r, model.p, kin)
    c = 0 if kin[1] <= kin[5] else 4
    return kin[c + 1], kin[c + 3]


@njit(cache=True)
def liftoff_state(n, dt, y0, anchors0, y1, model, controls, work, stages, aux, y_out):
    """The instant in step n (from (n dt, y0) to ((n + 1) dt, y1), the lower foot point in the
    ground at its start and out at its end) at which that point rises through the ground, its
    state into y_out; returns the instant (s).

    The state is an RK4 step from the step's start (y0, its anchors anchors0) of the length
    found by a bracketed Newton iteration on the lower point's height (converged to 1e-9 s):
    the takeoff state is the step's end, up to one step after the foot left, and the liftoff
    quantities change within a fraction of a ms. stages, aux: scratch for rk4_step."""
    r, kin = work[2], work[4]
    t0 = n * dt
    h0, _ = _lowest_point(t0, y0, model, r, kin)
    h1, _ = _lowest_point((n + 1) * dt, y1, model, r, kin)
    saved = model.anchors.copy()
    lo, hi = 0.0, dt  # the lower point is in the ground at lo, out at hi
    tau = dt * h0 / (h0 - h1)  # the chord's crossing, then Newton
    tau_state = dt
    for _ in range(LIFTOFF_ITERATIONS):
        if not lo < tau < hi:
            tau = 0.5 * (lo + hi)
        y_out[:] = y0
        model.anchors[:] = anchors0
        rk4_step(t0, y_out, tau, model, controls, work, stages, aux)
        tau_state = tau
        h, v = _lowest_point(t0 + tau, y_out, model, r, kin)
        tau, lo, hi, done = liftoff_newton(tau, h, v, lo, hi)
        if done:
            break
    model.anchors[:] = saved
    return t0 + tau_state


@njit(cache=True)
def liftoff_newton(tau, h, v, lo, hi):
    """One iteration of the liftoff search at sub-step tau, where the lower foot point is at
    height h rising at v: (next tau, lo, hi, converged). The bracket [lo, hi] (in the ground at
    lo, out at hi) narrowed, the Newton step on the height (half the bracket where the point
    does not rise); converged once the step is below LIFTOFF_TOLERANCE_S. The caller brings a
    next tau outside the bracket back to its middle."""
    if h < 0.0:
        lo = tau
    else:
        hi = tau
    step = -h / v if v > 0.0 else 0.5 * (lo + hi) - tau
    return tau + step, lo, hi, abs(step) < LIFTOFF_TOLERANCE_S


@njit(cache=True)
def takeoff_step_liftoff(n, dt, hist_y, hist_anchor, model, controls, work, stages, aux,
                         y_lift):
    """liftoff_state in the last step before the takeoff at step n whose start has a foot
    point in the ground (the takeoff step, or an earlier one when a point still descending
    out of the ground delayed the takeoff rule); the takeoff state if none has."""
    r, kin = work[2], work[4]
    k = n - 1
    while k >= 0:
        h, _ = _lowest_point(k * dt, hist_y[k], model, r, kin)
        if h < 0.0:
            return liftoff_state(k, dt, hist_y[k], hist_anchor[k], hist_y[k + 1], model,
                                 controls, work, stages, aux, y_lift)
        k -= 1
    y_lift[:] = hist_y[n]
    return n * dt


@njit(cache=True, nogil=True)
def takeoff_outputs(n, dt, hist_y, hist_anchor, model, controls, work, out):
    """What a takeoff result needs at the liftoff (takeoff_step_liftoff: the instant inside
    the step before the takeoff step n at which the foot left the ground for good), into
    `out`; rhs's auxiliaries at step n's state are left in work[-1] (its history row)."""
    y = hist_y[n].copy()
    dy = np.zeros(y.shape[0])
    y_lift = np.empty(y.shape[0])
    aux = np.empty(N_AUX)
    stages = (np.zeros(N_STATE), np.zeros(N_STATE), np.zeros(N_STATE), np.zeros(N_STATE),
              np.zeros(N_STATE))
    t_lift = takeoff_step_liftoff(n, dt, hist_y, hist_anchor, model, controls, work, stages,
                                  aux, y_lift)
    rhs(t_lift, y_lift, dy, model, controls, work)
    body = np.zeros(_N_BODY)
    eom.body_outputs(y_lift[:NQ], y_lift[NQ:2 * NQ], work[2], model.p, body)  # r at t_lift
    out[:_N_BODY] = body
    out[_LIFTOFF] = t_lift
    for k, j in enumerate((_KNEE, _ANKLE)):
        out[_N_BODY + 3 * k] = y_lift[j]
        out[_N_BODY + 3 * k + 1] = y_lift[NQ + j]
        out[_N_BODY + 3 * k + 2] = dy[NQ + j]
    rhs(n * dt, y, dy, model, controls, work)


def takeoff_result(row, g, histories=None, peaks=(math.nan, math.nan)) -> TakeoffResult:
    """The result of a takeoff from its `takeoff_outputs` row (the contact ends at the
    liftoff there); `peaks` from `contact_peaks`."""
    com_x, com_y, vx, vy, h_z = row[:5]
    # the flight's extrapolation starts where the foot left for good: the foot's angular
    # acceleration changes by about 1e6 rad/s^3 there
    knee, ankle = tuple(row[_N_BODY:_N_BODY + 3]), tuple(row[_N_BODY + 3:_N_BODY + 6])
    return TakeoffResult(
        ok=True, status=STATUS[TAKEOFF], contact_time_s=float(row[_LIFTOFF]),
        peak_height_m=float(com_y + max(vy, 0.0) ** 2 / (2 * g)),
        takeoff_com_m=(float(com_x), float(com_y)),
        takeoff_com_velocity_m_s=(float(vx), float(vy)),
        angular_momentum_kg_m2_s=float(-h_z),
        knee_takeoff_deg=math.degrees(knee[0]),
        ankle_takeoff_deg=math.degrees(ankle[0]),
        knee_flight_max_deg=math.degrees(flight_extrapolated_max(*knee)),
        ankle_flight_max_deg=math.degrees(flight_extrapolated_max(*ankle)),
        peak_vertical_force_n=float(peaks[0]), peak_horizontal_force_n=float(peaks[1]),
        histories=histories or {})
