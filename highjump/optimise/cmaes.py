"""CMA-ES (Hansen's ``cma`` package) behind the same objective/evaluator interface.

The search runs in normalised coordinates ``z = (x - lower) / (upper - lower)`` in ``[0, 1]``
(so ``sigma0`` is a fraction of each parameter's range) with cma's ``BoundTransform``; each
generation is evaluated as one batch through the :class:`Evaluator`.  The normal deviates come
from a ``numpy`` Generator seeded with ``seed``, so runs are reproducible.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .evaluators import Evaluator, Objective, as_evaluator
from .progress import ProgressBar
from .result import OptimisationInterrupted, OptimResult


def cmaes(
    objective: Objective | Evaluator,
    x0,
    lower,
    upper,
    *,
    sigma0: float = 0.2,
    seed: int = 0,
    maxevl: int = 10_000,
    popsize: int | None = None,
    tolfun: float = 1e-11,
    tolx: float = 1e-11,
    progress: bool = True,
    options: dict | None = None,
) -> OptimResult:
    """Maximise ``objective`` in the box ``[lower, upper]`` starting from ``x0``."""
    import cma  # optional dependency, imported only when used

    ev = as_evaluator(objective)
    lb, ub = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    x0 = np.asarray(x0, dtype=float)
    if not (x0.shape == lb.shape == ub.shape and x0.ndim == 1 and np.all(lb < ub)):
        raise ValueError("x0, lower and upper must be 1-D of one length, with lower < upper")
    width = ub - lb
    rng = np.random.default_rng(seed)
    opts = {
        "bounds": [0.0, 1.0], "seed": math.nan, "maxfevals": maxevl, "tolfun": tolfun,
        "tolx": tolx, "verbose": -9, "verb_log": 0, "verb_disp": 0,
        "randn": lambda *shape: rng.standard_normal(shape),
    }
    if popsize is not None:
        opts["popsize"] = popsize
    opts.update(options or {})
    es = cma.CMAEvolutionStrategy(((x0 - lb) / width).tolist(), sigma0, opts)

    best_x, best_f, nfev, history = x0.copy(), -math.inf, 0, []
    bar = ProgressBar(maxevl, 0, progress, "cma-es")
    t0 = time.monotonic()

    def result(reason: str, message: str) -> OptimResult:
        return OptimResult(
            method="cmaes", x=best_x.copy(), f=best_f, nfev=nfev, n_wasted=0,
            vm=np.asarray(es.stds, dtype=float) * width, history=history,
            termination=reason, message=message, elapsed=time.monotonic() - t0,
            extra={"popsize": es.popsize, "sigma": float(es.sigma), "seed": seed},
        )

    try:
        while not es.stop():
            Z = np.clip(np.asarray(es.ask(), dtype=float), 0.0, 1.0)
            X = np.clip(lb + Z * width, lb, ub)
            f = ev.evaluate_batch(X)
            nfev += len(X)
            i = int(np.argmax(f))
            if f[i] > best_f:
                best_x, best_f = X[i].copy(), float(f[i])
            loss = -f
            finite = np.isfinite(loss)
            worst = loss[finite].max() if finite.any() else 0.0
            loss[~finite] = worst + 1e6 * (1.0 + abs(worst))  # infeasible: worse than all
            es.tell(list(Z), loss.tolist())
            history.append({"generation": es.countiter, "nfev": nfev,
                            "sigma": float(es.sigma), "f_generation": float(f[i]),
                            "f_best": best_f})
            bar.update(min(nfev, maxevl), sigma=f"{es.sigma:.3g}", best=f"{best_f:.6g}")
    except KeyboardInterrupt:
        msg = f"CMA-ES interrupted after {nfev} evaluations (no checkpoint for CMA-ES)"
        raise OptimisationInterrupted(msg, result("interrupted", msg), None) from None
    finally:
        bar.close()
    stop = dict(es.stop())
    if "maxfevals" in stop:
        return result("maxevl", f"stopped at MAXEVL={maxevl} evaluations")
    return result("converged", "cma termination: " + ", ".join(f"{k}={v}" for k, v in stop.items()))
