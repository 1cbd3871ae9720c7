"""Runs any ask/tell :class:`~highjump.optimise.interface.Optimiser` against an evaluator,
with the checkpoints, Ctrl-C handling and progress display that every optimiser shares."""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from .checkpoint import read_checkpoint, write_checkpoint
from .evaluators import Evaluator, Objective, as_evaluator
from .progress import ProgressBar
from .result import OptimisationInterrupted, OptimResult

if TYPE_CHECKING:  # the interface's `optimize` calls this driver
    from .interface import Optimiser


def run_optimiser(
    optimiser: Optimiser,
    objective: Objective | Evaluator,
    *,
    checkpoint: str | Path | None = None,
    checkpoint_every: float = 60.0,
    checkpoint_every_evaluations: int | None = None,
    resume: str | Path | None = None,
    progress: bool = True,
    callback: Callable[[object], bool | None] | None = None,
    tag: str = "",
    handle_sigint: bool = True,
    show_best: Callable[[float], str] | None = None,
) -> OptimResult:
    """Run ``optimiser`` on ``objective`` (a callable ``f(x) -> float``, evaluated serially,
    or an :class:`Evaluator`, whose ``workers`` each ``ask`` is told) until it stops.

    ``checkpoint`` (a path) is written atomically every ``checkpoint_every`` seconds and, if
    given, every ``checkpoint_every_evaluations`` evaluations, at the end, and on Ctrl-C or a
    ``callback`` returning True; then :class:`OptimisationInterrupted` is raised, holding the
    best result so far.  ``callback`` gets ``optimiser.status()`` after each ``tell``.
    ``resume`` continues a checkpoint (and keeps writing to it unless ``checkpoint`` is
    given), refusing one of another optimiser or problem; ``tag`` names the problem (e.g.
    the objective) to make that check stricter.  ``show_best`` writes the best value for the
    progress display in the caller's terms (the match: its score in %, the negated value).
    ``handle_sigint=False`` leaves Ctrl-C to Python (raised inside the evaluation).
    """
    ev = as_evaluator(objective)
    workers = int(getattr(ev, "workers", 1))
    fingerprint = {**optimiser.fingerprint(), "tag": tag}
    elapsed0 = 0.0
    if resume is not None:
        saved = read_checkpoint(resume, fingerprint, method=optimiser.name)
        optimiser.load_state(saved)
        elapsed0 = float(saved.get("elapsed", 0.0))
        checkpoint = resume if checkpoint is None else checkpoint
    t0 = time.monotonic()

    def elapsed() -> float:
        return elapsed0 + time.monotonic() - t0

    def save(**extra) -> None:
        if checkpoint is not None:
            write_checkpoint(checkpoint, fingerprint,
                             {**optimiser.state(), "elapsed": elapsed(), **extra},
                             method=optimiser.name)

    show = show_best or (lambda f: f"{f:.6g}")
    total = optimiser.max_evaluations
    bar = ProgressBar(total, min(optimiser.nfev, total), progress, optimiser.label)
    last_time, last_nfev = t0, optimiser.nfev
    try:
        with sigint_as_flag(handle_sigint) as stop:
            while not optimiser.stop():
                if stop.requested:
                    raise KeyboardInterrupt
                X = optimiser.ask(workers)
                optimiser.tell(X, ev.evaluate_batch(X))
                nfev = optimiser.nfev
                if progress:  # formatting costs a little in every batch
                    bar.update(min(nfev, total), best=show(optimiser.best_f),
                               **optimiser.progress_fields())
                if callback is not None and callback(optimiser.status()):
                    stop.requested = True
                due_n = checkpoint_every_evaluations is not None and \
                    nfev - last_nfev >= checkpoint_every_evaluations
                if checkpoint is not None and (due_n or
                                               time.monotonic() - last_time >= checkpoint_every):
                    save()
                    last_time, last_nfev = time.monotonic(), nfev
    except KeyboardInterrupt:
        save()  # the state as of the last tell: an interrupted batch is evaluated again
        where = (f"state saved to {checkpoint}; continue with resume={str(checkpoint)!r}"
                 if checkpoint is not None else "no checkpoint path was given")
        msg = f"{optimiser.label} interrupted after {optimiser.nfev} evaluations; {where}"
        res = dataclasses.replace(optimiser.result, termination="interrupted", message=msg,
                                  elapsed=elapsed())
        raise OptimisationInterrupted(msg, res, None if checkpoint is None
                                      else str(checkpoint)) from None
    finally:
        bar.close()
    res = dataclasses.replace(optimiser.result, elapsed=elapsed())
    save(termination=res.termination)  # marked finished, so a new run may overwrite it
    return res


class _StopFlag:
    requested = False


@contextlib.contextmanager
def sigint_as_flag(enabled: bool = True):
    """While active, the first Ctrl-C only sets ``flag.requested`` (the run stops after the
    current batch, consistently); a second Ctrl-C raises KeyboardInterrupt at once."""
    flag = _StopFlag()
    if not enabled or threading.current_thread() is not threading.main_thread():
        yield flag
        return

    def handler(signum, frame):
        if flag.requested:
            raise KeyboardInterrupt
        flag.requested = True
        print("\nCtrl-C: stopping after the current batch and saving a checkpoint "
              "(press Ctrl-C again to abort at once)", file=sys.stderr)

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)
