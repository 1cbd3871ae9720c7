"""The step in which a foot point lands, split at the landing (session 22).

Across a landing the pad's force starts from zero and its rate jumps: a kink inside an RK4
step, which RK4 integrates at second order only. The landing step carried most of a
takeoff's angular-momentum error at the 0.4 ms step (README, Step convergence). Split at the
landing instant, both parts are smooth, and the takeoff stays a smooth function of the
controls, which a refinement triggered by the event would not be (it jumps where the landing
moves from one step to the next). highjump.runtime.simulation's kernel and the energy and
rotation replays (highjump.checks.energy) split the same steps the same way.
"""

from __future__ import annotations

import math

from numba import njit

from highjump.generated import full as eom
from highjump.physics import prescribed
from highjump.runtime.dynamics import NQ
from highjump.runtime.integrator import rk4_step
from highjump.runtime.takeoff import LIFTOFF_ITERATIONS, liftoff_newton


@njit(cache=True)
def landing_point(anchors, kin_start, kin_end):
    """The foot point that landed during a step (no anchor at its start, in the ground at its
    end): 0 toe, 1 heel, the first to cross by the chord if both did (only that one is
    located); -1 if none."""
    first, first_share = -1, 2.0
    for c in range(2):
        y0, y1 = kin_start[4 * c + 1], kin_end[4 * c + 1]
        if math.isnan(anchors[c]) and y1 < 0.0:
            share = y0 / (y0 - y1) if y0 > 0.0 else 0.0  # the chord's crossing
            if share < first_share:
                first, first_share = c, share
    return first


@njit(cache=True)
def landing_in_step(t, dt, y_start, y, model, r, kin_start, kin_end):
    """The foot point that landed in the RK4 step from (t, y_start) to (t + dt, y)
    (landing_point; -1 if none), with the model's anchors at the step's start. The
    kinematics only when a point has no anchor (the start's only when one is in the ground
    at the end)."""
    anchors = model.anchors
    if not (math.isnan(anchors[0]) or math.isnan(anchors[1])):
        return -1
    prescribed.evaluate_all(model.pp_breaks, model.pp_coefs, model.pp_n, t + dt, r)
    eom.contact_kinematics(y[:NQ], y[NQ:2 * NQ], r, model.p, kin_end)
    if not ((math.isnan(anchors[0]) and kin_end[1] < 0.0)
            or (math.isnan(anchors[1]) and kin_end[5] < 0.0)):
        return -1
    prescribed.evaluate_all(model.pp_breaks, model.pp_coefs, model.pp_n, t, r)
    eom.contact_kinematics(y_start[:NQ], y_start[NQ:2 * NQ], r, model.p, kin_start)
    return landing_point(anchors, kin_start, kin_end)


@njit(cache=True)
def landing_step(t, y_start, y, dt, c, model, controls, work, stages, aux, r, kin):
    """The step from (t, y_start) in which foot point c lands, taken again in two RK4 steps
    split at the landing instant, into y: the instant by a bracketed Newton iteration on the
    point's height (takeoff.liftoff_newton, the state an RK4 step from the start, as the
    liftoff's), the point anchored there, then the rest of the step. Takes stages[0] as the
    right-hand side at (t, y_start), as rk4_step leaves it. Returns (False if a stage failed,
    the landing's time from the step's start)."""
    anchors = model.anchors
    lo, hi = 0.0, dt  # out of the ground at lo, in it at hi
    prescribed.evaluate_all(model.pp_breaks, model.pp_coefs, model.pp_n, t, r)
    eom.contact_kinematics(y_start[:NQ], y_start[NQ:2 * NQ], r, model.p, kin)
    h0 = kin[4 * c + 1]
    prescribed.evaluate_all(model.pp_breaks, model.pp_coefs, model.pp_n, t + dt, r)
    eom.contact_kinematics(y[:NQ], y[NQ:2 * NQ], r, model.p, kin)
    tau = dt * h0 / (h0 - kin[4 * c + 1])
    tau_state = dt
    ok = True
    for _ in range(LIFTOFF_ITERATIONS):
        if not lo < tau < hi:
            tau = 0.5 * (lo + hi)
        y[:] = y_start
        ok = rk4_step(t, y, tau, model, controls, work, stages, aux, True)
        tau_state = tau
        prescribed.evaluate_all(model.pp_breaks, model.pp_coefs, model.pp_n, t + tau, r)
        eom.contact_kinematics(y[:NQ], y[NQ:2 * NQ], r, model.p, kin)
        # (the height's sign turned: a landing is a liftoff run backwards)
        tau, lo, hi, done = liftoff_newton(tau, -kin[4 * c + 1], -kin[4 * c + 3], lo, hi)
        if done or not ok:
            break
    anchors[c] = kin[4 * c]
    ok &= rk4_step(t + tau_state, y, dt - tau_state, model, controls, work, stages, aux)
    return ok, tau_state
