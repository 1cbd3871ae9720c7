"""`python -m bench.robust_parallel`: Opt 4's four perturbed simulations, side by side.

Measures one robust-score evaluation (four simulations) three ways in one run: serially in
one process, on the two-process pool the studies use, and in Numba threads (prange) sharing
the model arrays. Medians of repeats; peak heights must agree to the last bit.
"""

from __future__ import annotations

import argparse

import numpy as np
from numba import njit, prange

from bench.timing import median_time
from highjump.activation import activation_levels
from highjump.dynamics import JOINT_Q, N_AUX, N_GEN, N_STATE, NQ
from highjump.generated import full as eom
from highjump.prescribed import evaluate_all
from highjump.simulation import AIRBORNE_CONFIRM_S, HEEL_STRIKE_WINDOW_S, TAKEOFF, _integrate
from highjump.torque_generators import initial_cc_angles

_COM_Y, _COM_VY = eom.BODY_OUTPUTS.index("com_y"), eom.BODY_OUTPUTS.index("com_vy")


@njit(parallel=True)
def peak_heights(qu0, controls, model, heel_x, dt, max_depth, n_steps, airborne, window, g,
                 out):
    """Peak height of each row of `controls` (NaN when the simulation fails)."""
    for i in prange(controls.shape[0]):
        work = (np.zeros((NQ, NQ)), np.zeros(NQ), np.zeros(6), np.zeros(len(eom.INPUTS)),
                np.zeros(8), np.zeros(N_GEN), np.zeros(N_GEN), np.zeros(5), np.zeros(N_AUX))
        stages = (np.zeros(N_STATE), np.zeros(N_STATE), np.zeros(N_STATE), np.zeros(N_STATE),
                  np.zeros(N_STATE))
        hist_y = np.zeros((n_steps + 1, N_STATE))
        hist_aux = np.zeros((n_steps + 1, N_AUX))
        anchors = np.array([np.nan, heel_x])
        m = (model[0], model[1], model[2], model[3], model[4], model[5], model[6], model[7],
             anchors, model[9], model[10], model[11])
        y = np.zeros(N_STATE)
        y[:2 * NQ] = qu0
        act = np.zeros(N_GEN)
        activation_levels(0.0, controls[i], act)
        theta = np.zeros(5)
        omega = np.zeros(5)
        for j in range(5):
            theta[j] = qu0[JOINT_Q[j]]
            omega[j] = qu0[NQ + JOINT_Q[j]]
        cc = np.zeros(N_GEN)
        initial_cc_angles(act, theta, omega, model[1], model[2], cc)
        y[2 * NQ:2 * NQ + N_GEN] = cc
        y[2 * NQ + N_GEN:] = act
        status, n = _integrate(y, m, controls[i], dt, max_depth, work, stages, hist_y,
                               hist_aux, airborne, window)
        if status != TAKEOFF:
            out[i] = np.nan
            continue
        body = np.zeros(len(eom.BODY_OUTPUTS))
        r = work[2]
        evaluate_all(model[5], model[6], model[7], n * dt, r)
        eom.body_outputs(hist_y[n, :NQ], hist_y[n, NQ:2 * NQ], r, model[0], body)
        vy = max(body[_COM_VY], 0.0)
        out[i] = body[_COM_Y] + vy * vy / (2.0 * g)


def main(argv=None) -> None:
    from highjump.optimise import PoolEvaluator
    from highjump.studies.objectives import MatchedModel, StudyScore, perturbed

    parser = argparse.ArgumentParser(prog="python -m bench.robust_parallel", description=__doc__)
    parser.add_argument("--match", default="results/match/summary.json")
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args(argv)
    model = MatchedModel(args.match)
    sim = model.simulator
    X = np.array(perturbed(model.match_parameters))
    y0 = sim.initial_state(X[0])
    qu0 = y0[:2 * NQ].copy()
    heel = np.zeros(8)
    eom.contact_kinematics(y0[:NQ], y0[NQ:2 * NQ], sim.model.prescribed.at(0.0), sim.model.p,
                           heel)
    n_steps = sim.hist_y.shape[0] - 1
    airborne = int(round(AIRBORNE_CONFIRM_S / sim.step_s))
    out = np.zeros(len(X))

    def threads():
        peak_heights(qu0, X, sim.model.packed(), heel[4], sim.step_s, sim.max_depth_m, n_steps,
                     airborne, HEEL_STRIKE_WINDOW_S, sim.model.gravity, out)

    def serial():
        return [sim.run(x, keep_histories=False).peak_height_m for x in X]

    threads()
    reference = serial()
    assert np.array_equal(out, reference), (out, reference)
    t_serial = median_time(serial, args.repeats)
    t_threads = median_time(threads, args.repeats)
    with PoolEvaluator(StudyScore(model, 1), workers=2) as pool:
        pool.evaluate_batch(X)
        t_pool = median_time(lambda: pool.evaluate_batch(X), args.repeats)
    print(f"four simulations: serial {t_serial * 1e3:.2f} ms, two-process pool "
          f"{t_pool * 1e3:.2f} ms (x{t_serial / t_pool:.2f}), Numba prange "
          f"{t_threads * 1e3:.2f} ms (x{t_serial / t_threads:.2f}); peak heights identical")


if __name__ == "__main__":
    main()
