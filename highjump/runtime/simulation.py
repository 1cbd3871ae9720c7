"""One simulated takeoff: from touchdown to the instant the foot leaves the ground.

`Simulator` holds the packed model and preallocated work arrays, so an optimiser can call
`run` millions of times without allocation in the loop. A run that fails (non-finite state,
mass matrix not positive definite, penetration beyond a bound, no takeoff in time) returns a
flagged `TakeoffResult` with the reason; it never raises.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from highjump.generated import full as eom
from highjump.physics import forces, prescribed
from highjump.physics.activation import activation_levels
from highjump.runtime.dynamics import N_AUX, N_STATE, NQ, Workspace, rhs
from highjump.runtime.integrator import Stages, StepScheme, rk4_step, rkc_step, step_scheme
from highjump.runtime.landing import landing_in_step, landing_step
from highjump.runtime.model import ModelArrays
from highjump.runtime.prefix_cache import StoredRun, TrajectoryCache, model_signature
from highjump.runtime.takeoff import (  # noqa: F401 (STATUS codes and results: the API)
    FREE_FOOT_DOWN,
    N_TAKEOFF_OUTPUTS,
    NO_TAKEOFF,
    NOT_FINITE,
    NOT_POSITIVE_DEFINITE,
    STATUS,
    TAKEOFF,
    TOO_DEEP,
    TakeoffResult,
    confirmation_steps,
    contact_peaks,
    flight_extrapolated_max,
    takeoff_outputs,
    takeoff_result,
)
from highjump.runtime.touchdown import INITIAL_LEVELS, feasible_controls, initial_state

DEFAULT_STEP_S = 0.0004
# steps a Simulator accepts: below, the histories need GBs; above, the contact is not resolved
STEP_RANGE_S = (1e-5, 0.001)
DEFAULT_MAX_TIME_S = 0.5
DEFAULT_MAX_DEPTH_M = 0.06
REGIME_TORQUE_N_M = 1.0  # a generator carrying more is in the taut regime (_same_regime)


@njit(cache=True, nogil=True)  # nogil: simulators on several Python threads (ThreadedEvaluator)
def _integrate(y, model, controls, dt, max_depth, work, stages, hist_y, hist_aux, hist_anchor,
               n0, scheme, coef, hist_ctl):
    """`_step_until_takeoff`, and the anchors at its last state into hist_anchor."""
    status, n = _step_until_takeoff(y, model, controls, dt, max_depth, work, stages, hist_y,
                                    hist_aux, hist_anchor, n0, scheme, coef, hist_ctl)
    hist_anchor[n, 0] = model.anchors[0]
    hist_anchor[n, 1] = model.anchors[1]
    if status != TAKEOFF:  # (a takeoff's row is written by the loop)
        hist_ctl[n, 0] = 0.0
        hist_ctl[n, 1] = np.nan
    return status, n


@njit(cache=True)
def _after_step(y, model, t1, max_depth, r, kin, free_foot):
    """The failure status of the state y at t1, or -1 if it may go on (kin and r then hold
    its contact kinematics and prescribed motion)."""
    for i in range(y.shape[0]):
        if not math.isfinite(y[i]):
            return NOT_FINITE
    prescribed.evaluate_all(model.pp_breaks, model.pp_coefs, model.pp_n, t1, r)
    eom.contact_kinematics(y[:NQ], y[NQ:2 * NQ], r, model.p, kin)
    if kin[1] < -max_depth or kin[5] < -max_depth:
        return TOO_DEEP
    eom.free_foot_heights(y[:NQ], y[NQ:2 * NQ], r, model.p, free_foot)
    if free_foot[0] < 0.0 or free_foot[1] < 0.0:
        return FREE_FOOT_DOWN
    return -1


@njit(cache=True)
def _anchors_changed(before, anchors):
    """Whether a contact point landed, lifted or slid (its anchor set, released or moved)."""
    for c in range(2):
        if not ((math.isnan(before[c]) and math.isnan(anchors[c])) or before[c] == anchors[c]):
            return True
    return False


@njit(cache=True)
def _same_regime(aux_a, aux_b):
    """Whether two right-hand sides' auxiliaries have every generator in the same regime
    (carrying more than REGIME_TORQUE_N_M, or slack / unable to push: T = 0; an idle
    generator's SEC hovering at its slack point flips 0 / 0.01 N m) and each foot point's
    vertical force on the same side of zero: the switches inside the force laws a coarse step
    must not cross (an RKC2 step across a slack SEC taking up measured 300 N m where RK4 gave
    70)."""
    for i in range(4, 14):
        if (aux_a[i] > REGIME_TORQUE_N_M) != (aux_b[i] > REGIME_TORQUE_N_M):
            return False
    return (aux_a[1] > 0.0) == (aux_b[1] > 0.0) and (aux_a[3] > 0.0) == (aux_b[3] > 0.0)


@njit(cache=True)
def _step_until_takeoff(y, model, controls, dt, max_depth, work, stages, hist_y, hist_aux,
                        hist_anchor, n0, scheme, coef, hist_ctl):
    """Step from step `n0` (y and the model's anchors as they were there) until takeoff;
    returns (status, step index of takeoff or of the failure). Each step's start state and
    contact anchors go to hist_y and hist_anchor, its auxiliaries to hist_aux, and the step
    scheme's state (fine steps without a contact event so far, the total vertical force after
    the last step) to hist_ctl, so a later run can start from any stored step
    (highjump.runtime.prefix_cache).

    scheme = StepScheme.arrays()[0]: with coarse = 1, RK4 at dt throughout, a step in which a
    foot point lands split at the landing (highjump.runtime.landing; scheme[3] = 0: not).
    Otherwise (the hybrid) an RKC2 step (coef) over `coarse` steps is tried once `quiet_steps`
    fine steps in a row have changed no contact anchor (no point landing, lifting or sliding),
    no force law's regime (_same_regime: a generator slack or taut, a foot point's force zero or
    not) and moved the total vertical ground force by at most force_change_n each. A coarse step
    after which an anchor or a regime would differ from its start (one right-hand side more at
    its end), or that fails, is undone and the same span taken by RK4 steps, so every contact
    event, every switch inside the force laws and the takeoff are resolved at dt. The rows
    inside a coarse step hold the state interpolated linearly and the auxiliaries of its start,
    and are marked NaN in hist_ctl: no later run starts from them.

    Takeoff is the foot leaving the ground for good: the returned step is the end of the
    first step after which neither foot point is in the ground (both at or above it) and
    neither is moving down, provided no point is back in the ground for LIFTOFF_CONFIRMATION_S
    after it (the loop steps on that long; a point that lands again continues the contact,
    and the next such step is the candidate). A point still descending lands again (the
    forefoot in a slap, after the heel has risen out of its pad). A toe that rises a few um at
    a few cm/s and touches again 1-2 ms later is still on the ground: ending the contact at
    the first rise made the contact time depend on whether a step's end caught that rise
    (session 19: the standard Opt 3 ended at 179.2 ms at 0.4 ms and at 176.5 at 0.1 ms; it
    leaves for good at 178.8 at both). The instant inside the step is found afterwards
    (takeoff_outputs). A foot that rises and stays out has taken off, so a hop or a skate
    ends the takeoff. A point in the ground whose pad recovers slower than it rises carries
    no force for a moment without leaving (depth-proportional damping); the audit reports
    such gaps, airborne ones included. The free foot has no ground contact: a run whose free
    toe or heel reaches the ground stops (FREE_FOOT_DOWN), so no result swings it through
    the floor.
    """
    contact, anchors = model.contact, model.anchors
    r, kin = work[2], work[4]
    f = np.empty(4)
    free_foot = np.empty(2)
    before = np.empty(2)
    y_start = np.empty(y.shape[0])
    coarse, quiet_needed, force_change = int(scheme[0]), scheme[1], scheme[2]
    locate_landings = scheme[3] > 0.0
    aux_scratch = np.empty(hist_aux.shape[1])
    kin_end = np.empty(8)
    quiet, fy_last = hist_ctl[n0, 0], hist_ctl[n0, 1]
    max_steps = hist_y.shape[0] - 1
    n_confirm = confirmation_steps(dt)
    candidate = -1  # the step the foot left at, while it has not yet stayed out n_confirm
    n = n0
    known = False  # stages[0] and hist_aux[n] hold the right-hand side at (t, y) already
    while n < max_steps:
        t = n * dt
        hist_y[n] = y
        hist_anchor[n, 0] = anchors[0]
        hist_anchor[n, 1] = anchors[1]
        hist_ctl[n, 0] = quiet
        hist_ctl[n, 1] = fy_last
        if coarse > 1 and candidate < 0 and quiet >= quiet_needed and n + coarse <= max_steps:
            y_start[:] = y
            before[0], before[1] = anchors[0], anchors[1]
            accept = rkc_step(t, y, coarse * dt, coef, model, controls, work, stages,
                              hist_aux[n], known)
            stages_ok = accept
            accept = accept and _after_step(y, model, t + coarse * dt, max_depth, r, kin,
                                            free_foot) < 0
            if accept:  # the end's right-hand side: every force law in the same regime
                # (at the time the next step starts from, to the last bit: reused there)
                accept = rhs((n + coarse) * dt, y, stages[1], model, controls, work)
                accept = accept and _same_regime(hist_aux[n], work[-1])
            if accept:  # still in the ground, no point landed, lifted or slid
                accept = forces.update_anchors(kin, anchors, contact, f)
                accept = accept and not _anchors_changed(before, anchors)
            if accept:
                for k in range(1, coarse):
                    w = k / coarse
                    for i in range(y.shape[0]):
                        hist_y[n + k, i] = (1.0 - w) * y_start[i] + w * y[i]
                    hist_aux[n + k] = hist_aux[n]
                    hist_anchor[n + k, 0] = anchors[0]
                    hist_anchor[n + k, 1] = anchors[1]
                    hist_ctl[n + k, 0] = np.nan
                    hist_ctl[n + k, 1] = np.nan
                hist_y[n + coarse] = y
                fy_last = f[1] + f[3]
                # the end's right-hand side (same state and anchors) is the next step's first
                stages[0][:] = stages[1]
                hist_aux[n + coarse] = work[-1]
                known = True
                n += coarse
                continue
            y[:] = y_start  # undone: RK4 steps, and no new attempt before its span has passed
            anchors[0], anchors[1] = before[0], before[1]
            quiet = quiet_needed - coarse
            known = stages_ok  # stages[0]: the right-hand side at the start, kept
        y_start[:] = y
        before[0], before[1] = anchors[0], anchors[1]
        ok = rk4_step(t, y, dt, model, controls, work, stages, hist_aux[n], known)
        known = False
        if ok and locate_landings:
            c = landing_in_step(t, dt, y_start, y, model, r, kin, kin_end)
            if c >= 0:
                ok, _ = landing_step(t, y_start, y, dt, c, model, controls, work, stages,
                                     aux_scratch, r, kin)
        if not ok:
            hist_y[n + 1] = np.nan  # the step has no result (the solve left udot unset)
            return NOT_POSITIVE_DEFINITE, n + 1
        hist_y[n + 1] = y
        status = _after_step(y, model, t + dt, max_depth, r, kin, free_foot)
        if status >= 0:
            return status, n + 1
        in_ground = forces.update_anchors(kin, anchors, contact, f)
        if in_ground:
            candidate = -1
        elif candidate < 0:
            if kin[3] >= 0.0 and kin[7] >= 0.0:  # out and moving away
                candidate = n + 1
        if candidate >= 0 and n + 1 - candidate >= n_confirm:  # stayed out
            return TAKEOFF, candidate
        if coarse > 1:  # the hybrid's count of quiet steps (RK4 alone needs none)
            fy = f[1] + f[3]
            eventful = _anchors_changed(before, anchors) or (
                n > 0 and not _same_regime(hist_aux[n - 1], hist_aux[n]))
            # (no quiet count while a takeoff is pending: no coarse step is tried then, and
            # rows at quiet_needed mark an attempt for the histories and the prefix cache)
            if eventful or candidate >= 0 or not abs(fy - fy_last) <= force_change:
                quiet = 0.0
            else:
                quiet += 1.0
            fy_last = fy
        n += 1
    if candidate >= 0:  # out until the time limit
        if candidate == max_steps:  # (its row's scheme state, written at the loop's top)
            hist_ctl[candidate, 0], hist_ctl[candidate, 1] = quiet, fy_last
        return TAKEOFF, candidate
    return NO_TAKEOFF, max_steps


def _remember(memo: dict, key: bytes, compute, size: int = 16):
    if key not in memo:
        memo[key] = compute()
        while len(memo) > size:
            del memo[next(iter(memo))]
    return memo[key]


def copy_start(stored: StoredRun, n0: int, hist_y, hist_aux, hist_anchor, hist_ctl) -> None:
    """A stored run's first n0 steps into a run's histories (all of it when n0 = stored.n)."""
    hist_y[:n0 + 1] = stored.hist_y[:n0 + 1]
    hist_anchor[:n0 + 1] = stored.hist_anchor[:n0 + 1]
    if stored.hist_ctl is not None:
        hist_ctl[:n0 + 1] = stored.hist_ctl[:n0 + 1]
    k = n0 + 1 if n0 == stored.n else n0
    hist_aux[:k] = stored.hist_aux[:k]


class Simulator:
    """Simulate takeoffs of one athlete from one set of touchdown conditions.

    `reuse` (default): a run starts from the stored start of a recent run it shares
    (highjump.runtime.prefix_cache); the results are the same to the last bit either way.
    `integrator`: "rk4" (default) or "hybrid" (highjump.runtime.integrator.StepScheme).
    """

    def __init__(self, model: ModelArrays, touchdown: dict, step_s: float = DEFAULT_STEP_S,
                 max_time_s: float = DEFAULT_MAX_TIME_S,
                 max_depth_m: float = DEFAULT_MAX_DEPTH_M, athlete=None, reuse: bool = True,
                 integrator: str | StepScheme = "rk4"):
        lo, hi = STEP_RANGE_S
        if not (isinstance(step_s, int | float) and lo <= step_s <= hi):
            raise ValueError(f"integration step {step_s!r} s is outside {lo:g} to {hi:g} s "
                             f"(default {DEFAULT_STEP_S:g} s)")
        self.model = model
        self.athlete = athlete  # the Athlete the model was built from (for outputs)
        self.touchdown = touchdown
        self.step_s = step_s
        self.max_depth_m = max_depth_m
        self.scheme = integrator if isinstance(integrator, StepScheme) else step_scheme(
            integrator)
        self._scheme_arrays = self.scheme.arrays()
        n_steps = int(math.ceil(max_time_s / step_s))
        self.hist_y = np.zeros((n_steps + 1, N_STATE))
        self.hist_aux = np.zeros((n_steps + 1, N_AUX))
        self.hist_anchor = np.zeros((n_steps + 1, 2))
        self.hist_ctl = np.zeros((n_steps + 1, 2))  # the step scheme's state (_step_until_takeoff)
        self.work = Workspace()
        self.stages = Stages(N_STATE)
        # the start of the last runs, reused where new controls leave it unchanged (exact)
        self.cache = TrajectoryCache() if reuse else None
        self._levels: dict = {}  # feasible initial levels and touchdown states, remembered
        self._states: dict = {}

    def feasible_controls(self, controls: np.ndarray) -> np.ndarray:
        """The controls a run uses: initial levels an airborne leg can have (touchdown)."""
        return feasible_controls(self.model, self.touchdown, controls)

    def initial_state(self, controls: np.ndarray) -> np.ndarray:
        return initial_state(self.model, self.touchdown, controls)

    def start(self, controls: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(feasible controls, initial state). The first depends on the initial levels and
        the activations at t = 0 only (they differ where a ramp starts before touchdown, as
        in Opt 4's -5 ms perturbations), the second on the feasible controls' activations at
        t = 0: the last few of each are remembered (an annealer changes them in one trial of
        five)."""
        controls = np.array(controls, dtype=np.float64, copy=True)
        if self.cache is None:  # no reuse: every start computed (whole-takeoff benchmarks)
            feasible = self.feasible_controls(controls)
            return feasible, self.initial_state(feasible)
        m = self.model
        model = b"".join(np.ascontiguousarray(a).tobytes() for a in (
            m.gen, m.p, m.cc_damping, m.touchdown_torque_bounds, m.prescribed.at(0.0)))
        act0 = np.empty(10)
        activation_levels(0.0, controls, act0)
        key = controls[INITIAL_LEVELS].tobytes() + act0.tobytes() + model
        levels = _remember(self._levels, key, lambda: self.feasible_controls(controls)[
            INITIAL_LEVELS])
        controls[INITIAL_LEVELS] = levels
        activation_levels(0.0, controls, act0)
        y0 = _remember(self._states, act0.tobytes() + model,
                       lambda: self.initial_state(controls))
        return controls, y0.copy()

    def run(self, controls: np.ndarray, keep_histories: bool = True) -> TakeoffResult:
        controls, y0 = self.start(controls)
        model = self.model
        self.hist_y[0] = y0
        self.hist_anchor[0] = (np.nan, self._heel_x(y0))  # the heel touches down at t = 0
        self.hist_ctl[0] = (0.0, np.nan)  # no quiet step yet
        work = self.work.arrays()
        packed = model.packed()
        status, n = self._steps(controls, y0, packed, work)
        t_end = n * self.step_s
        if status != TAKEOFF:
            self.hist_aux[n] = np.nan  # no right-hand side at the failed state
            return TakeoffResult(ok=False, status=STATUS[status], contact_time_s=t_end,
                                 histories=self._histories(n) if keep_histories else {})
        row = np.empty(N_TAKEOFF_OUTPUTS)
        takeoff_outputs(n, self.step_s, self.hist_y, self.hist_anchor, packed, controls, work,
                        row)
        self.hist_aux[n] = work[-1]
        peaks = np.empty(2)
        contact_peaks(self.hist_aux, n, peaks)
        return takeoff_result(row, model.gravity,
                              self._histories(n) if keep_histories else {}, peaks)

    def _steps(self, controls, y0, packed, work):
        """Integrate from touchdown, or from the longest start a stored run shares."""
        sig = None
        n0, status = 0, None
        if self.cache is not None:
            sig = self.signature(packed)
            stored, n0 = self.cache.best_start(controls, y0, sig, self.step_s,
                                               self._scheme_arrays[0],
                                               confirmation_steps(self.step_s))
            if stored is not None:
                copy_start(stored, n0, self.hist_y, self.hist_aux, self.hist_anchor,
                           self.hist_ctl)
                if n0 == stored.n:
                    status = stored.status
        self.model.anchors[:] = self.hist_anchor[n0]
        if status is None:
            status, n = _integrate(self.hist_y[n0].copy(), packed, controls, self.step_s,
                                   self.max_depth_m, work, self.stages.arrays(), self.hist_y,
                                   self.hist_aux, self.hist_anchor, n0, *self._scheme_arrays,
                                   self.hist_ctl)
        else:
            n = n0
        if self.cache is not None:  # (row n of hist_aux is written by run(), never reused)
            self.cache.count(n0, n)
            self.cache.add(StoredRun(controls.copy(), y0.copy(), sig, status, n,
                                     self.hist_y[:n + 1].copy(), self.hist_aux[:n + 1].copy(),
                                     self.hist_anchor[:n + 1].copy(),
                                     self.hist_ctl[:n + 1].copy()))
        return status, n

    def signature(self, packed) -> np.ndarray:
        """What a stored run must share with a new one besides controls and start
        (prefix_cache.model_signature, and the step scheme)."""
        return np.concatenate([model_signature(packed, self.step_s, self.max_depth_m),
                               self._scheme_arrays[0]])

    def _heel_x(self, y):
        kin = np.zeros(8)
        eom.contact_kinematics(y[:NQ], y[NQ:2 * NQ], self.model.prescribed.at(0.0),
                               self.model.p, kin)
        return kin[4]

    def _histories(self, n: int) -> dict:
        t = np.arange(n + 1) * self.step_s
        out = {"time_s": t, "state": self.hist_y[: n + 1].copy(),
               "aux": self.hist_aux[: n + 1].copy(),
               "anchor": self.hist_anchor[: n + 1].copy()}
        if self.scheme.coarse > 1:  # rows inside a coarse step: interpolated (see the kernel)
            inside = np.isnan(self.hist_ctl[: n + 1, 0])
            out["interpolated"] = inside
            # rows where a coarse step was tried and undone (its right-hand sides spent)
            tried = self.hist_ctl[:n, 0] >= self.scheme.quiet_steps
            out["coarse_undone"] = np.append(tried & ~inside[1:], False)
        return out
