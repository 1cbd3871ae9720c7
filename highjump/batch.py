"""Several takeoffs at once on Numba threads, sharing one model's arrays.

Opt 4 scores each point by four perturbed simulations; the annealer's speculative batches
hold one point per core. Threads avoid the pickling and pipes of a process pool (measured in
`python -m bench.robust_parallel`). Every row runs the same code as `Simulator.run` with its
own work arrays, so the results are bit-identical to serial runs, whatever the thread count.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from highjump import prescribed
from highjump.activation import activation_levels
from highjump.dynamics import JOINT_Q, N_AUX, N_GEN, N_STATE, NQ, new_work_arrays, rhs
from highjump.generated import full as eom
from highjump.simulation import (
    AIRBORNE_CONFIRM_S,
    HEEL_STRIKE_WINDOW_S,
    STATUS,
    TAKEOFF,
    Simulator,
    TakeoffResult,
    _integrate,
    takeoff_result,
)
from highjump.torque_generators import initial_cc_angles

_BODY = len(eom.BODY_OUTPUTS)
_KNEE = eom.COORDINATES.index("theta_knee")
_ANKLE = eom.COORDINATES.index("theta_ankle")
# columns of the batch output
STATUS_COL, STEPS_COL, BODY_COL = 0, 1, 2
KNEE_COL = BODY_COL + _BODY  # angle, angular velocity, angular acceleration
ANKLE_COL = KNEE_COL + 3
N_COLS = ANKLE_COL + 3


@njit(parallel=True, cache=True)
def _takeoff_batch(qu0, controls, model, heel_x, dt, max_depth, n_steps, airborne_steps,
                   heel_window_s, out):
    """One takeoff per row of `controls`; row i of `out` gets its status and takeoff values."""
    for i in prange(controls.shape[0]):
        x = controls[i]
        work = new_work_arrays()
        stages = (np.zeros(N_STATE), np.zeros(N_STATE), np.zeros(N_STATE), np.zeros(N_STATE),
                  np.zeros(N_STATE))
        hist_y = np.zeros((n_steps + 1, N_STATE))
        hist_aux = np.zeros((n_steps + 1, N_AUX))
        anchors = np.array([np.nan, heel_x])  # the heel touches down at t = 0
        m = (model[0], model[1], model[2], model[3], model[4], model[5], model[6], model[7],
             anchors, model[9], model[10], model[11])
        y = np.zeros(N_STATE)
        y[:2 * NQ] = qu0
        act = np.zeros(N_GEN)
        activation_levels(0.0, x, act)
        theta = np.zeros(5)
        omega = np.zeros(5)
        for j in range(5):
            theta[j] = qu0[JOINT_Q[j]]
            omega[j] = qu0[NQ + JOINT_Q[j]]
        cc = np.zeros(N_GEN)
        initial_cc_angles(act, theta, omega, model[1], model[2], cc)
        y[2 * NQ:2 * NQ + N_GEN] = cc
        y[2 * NQ + N_GEN:] = act
        status, n = _integrate(y, m, x, dt, max_depth, work, stages, hist_y, hist_aux,
                               airborne_steps, heel_window_s)
        out[i, :] = np.nan
        out[i, STATUS_COL] = status
        out[i, STEPS_COL] = n
        if status != TAKEOFF:
            continue
        yt = hist_y[n].copy()
        t_end = n * dt
        dy = np.zeros(N_STATE)
        rhs(t_end, yt, dy, m, x, work)
        r = work[2]
        prescribed.evaluate_all(model[5], model[6], model[7], t_end, r)
        body = np.zeros(_BODY)
        eom.body_outputs(yt[:NQ], yt[NQ:2 * NQ], r, model[0], body)
        for k in range(_BODY):
            out[i, BODY_COL + k] = body[k]
        out[i, KNEE_COL] = yt[_KNEE]
        out[i, KNEE_COL + 1] = yt[NQ + _KNEE]
        out[i, KNEE_COL + 2] = dy[NQ + _KNEE]
        out[i, ANKLE_COL] = yt[_ANKLE]
        out[i, ANKLE_COL + 1] = yt[NQ + _ANKLE]
        out[i, ANKLE_COL + 2] = dy[NQ + _ANKLE]


class BatchSimulator:
    """`run_many(X)`: the takeoffs of the rows of X on `threads` Numba threads.

    Gives the same `TakeoffResult`s (without histories) as `simulator.run` row by row.
    """

    def __init__(self, simulator: Simulator, threads: int | None = None):
        self.simulator = simulator
        self.threads = threads

    def run_many(self, X: np.ndarray) -> list[TakeoffResult]:
        sim = self.simulator
        X = np.ascontiguousarray(np.atleast_2d(X), dtype=np.float64)
        y0 = sim.initial_state(X[0])  # q and u do not depend on the controls
        heel_x = sim._heel_x(y0)
        out = np.empty((len(X), N_COLS))
        n_steps = sim.hist_y.shape[0] - 1
        airborne = int(round(AIRBORNE_CONFIRM_S / sim.step_s))
        previous = numba.get_num_threads()
        if self.threads is not None:
            numba.set_num_threads(min(self.threads, numba.config.NUMBA_NUM_THREADS))
        try:
            _takeoff_batch(y0[:2 * NQ].copy(), X, sim.model.packed(), heel_x, sim.step_s,
                           sim.max_depth_m, n_steps, airborne, HEEL_STRIKE_WINDOW_S, out)
        finally:
            numba.set_num_threads(previous)
        return [self._result(row, sim.step_s, sim.model.gravity) for row in out]

    @staticmethod
    def _result(row: np.ndarray, dt: float, g: float) -> TakeoffResult:
        status, n = int(row[STATUS_COL]), int(row[STEPS_COL])
        if status != TAKEOFF:
            return TakeoffResult(ok=False, status=STATUS[status], contact_time_s=n * dt)
        knee = tuple(row[KNEE_COL:KNEE_COL + 3])
        ankle = tuple(row[ANKLE_COL:ANKLE_COL + 3])
        return takeoff_result(n * dt, row[BODY_COL:KNEE_COL], knee, ankle, g)
