"""Annealing evaluations per second inside a study, with and without the reuse of stored
starts (highjump.runtime.prefix_cache), and how the annealer is best spread over the cores:
one run on one thread or process against its speculative pairs on two (the match, Opt 1, Opt 4).

The annealer runs as a study's restart does (T0 2 mm, the standard schedule, two Numba
threads) from the benchmark subject's controls, for a fixed number of evaluations; the runs
with and without reuse alternate, and the ratio is taken pair by pair (this machine's speed
drifts). Both runs of a pair end at the same point to the last bit, which is checked.
"""

from __future__ import annotations

import time

import numpy as np

EVALUATIONS = {1: 2000, 4: 400}
LAYOUT_EVALUATIONS = {1: 3000, 4: 600}  # layout(): one worker against two
MATCH_EVALUATIONS = 3000  # layout()'s match: the shipped main recording, the starting guess


def _run(subject, kind: int, evaluations: int, reuse: bool,
         threads: int = 2, integrator: str = "rk4") -> tuple[float, float, tuple]:
    """(evaluations per second, reused share of steps, (best objective, best point))."""
    from highjump.optimise import BUDGETS, optimiser_named, run_optimiser
    from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS
    from highjump.studies.objectives import study_evaluator

    model = subject.matched(reuse=reuse, integrator=integrator)
    evaluator = study_evaluator(model, kind, threads)
    evaluator.evaluate_batch(np.array([subject.controls] * threads))  # compiled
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


def _match_rate(workers: int, evaluations: int) -> tuple[float, tuple]:
    """(evaluations per second, (best objective, best point)) of the shipped recording's
    match annealing (the standard schedule, capped) on one process or a pool of `workers`."""
    from highjump.match.objective import LOWER, UPPER, MatchObjective
    from highjump.match.run import DEFAULT_RECORDING, T0, start_point
    from highjump.optimise import BUDGETS, PoolEvaluator, SerialEvaluator, anneal

    objective = MatchObjective(DEFAULT_RECORDING)
    x0 = start_point()
    objective(x0)  # compiled, built
    evaluator = PoolEvaluator(objective, workers) if workers > 1 else SerialEvaluator(objective)
    try:
        evaluator.evaluate_batch(np.array([x0] * workers))  # the workers built
        settings = BUDGETS["standard"].settings(len(x0), T0, maxevl=evaluations)
        start = time.perf_counter()
        result = anneal(evaluator, x0, LOWER, UPPER, settings, seed=0, progress=False)
        return result.nfev / (time.perf_counter() - start), (result.f, result.x.tolist())
    finally:
        close = getattr(evaluator, "close", None)
        if close:
            close()


def layout(subject, repeats: int) -> dict:
    """One annealing run on one thread (process) against the same run's speculative pairs on
    two, paired (alternating order); both must end at the same point."""
    cases = {"match": lambda n: _match_rate(n, MATCH_EVALUATIONS)}
    for kind, n in LAYOUT_EVALUATIONS.items():
        cases[f"opt{kind}"] = lambda threads, kind=kind, n=n: _run(
            subject, kind, n, reuse=True, threads=threads)[::2]  # (rate, end point)
    out = {}
    for name, run in cases.items():
        one, two, ratios = [], [], []
        for k in range(max(1, min(repeats, 3))):
            first, second = (1, 2) if k % 2 == 0 else (2, 1)
            res = {first: run(first), second: run(second)}
            if res[1][1] != res[2][1]:
                raise AssertionError(f"{name}: the annealer on 1 and 2 workers ended at "
                                     f"different points ({res[1][1]!r}, {res[2][1]!r})")
            one.append(res[1][0])
            two.append(res[2][0])
            ratios.append(res[2][0] / res[1][0])
        out[f"{name}_annealing_one_worker_per_s"] = float(np.median(one))
        out[f"{name}_annealing_two_workers_per_s"] = float(np.median(two))
        out[f"{name}_annealing_two_over_one"] = float(np.median(ratios))
    return out
