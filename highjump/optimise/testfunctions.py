"""Cheap analytic objectives (to maximise) for tests and benchmarks.

Module-level callables so that they pickle for :class:`PoolEvaluator`.
"""

from __future__ import annotations

import math
import time

import numpy as np


def neg_rastrigin(x: np.ndarray) -> float:
    """``-(10 n + sum(x^2 - 10 cos(2 pi x)))``: many local maxima, global maximum 0 at 0."""
    x = np.asarray(x, dtype=float)
    return -float(10.0 * x.size + np.sum(x * x - 10.0 * np.cos(2.0 * math.pi * x)))


def neg_ackley(x: np.ndarray) -> float:
    """Negated Ackley function: global maximum 0 at 0."""
    x = np.asarray(x, dtype=float)
    n = x.size
    a = -20.0 * math.exp(-0.2 * math.sqrt(float(np.sum(x * x)) / n))
    b = -math.exp(float(np.sum(np.cos(2.0 * math.pi * x))) / n)
    return -(a + b + 20.0 + math.e)


def neg_ellipsoid(x: np.ndarray) -> float:
    """Smooth, ill-conditioned: ``-sum(10^(3 i/(n-1)) (x_i - 0.1 (i + 1))^2)``, maximum 0."""
    x = np.asarray(x, dtype=float)
    n = x.size
    w = 10.0 ** (3.0 * np.arange(n) / max(n - 1, 1))
    return -float(np.sum(w * (x - 0.1 * (np.arange(n) + 1)) ** 2))


def constant(x: np.ndarray) -> float:
    """Always 1.0: every trial is accepted (uphill or level)."""
    return 1.0


class Busy:
    """Wraps an objective and burns ``seconds`` of CPU per call (a stand-in simulation)."""

    def __init__(self, f, seconds: float = 0.002):
        self.f, self.seconds = f, seconds

    def __call__(self, x: np.ndarray) -> float:
        end = time.perf_counter() + self.seconds
        while time.perf_counter() < end:
            pass
        return self.f(x)
