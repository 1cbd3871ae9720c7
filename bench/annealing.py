"""Annealing evaluations per second inside a study, with and without the reuse of stored
starts (highjump.runtime.prefix_cache).

The annealer runs as a study's restart does (T0 2 mm, the standard schedule, two Numba
threads) from the benchmark subject's controls, for a fixed number of evaluations; the runs
with and without reuse alternate, and the ratio is taken pair by pair (this machine's speed
drifts). Both runs of a pair end at the same point to the last bit, which is checked.
"""

from __future__ import annotations

import time

import numpy as np

EVALUATIONS = {1: 2000, 4: 400}


def _run(subject, kind: int, evaluations: int, reuse: bool) -> tuple[float, float, tuple]:
    """(evaluations per second, reused share of steps, (best objective, best point))."""
    from highjump.optimise import BUDGETS, optimiser_named, run_optimiser
    from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS
    from highjump.studies.objectives import study_evaluator

    model = subject.matched(reuse=reuse)
    evaluator = study_evaluator(model, kind, 2)
    evaluator.evaluate_batch(np.array([subject.controls, subject.controls]))  # compiled
    annealer = optimiser_named("anneal")
    opt = annealer.cls.for_budget(subject.controls, LOWER_BOUNDS, UPPER_BOUNDS,
                                  BUDGETS["standard"], seed=7, objective_scale=0.002,
                                  maxevl=evaluations)
    start = time.perf_counter()
    result = run_optimiser(opt, evaluator, progress=False)
    rate = result.nfev / (time.perf_counter() - start)
    cache = model._batch.cache if model._batch is not None else None
    return rate, (cache.reused_share if cache is not None else 0.0), (result.f,
                                                                      result.x.tolist())


def measure(subject, repeats: int) -> dict:
    out = {}
    for kind, n in EVALUATIONS.items():
        off, on, ratios, shares = [], [], [], []
        for _ in range(max(1, min(repeats, 3))):
            rate_off, _, f_off = _run(subject, kind, n, reuse=False)
            rate_on, share, f_on = _run(subject, kind, n, reuse=True)
            if f_on != f_off:
                raise AssertionError(f"Opt {kind}: reuse changed the annealer's result "
                                     f"({f_on[0]!r} against {f_off[0]!r})")
            off.append(rate_off)
            on.append(rate_on)
            ratios.append(rate_on / rate_off)
            shares.append(share)
        key = f"opt{kind}_annealing"
        out[f"{key}_evaluations"] = n
        out[f"{key}_evaluations_per_s_no_reuse"] = float(np.median(off))
        out[f"{key}_evaluations_per_s"] = float(np.median(on))
        out[f"{key}_reuse_speedup"] = float(np.median(ratios))
        out[f"{key}_reused_share_of_steps"] = float(np.median(shares))
    return out
