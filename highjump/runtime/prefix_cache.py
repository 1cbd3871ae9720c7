"""Reuse the start of a takeoff that a change of the controls cannot have touched.

The annealer changes one activation parameter at a time, and a change of, say, a fall start
at 120 ms leaves every integration step before 120 ms exactly as it was: the right-hand side
sees the controls only through the ten activations at the RK4 stage times. The cache keeps
the last few takeoffs' histories (state, auxiliaries and contact anchors at every step); a
new run starts at the first step whose stage times see a different activation in any
generator, from the stored run that shares the longest start. Nothing is approximated: the
stored steps are the ones a full run computes, bit for bit, so no result depends on whether
the cache is on (tests/test_prefix_cache.py). A run whose controls change nothing before the
stored run's takeoff (a fall after takeoff) is that run.

A stored run is used only for the same initial state and the same model arrays (contact,
generators, segment parameters, prescribed motion, effects, step, depth bound, step scheme):
a match's stiffness factors, which change the contact, start from touchdown.

With the hybrid step scheme (highjump.runtime.integrator) a run starts at the start of the
coarse step that holds the first changed step, never inside one, with the scheme's state
stored there, so it takes the same steps as a full run. The stage times of a coarse step lie
inside its span, whose fine steps' sample times (start, middle, end) are checked: exact for
any change whose activations differ for at least half a step, as every change of a Figure 2
profile's parameters does (a ramp moved or reshaped differs over its whole ramp).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from highjump.physics.activation import activation_levels

DEFAULT_CAPACITY = 8  # Opt 4: a point's four perturbed runs and a candidate's four


@njit(cache=True)
def _differs(t, a, b, ea, eb):
    activation_levels(t, a, ea)
    activation_levels(t, b, eb)
    for g in range(ea.shape[0]):
        if ea[g] != eb[g]:
            return True
    return False


@njit(cache=True)
def earliest_change_s(a, b):
    """A time before which the activation profiles (highjump.physics.activation) of controls
    `a` and `b` are equal: each ramp is exactly 0 before its start, so a generator keeps its
    initial level until its first ramp starts. A lower bound only: first_changed_step
    finds the step exactly from there."""
    t = np.inf
    for j in range(5):
        k = 11 * j  # agonist: initial, upper, onset, rise, fall start, fall time
        if a[k] != b[k]:
            return 0.0
        if a[k + 1] != b[k + 1] or a[k + 2] != b[k + 2] or a[k + 3] != b[k + 3]:
            t = min(t, a[k + 2], b[k + 2])
        if a[k + 4] != b[k + 4] or a[k + 5] != b[k + 5]:
            t = min(t, a[k + 4], b[k + 4])
        k += 6  # antagonist: initial, fall start, fall time, onset, rise
        if a[k] != b[k]:
            return 0.0
        if a[k + 1] != b[k + 1] or a[k + 2] != b[k + 2]:
            t = min(t, a[k + 1], b[k + 1])
        if a[k + 3] != b[k + 3] or a[k + 4] != b[k + 4]:
            t = min(t, a[k + 3], b[k + 3])
    return t


@njit(cache=True)
def first_changed_step(a, b, dt, n_limit):
    """The first step n < n_limit whose RK4 stage times (the floats rk4_step forms from
    t = n dt) give controls `a` and `b` different activations (the last one also when they
    differ at n_limit dt, where a takeoff's outputs are evaluated); n_limit if none does."""
    ea = np.empty(10)
    eb = np.empty(10)
    bound = earliest_change_s(a, b)
    if not bound > 0.0:
        return 0
    start = n_limit if bound / dt > n_limit else max(0, int(bound / dt) - 2)
    for n in range(start, n_limit):
        t = n * dt
        if (_differs(t, a, b, ea, eb) or _differs(t + 0.5 * dt, a, b, ea, eb)
                or _differs(t + dt, a, b, ea, eb)):
            return n
    # the takeoff state's outputs are evaluated at n_limit dt (not the last stage's float)
    if n_limit > 0 and _differs(n_limit * dt, a, b, ea, eb):
        return n_limit - 1
    return n_limit


@dataclass(eq=False)  # compared by identity (the list's remove)
class StoredRun:
    """One finished run: its controls, start, outcome and per-step histories (rows 0..n)."""

    controls: np.ndarray
    y0: np.ndarray
    signature: np.ndarray
    status: int
    n: int
    hist_y: np.ndarray
    hist_aux: np.ndarray
    hist_anchor: np.ndarray
    hist_ctl: np.ndarray | None = None  # the step scheme's state; NaN: inside a coarse step


def start_row(hist_ctl: np.ndarray, n: int, coarse: int, quiet_needed: float) -> int:
    """The row a run may start from when step n is the first whose controls differ: n, or
    the start of a coarse step that covers it (an accepted one, whose inside rows are NaN, or
    a rejected attempt, made where the quiet count had reached quiet_needed): such a step
    read the controls over its whole span, and a full run with the new ones may decide it
    differently."""
    k = n
    while k > 0 and np.isnan(hist_ctl[k, 0]):
        k -= 1
    if coarse > 1:
        for m in range(max(0, n - coarse + 1), k):
            if hist_ctl[m, 0] >= quiet_needed:
                return m
    return k


def before_liftoff(hist_anchor: np.ndarray, n: int) -> int:
    """The last row up to n whose step starts with a foot point in the ground (an anchor set):
    from a row with the foot out, a takeoff the stored run saw pending (the foot left, not yet
    out for the confirmation) would be missed by a run starting there."""
    while n > 0 and np.isnan(hist_anchor[n, 0]) and np.isnan(hist_anchor[n, 1]):
        n -= 1
    return n


def model_signature(packed, dt: float, max_depth: float) -> np.ndarray:
    """Everything besides the controls and the initial state that a run depends on."""
    parts = [packed.p, packed.gen.ravel(), packed.cc_damping, packed.contact,
             packed.wobble.ravel(), packed.pp_breaks.ravel(), packed.pp_coefs.ravel(),
             np.asarray(packed.pp_n, dtype=np.float64).ravel(), packed.effect_switches.ravel(),
             packed.effect_params.ravel(), np.array([dt, max_depth])]
    return np.concatenate(parts)


class TrajectoryCache:
    """The last `capacity` runs of one simulator, most recently used first."""

    def __init__(self, capacity: int = DEFAULT_CAPACITY):
        if capacity < 1:
            raise ValueError(f"cache capacity {capacity!r}: expected at least 1 run")
        self.capacity = capacity
        self.runs: list[StoredRun] = []
        self.steps_reused = 0  # steps taken from stored runs instead of integrated
        self.steps_total = 0

    def clear(self) -> None:
        self.runs.clear()

    def best_start(self, controls, y0, signature, dt, scheme=None,
                   confirm: int = 0) -> tuple[StoredRun | None, int]:
        """(stored run, step to start from): the stored run sharing the longest start with
        `controls` (among those with the fewest differing parameters), or (None, 0).
        `scheme`: the simulator's StepScheme.arrays()[0] (start_row). `confirm`: the steps a
        run went on after its takeoff step to see the foot stay out
        (simulation.confirmation_steps): a stored run is the new one only if their controls
        agree through them too. Otherwise the new one starts at a step that begins with a
        foot point in the ground (before_liftoff), where no takeoff is pending."""
        same = [r for r in self.runs if np.array_equal(r.y0, y0)
                and np.array_equal(r.signature, signature)]
        if not same:
            return None, 0
        changed = [int(np.count_nonzero(r.controls != controls)) for r in same]
        fewest = min(changed)
        best, best_n = None, 0
        for run, k in zip(same, changed, strict=True):
            if k != fewest:
                continue
            n = first_changed_step(run.controls, controls, dt, run.n + confirm)
            n = run.n if n >= run.n + confirm else before_liftoff(run.hist_anchor, min(n, run.n))
            if run.hist_ctl is not None and scheme is not None:
                n = start_row(run.hist_ctl, n, int(scheme[0]), float(scheme[1]))
            if n > best_n or best is None:
                best, best_n = run, n
            if n == run.n:
                break  # identical to the stored run
        if best_n == 0:
            return None, 0
        self.runs.remove(best)
        self.runs.insert(0, best)  # still the point the search moves from
        return best, best_n

    def add(self, run: StoredRun) -> None:
        self.runs.insert(0, run)
        del self.runs[self.capacity:]

    def count(self, reused: int, steps: int) -> None:
        """A run of `steps` steps, the first `reused` of them taken from a stored run."""
        self.steps_reused += reused
        self.steps_total += steps

    @property
    def reused_share(self) -> float:
        """Share of all steps of the cached runs that were taken from stored runs."""
        return self.steps_reused / self.steps_total if self.steps_total else 0.0
