"""Several takeoffs at once on Numba threads, sharing one model's arrays.

Opt 4 scores each point by four perturbed simulations; the annealer's speculative batches
hold one point per core. Threads avoid the pickling and pipes of a process pool (measured in
`python -m bench.robust_parallel`). Every row runs the code of `Simulator.run` (`_integrate`,
`takeoff_outputs`) with its own work arrays, so the results are bit-identical to serial runs,
whatever the thread count; like `Simulator.run`, a row starts from the longest start it
shares with a recent run of this batch simulator (highjump.runtime.prefix_cache).
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from highjump.runtime.dynamics import N_AUX, N_STATE, new_work_arrays
from highjump.runtime.model import PackedModel
from highjump.runtime.prefix_cache import StoredRun, TrajectoryCache
from highjump.runtime.simulation import Simulator, _integrate, copy_start
from highjump.runtime.takeoff import (
    N_TAKEOFF_OUTPUTS,
    STATUS,
    TAKEOFF,
    TakeoffResult,
    confirmation_steps,
    contact_peaks,
    takeoff_outputs,
    takeoff_result,
)

# columns of the batch output: status, takeoff step, the two contact peaks, then the
# takeoff_outputs row
STATUS_COL, STEPS_COL, PEAKS_COL, OUTPUTS_COL = 0, 1, 2, 4
BLOCK = 64  # rows whose histories exist at once (about 0.8 MB each)


@njit(parallel=True, cache=True)
def _takeoff_batch(controls, model, dt, max_depth, n0, preset, hist_y, hist_aux, hist_anchor,
                   scheme, coef, hist_ctl, out):
    """One takeoff per row of `controls`, from step n0[i] of its histories (state and anchors
    there filled in); preset[i] >= 0: the row is a stored run, its status preset[i] at n0[i]."""
    for i in prange(controls.shape[0]):
        x = controls[i]
        work = new_work_arrays()
        stages = (np.zeros(N_STATE), np.zeros(N_STATE), np.zeros(N_STATE), np.zeros(N_STATE),
                  np.zeros(N_STATE))
        anchors = hist_anchor[i, n0[i]].copy()
        m = PackedModel(model.p, model.gen, model.cc_damping, model.contact, model.wobble,
                        model.pp_breaks, model.pp_coefs, model.pp_n, anchors,
                        model.effect_switches, model.effect_params)
        if preset[i] >= 0:
            status, n = preset[i], n0[i]
        else:
            status, n = _integrate(hist_y[i, n0[i]].copy(), m, x, dt, max_depth, work, stages,
                                   hist_y[i], hist_aux[i], hist_anchor[i], n0[i], scheme,
                                   coef, hist_ctl[i])
        out[i, :] = np.nan
        out[i, STATUS_COL] = status
        out[i, STEPS_COL] = n
        if status == TAKEOFF:
            takeoff_outputs(n, dt, hist_y[i], hist_anchor[i], m, x, work,
                            out[i, OUTPUTS_COL:])
            hist_aux[i, n] = work[-1]
            contact_peaks(hist_aux[i], n, out[i, PEAKS_COL:OUTPUTS_COL])
        else:
            hist_aux[i, n] = np.nan


class BatchSimulator:
    """`run_many(X)`: the takeoffs of the rows of X on `threads` Numba threads.

    Gives the same `TakeoffResult`s (without histories) as `simulator.run` row by row.
    `reuse`: start each row from a recent run's stored start (exact; on by default).
    """

    def __init__(self, simulator: Simulator, threads: int | None = None, reuse: bool = True):
        self.simulator = simulator
        self.threads = threads
        self.cache = TrajectoryCache() if reuse else None

    def run_many(self, X: np.ndarray) -> list[TakeoffResult]:
        X = np.atleast_2d(X)
        out = []
        for i in range(0, len(X), BLOCK):  # histories for a block at a time
            out += self._run_block(X[i:i + BLOCK])
        return out

    def _run_block(self, X: np.ndarray) -> list[TakeoffResult]:
        sim = self.simulator
        starts = [sim.start(x) for x in X]
        X = np.array([x for x, _ in starts])
        Y0 = np.array([y for _, y in starts])
        heel_x = sim._heel_x(Y0[0])  # q and u at touchdown do not depend on the controls
        m, n_steps = len(X), sim.hist_y.shape[0] - 1
        hist_y = np.empty((m, n_steps + 1, N_STATE))
        hist_aux = np.empty((m, n_steps + 1, N_AUX))
        hist_anchor = np.empty((m, n_steps + 1, 2))
        hist_ctl = np.empty((m, n_steps + 1, 2))
        hist_y[:, 0] = Y0
        hist_anchor[:, 0] = (np.nan, heel_x)
        hist_ctl[:, 0] = (0.0, np.nan)
        n0 = np.zeros(m, dtype=np.int64)
        preset = np.full(m, -1, dtype=np.int64)
        packed = sim.model.packed()
        sig = None
        if self.cache is not None:
            sig = sim.signature(packed)
            for i in range(m):
                stored, n0[i] = self.cache.best_start(X[i], Y0[i], sig, sim.step_s,
                                                      sim._scheme_arrays[0],
                                                      confirmation_steps(sim.step_s))
                if stored is not None:
                    copy_start(stored, n0[i], hist_y[i], hist_aux[i], hist_anchor[i],
                               hist_ctl[i])
                    if n0[i] == stored.n:
                        preset[i] = stored.status
        out = np.empty((m, OUTPUTS_COL + N_TAKEOFF_OUTPUTS))
        previous = numba.get_num_threads()
        if self.threads is not None:
            numba.set_num_threads(min(self.threads, numba.config.NUMBA_NUM_THREADS))
        try:
            _takeoff_batch(X, packed, sim.step_s, sim.max_depth_m, n0, preset, hist_y,
                           hist_aux, hist_anchor, *sim._scheme_arrays, hist_ctl, out)
        finally:
            numba.set_num_threads(previous)
        if self.cache is not None:
            for i in range(max(0, m - self.cache.capacity), m):  # the rest would be evicted
                n = int(out[i, STEPS_COL])
                self.cache.add(StoredRun(X[i], Y0[i], sig, int(out[i, STATUS_COL]), n,
                                         hist_y[i, :n + 1].copy(), hist_aux[i, :n + 1].copy(),
                                         hist_anchor[i, :n + 1].copy(),
                                         hist_ctl[i, :n + 1].copy()))
            for i in range(m):
                self.cache.count(int(n0[i]), int(out[i, STEPS_COL]))
        return [self._result(row, sim.step_s, sim.model.gravity) for row in out]

    @staticmethod
    def _result(row: np.ndarray, dt: float, g: float) -> TakeoffResult:
        status, n = int(row[STATUS_COL]), int(row[STEPS_COL])
        if status != TAKEOFF:
            return TakeoffResult(ok=False, status=STATUS[status], contact_time_s=n * dt)
        return takeoff_result(row[OUTPUTS_COL:], g,
                              peaks=tuple(row[PEAKS_COL:OUTPUTS_COL]))
