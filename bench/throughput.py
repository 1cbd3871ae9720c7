"""Whole takeoffs per second: one core, both cores, and how the rate grows.

- serial: `Simulator.run` in a loop (one core);
- threads: `BatchSimulator.run_many` (highjump.runtime.batch) on 1 and 2 Numba threads, for
  batches of 1 to 256 takeoffs (small batches pay the thread start-up);
- step: takeoffs per second and the peak height's difference from a 0.05 ms run at each
  step, on the subject and on perturbed controls (the error the speed buys);
- robust objective: Opt 4's score (four perturbed takeoffs a point) per second on the study's
  evaluator, and Opt 1's the same way (the annealer's inner loop).

Controls are the subject's plus small random perturbations (seeded), clipped to the bounds,
so each takeoff differs as in an optimisation.
"""

from __future__ import annotations

import numpy as np

from bench import annealing
from bench.timing import median_time
from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS
from highjump.runtime.batch import BatchSimulator

BATCH_SIZES = (1, 2, 4, 16, 64, 256)
STEPS_S = (2e-4, 4e-4, 5e-4, 6e-4, 7e-4)
FINE_STEP_S = 5e-5


def perturbed_controls(controls, n: int, scale=0.01, seed=0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(controls + rng.normal(0.0, scale, (n, controls.size)), LOWER_BOUNDS,
                   UPPER_BOUNDS)


def serial_rate(sim, X, repeats) -> float:
    for x in X[:2]:
        sim.run(x, keep_histories=False)
    return len(X) / median_time(lambda: [sim.run(x, keep_histories=False) for x in X], repeats)


def batch_rate(sim, X, threads, repeats) -> float:
    batch = BatchSimulator(sim, threads=threads, reuse=False)
    batch.run_many(X[:2])
    return len(X) / median_time(lambda: batch.run_many(X), repeats)


def measure(subject, repeats: int) -> dict:
    sim = subject.simulator()
    X = perturbed_controls(subject.controls, 64)
    fig = {"serial_takeoffs_per_s": serial_rate(sim, X[:32], repeats)}
    for threads in (1, 2):
        fig[f"batch_{threads}_threads_takeoffs_per_s"] = batch_rate(sim, X, threads, repeats)
    fig["parallel_efficiency_2_threads"] = (fig["batch_2_threads_takeoffs_per_s"]
                                            / (2 * fig["batch_1_threads_takeoffs_per_s"]))
    big = perturbed_controls(subject.controls, max(BATCH_SIZES), seed=1)
    fig["by_batch_size"] = [
        {"batch_size": n, "takeoffs_per_s_2_threads": batch_rate(sim, big[:n], 2,
                                                                 repeats if n > 4 else
                                                                 5 * repeats)}
        for n in BATCH_SIZES]
    fig["by_step"] = by_step(subject, X[:8], repeats)
    fig.update(objective_rates(subject, repeats))
    fig.update(annealing.measure(subject, repeats))
    fig.update(annealing.layout(subject, repeats))
    return fig


def by_step(subject, X, repeats) -> list[dict]:
    """Rate on both threads and the worst peak-height difference from the fine step."""
    fine = subject.simulator(FINE_STEP_S)
    reference = [fine.run(x, keep_histories=False).peak_height_m for x in X]
    rows = []
    for step in STEPS_S:
        sim = subject.simulator(step)
        heights = [sim.run(x, keep_histories=False).peak_height_m for x in X]
        err = np.abs(np.array(heights) - np.array(reference)) * 1e3
        rows.append({"step_ms": step * 1e3, "max_peak_height_error_mm": float(np.nanmax(err)),
                     "median_peak_height_error_mm": float(np.nanmedian(err)),
                     "takeoffs_per_s_2_threads": batch_rate(
                         sim, perturbed_controls(subject.controls, 64, seed=2), 2, repeats)})
    return rows


def objective_rates(subject, repeats) -> dict:
    """Points scored per second by the studies' evaluators on 1 and 2 threads, and the
    parallel efficiency (the annealer's batches of two points; Opt 4's four takeoffs)."""
    from highjump.studies.objectives import study_evaluator

    model = subject.matched()
    out = {}
    for kind, key in ((1, "opt1_objective_points_per_s"), (4, "opt4_robust_points_per_s")):
        X = perturbed_controls(subject.controls, 16 if kind == 4 else 64, seed=3)
        for threads in (1, 2):
            ev = study_evaluator(model, kind, threads)
            try:
                ev.evaluate_batch(X[:2])
                if kind == 4:  # one point at a time, its four takeoffs side by side
                    rate = len(X) / median_time(
                        lambda ev=ev, X=X: [ev.evaluate_batch(x[None]) for x in X], repeats)
                else:  # the annealer's speculative batch: two points at a time
                    rate = len(X) / median_time(
                        lambda ev=ev, X=X: [ev.evaluate_batch(X[i:i + 2])
                                            for i in range(0, len(X), 2)], repeats)
            finally:
                ev.close()
            out[key if threads == 2 else key.replace("_per_s", "_per_s_1_thread")] = rate
        out[key.replace("_per_s", "_parallel_efficiency")] = (
            out[key] / (2 * out[key.replace("_per_s", "_per_s_1_thread")]))
    out["opt4_takeoffs_per_s"] = 4 * out["opt4_robust_points_per_s"]
    return out
