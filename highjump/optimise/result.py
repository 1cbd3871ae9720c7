"""The result type shared by the annealer and CMA-ES, and the interruption exception."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class OptimResult:
    """Outcome of one optimisation run (maximisation).

    ``nfev`` counts evaluations that the serial algorithm would have made (the initial point
    included); ``n_wasted`` counts extra evaluations discarded by speculative batching, so the
    objective was called ``nfev + n_wasted`` times.  ``vm`` is the final step length per
    coordinate (CMA-ES: final standard deviation per coordinate).  ``history`` has one dict
    per temperature (annealing) or per generation (CMA-ES).  ``termination`` is
    ``"converged"``, ``"maxevl"`` or ``"interrupted"`` (CMA-ES may also give ``"stopped"``).
    """

    method: str
    x: np.ndarray
    f: float
    nfev: int
    n_wasted: int
    vm: np.ndarray
    history: list[dict]
    termination: str
    message: str
    elapsed: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def temperatures(self) -> list[float]:
        """Temperatures of the completed annealing cycles (empty for CMA-ES)."""
        return [h["temperature"] for h in self.history if "temperature" in h]

    @property
    def wasted_fraction(self) -> float:
        total = self.nfev + self.n_wasted
        return self.n_wasted / total if total else 0.0

    def to_dict(self) -> dict:
        """JSON-ready dictionary (floats round-trip exactly through ``json``)."""
        return {
            "method": self.method,
            "x": [float(v) for v in self.x],
            "f": _jsonable(self.f),
            "nfev": self.nfev,
            "n_wasted": self.n_wasted,
            "vm": [float(v) for v in self.vm],
            "history": self.history,
            "termination": self.termination,
            "message": self.message,
            "elapsed": self.elapsed,
            "extra": self.extra,
        }


def _jsonable(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None


class OptimisationInterrupted(KeyboardInterrupt):
    """Raised after Ctrl-C (or a callback's stop request) once the state has been saved.

    ``result`` holds the best point so far; ``checkpoint`` the file to pass as ``resume=``
    (``None`` if no checkpoint path was given).
    """

    def __init__(self, message: str, result: OptimResult, checkpoint: str | None):
        super().__init__(message)
        self.result = result
        self.checkpoint = checkpoint

    def __str__(self) -> str:
        return str(self.args[0])
