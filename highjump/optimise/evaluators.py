"""Batch evaluation of an objective: in-process or on a pool of worker processes.

An objective is any callable ``f(x: ndarray (n,)) -> float``.  For :class:`PoolEvaluator`
it must be picklable (a module-level function, a ``functools.partial`` of one, or an
instance of a module-level class); it is sent to each worker once, when the worker starts.
NaN values are returned as ``-inf`` (the optimisers maximise, so NaN is never accepted).
"""

from __future__ import annotations

import multiprocessing
import pickle
import signal
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

Objective = Callable[[np.ndarray], float]


class Evaluator:
    """Interface: ``evaluate_batch(X (m, n)) -> (m,)``; ``workers`` is the useful batch size."""

    workers: int = 1

    def evaluate_batch(self, X: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:
        """Release resources (worker processes); the evaluator is unusable afterwards."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _clean(values, m: int) -> np.ndarray:
    out = np.asarray(values, dtype=float).reshape(-1)
    if out.shape != (m,):
        raise ValueError(f"evaluator returned {out.shape[0]} values for {m} points")
    return np.where(np.isnan(out), -np.inf, out)


class SerialEvaluator(Evaluator):
    """Evaluates the points one after another in this process."""

    def __init__(self, f: Objective):
        self.f = f
        self.workers = 1

    def evaluate_batch(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return _clean([float(self.f(row.copy())) for row in X], len(X))


class ThreadedEvaluator(Evaluator):
    """Evaluates a batch on one Python thread per objective, row j by objectives[j % k].

    For objectives whose work releases the GIL (a simulator's Numba kernel is `nogil`), each
    with its own state (a simulator's work arrays): k copies of one objective, so the values
    are those of a serial run. Unlike PoolEvaluator nothing is pickled or sent: a copy keeps
    its own stored starts (prefix reuse) between batches.
    """

    def __init__(self, objectives: Sequence[Objective]):
        if not objectives:
            raise ValueError("ThreadedEvaluator needs at least one objective")
        self.objectives = list(objectives)
        self.workers = len(self.objectives)
        self._pool = ThreadPoolExecutor(max_workers=self.workers,
                                        thread_name_prefix="highjump-eval")

    def evaluate_batch(self, X: np.ndarray) -> np.ndarray:
        if self._pool is None:
            raise RuntimeError("ThreadedEvaluator is closed")
        X = np.atleast_2d(np.asarray(X, dtype=float))
        k = self.workers

        def rows(i):
            return [float(self.objectives[i](X[j].copy())) for j in range(i, len(X), k)]

        per_thread = list(self._pool.map(rows, range(min(k, len(X)))))
        values = np.empty(len(X))
        for i, vals in enumerate(per_thread):
            values[i::k] = vals
        return _clean(values, len(X))

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


def _worker_main(conn, f: Objective) -> None:
    """Worker loop: receive a block of points, send back ("ok", values) or ("error", text)."""
    # Ctrl-C is handled by the parent (it finishes or drops the batch and saves a checkpoint).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            X = conn.recv()
        except EOFError:
            return
        if X is None:
            return
        try:
            conn.send(("ok", [float(f(row.copy())) for row in X]))
        except Exception:
            conn.send(("error", traceback.format_exc()))


class PoolEvaluator(Evaluator):
    """Evaluates a batch on ``workers`` processes, started once and reused for every batch.

    Each worker has its own pipe and receives one contiguous block of the batch (for the
    annealer's batches of ``workers`` points: one point each), which keeps the round trip
    well below a millisecond.  The objective is pickled once, when the workers start.
    ``mp_context`` is a :mod:`multiprocessing` start method (``"spawn"`` by default: safe with
    threads and compiled extensions; ``"fork"`` starts faster on Linux).
    """

    def __init__(self, f: Objective, workers: int = 2, mp_context: str = "spawn"):
        if workers < 1:
            raise ValueError("workers must be >= 1")
        try:
            pickle.dumps(f)
        except Exception as exc:
            raise TypeError(
                f"the objective must be picklable to run on worker processes: {exc}"
            ) from exc
        ctx = multiprocessing.get_context(mp_context)
        self.workers = workers
        self._conns, self._procs, self._pending = [], [], set()
        for i in range(workers):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker_main, args=(child, f), daemon=True,
                               name=f"highjump-eval-{i}")
            proc.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(proc)

    def _receive(self, i: int):
        try:
            reply = self._conns[i].recv()
        except EOFError:
            raise RuntimeError(f"evaluation worker {i} died") from None
        self._pending.discard(i)
        return reply

    def evaluate_batch(self, X: np.ndarray) -> np.ndarray:
        if not self._procs:
            raise RuntimeError("PoolEvaluator is closed")
        for i in list(self._pending):  # replies left over from an interrupted batch
            self._receive(i)
        X = np.atleast_2d(np.asarray(X, dtype=float))
        blocks = [b for b in np.array_split(X, min(self.workers, len(X))) if len(b)]
        for i, block in enumerate(blocks):
            self._conns[i].send(block)
            self._pending.add(i)
        values, errors = [], []
        for i in range(len(blocks)):
            status, payload = self._receive(i)
            if status == "ok":
                values.extend(payload)
            else:
                errors.append(payload)
        if errors:
            raise RuntimeError("the objective failed in a worker process:\n" + errors[0])
        return _clean(values, len(X))

    def close(self) -> None:
        for conn in self._conns:
            try:
                conn.send(None)
            except (OSError, ValueError):
                pass
        for proc in self._procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()
                proc.join()
        for conn in self._conns:
            conn.close()
        self._conns, self._procs, self._pending = [], [], set()


def as_evaluator(objective: Objective | Evaluator) -> Evaluator:
    """An :class:`Evaluator` for a callable (serial) or the evaluator itself."""
    if isinstance(objective, Evaluator):
        return objective
    if hasattr(objective, "evaluate_batch"):
        return objective  # duck-typed evaluator
    if callable(objective):
        return SerialEvaluator(objective)
    raise TypeError("objective must be a callable or an Evaluator")
