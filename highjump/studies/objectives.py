"""The paper's four optimisations as objectives over the 55 activation parameters.

Every study drives the matched model: the recording's touchdown conditions and elbow and
free-knee splines, the matched foot-ground stiffness factors (from the match's summary).

- Opt 1: peak height.
- Opt 2: minus 0.05 m per 1 % that the takeoff angular momentum lies outside +-10 % of the
  recording's.
- Opt 3: also minus 0.01 m per degree that the knee exceeds 180 deg or the ankle 160 deg, at
  takeoff or during the first 100 ms of flight at constant angular acceleration.
- Opt 4: the mean of the Opt 3 scores of four simulations with the knee or the hip extensor
  onset shifted by +5 or -5 ms (ramp times kept).

Optionally (``force_limit_bw``, not in the paper) every optimisation is also penalised 0.05 m
per body weight that the takeoff's peak vertical ground force exceeds a tolerance: the rigid
foot on a torque-free ankle lets an optimum buy height with a forefoot slap of 12-17 body
weights, above the published range of running jumps (docs/notes/forefoot_slap.md).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from highjump.effects import EffectSet
from highjump.match.objective import MatchObjective
from highjump.match.run import locate_recording
from highjump.optimise import Evaluator
from highjump.physics.activation import shift_timings
from highjump.runtime.batch import BatchSimulator

AM_TOLERANCE_PCT = 10.0
AM_PENALTY_M_PER_PCT = 0.05
LIMIT_PENALTY_M_PER_DEG = 0.01
LIMITS_DEG = {"knee": 180.0, "ankle": 160.0}
# a flight angle that cannot be extrapolated (NaN, a takeoff without a finite state) counts
# as this far beyond its limit: max(0, NaN - limit) would be 0
NO_FLIGHT_EXCESS_DEG = 180.0
PERTURBATION_S = 0.005
FORCE_PENALTY_M_PER_BW = 0.05
# The paper: "The onset timings of the torque generators of these two joints were varied by
# +-5 ms (keeping the same ramp times)". Each perturbation moves the whole activation timing
# of one joint, both generators' onsets and fall starts: shifting the extensor's onset alone
# let the optimum escape it (knee extensor fully on from touchdown, its net torque timed by
# the flexor's fall, which no perturbation moved: Opt 4 = Opt 3 to the millimetre).
PERTURBATIONS = tuple(
    (f"{joint} {sign * 5:+d}", {f"{joint}_extensor": sign * PERTURBATION_S,
                                f"{joint}_flexor": sign * PERTURBATION_S})
    for joint in ("knee", "hip") for sign in (+1, -1))
FAILED = -10.0  # m: far below any jump


@dataclass(frozen=True)
class Outcome:
    """One simulation scored as a study does (heights in m, angles in deg)."""

    ok: bool
    status: str
    score_m: float
    peak_height_m: float
    angular_momentum_kg_m2_s: float
    knee_takeoff_deg: float
    knee_flight_deg: float
    ankle_takeoff_deg: float
    ankle_flight_deg: float
    am_penalty_m: float
    limit_penalty_m: float
    contact_time_s: float
    peak_vertical_force_bw: float = float("nan")
    force_penalty_m: float = 0.0

    def violations(self, recorded_am: float) -> dict:
        """Which constraints the simulation breaks (for starring table cells)."""
        am_pct = 100 * abs(self.angular_momentum_kg_m2_s - recorded_am) / abs(recorded_am)
        return {"angular_momentum": am_pct > AM_TOLERANCE_PCT,
                "knee_takeoff": self.knee_takeoff_deg > LIMITS_DEG["knee"],
                "knee_flight": beyond_limit_deg(self.knee_flight_deg, "knee") > 0.0,
                "ankle_takeoff": self.ankle_takeoff_deg > LIMITS_DEG["ankle"],
                "ankle_flight": beyond_limit_deg(self.ankle_flight_deg, "ankle") > 0.0}


def beyond_limit_deg(angle_deg: float, joint: str) -> float:
    """Degrees a flight angle goes beyond its joint's limit (NO_FLIGHT_EXCESS_DEG if NaN)."""
    if not math.isfinite(angle_deg):
        return NO_FLIGHT_EXCESS_DEG
    return max(0.0, angle_deg - LIMITS_DEG[joint])


def penalties_m(kind: int, angular_momentum, recorded_am, knee_flight_deg, ankle_flight_deg,
                am_target=None):
    """(angular-momentum penalty, joint-limit penalty) in m for optimisation `kind`.
    `am_target` (kg m^2/s): centre Opt 2's tolerance band there instead of on the recording,
    same width and slope in % of the recording's (highjump.studies.rotation_cost)."""
    am_pen = 0.0
    if kind >= 2:
        centre = recorded_am if am_target is None else am_target
        outside = 100 * abs(angular_momentum - centre) / abs(recorded_am)
        am_pen = AM_PENALTY_M_PER_PCT * max(0.0, outside - AM_TOLERANCE_PCT)
    lim_pen = 0.0
    if kind >= 3:
        lim_pen = LIMIT_PENALTY_M_PER_DEG * (beyond_limit_deg(knee_flight_deg, "knee")
                                             + beyond_limit_deg(ankle_flight_deg, "ankle"))
    return am_pen, lim_pen


def force_penalty_m(peak_vertical_force_bw: float, force_limit_bw: float | None) -> float:
    """The tolerance penalty (m) of a peak vertical ground force, in body weights."""
    if force_limit_bw is None:
        return 0.0
    return FORCE_PENALTY_M_PER_BW * max(0.0, peak_vertical_force_bw - force_limit_bw)


class MatchedModel:
    """The matched simulator, built lazily (also inside each pool worker)."""

    def __init__(self, match_summary_path, step_s: float | None = None, effects=None,
                 force_limit_bw: float | None = None, am_target_kg_m2_s: float | None = None,
                 reuse: bool = True, integrator: str = "rk4"):
        if force_limit_bw is not None and not force_limit_bw > 0:
            raise ValueError(f"force limit {force_limit_bw!r} body weights: expected a "
                             "positive number (or none)")
        self.force_limit_bw = force_limit_bw
        self.reuse = reuse  # start runs from recent runs' stored starts (exact; for benchmarks)
        self.integrator = integrator  # "rk4" or "hybrid" (highjump.runtime.integrator)
        self.am_target_kg_m2_s = am_target_kg_m2_s  # None: the recording's (the paper's)
        self._body_weight_n = None
        path = Path(match_summary_path)
        try:
            summary = json.loads(path.read_text())
            recording = summary["recording"]
            self.factors = tuple(summary["stiffness_factors"].values())
            self.match_parameters = np.array(list(summary["parameters"].values())[:55])
        except (OSError, ValueError, KeyError) as err:
            raise ValueError(f"{path}: not a readable match summary ({err!r}); run "
                             f"`make match` first") from err
        self.recording = locate_recording(path, recording, summary.get("recording_sha256"))
        if effects is None:  # the effects the match was made with (none: the paper's model)
            effects = EffectSet.from_dict(summary.get("effects") or {},
                                          f"{path}: key 'effects'")
        self.summary_path = str(match_summary_path)
        kwargs = {} if step_s is None else {"step_s": step_s}
        if summary.get("force_plate"):  # the match's score had the plate's component
            kwargs["force_plate"] = summary["force_plate"]
        self._match = MatchObjective(self.recording, effects=effects, reuse=reuse,
                                     integrator=integrator, **kwargs)
        self._ready = False
        self._batch = None

    def __getstate__(self):
        return {**self.__dict__, "_ready": False, "_batch": None}

    @property
    def simulator(self):
        sim = self._match.build()[0]
        if not self._ready:
            sim.model.set_contact_factors(self.factors)
            self._ready = True
        return sim

    @property
    def effects(self) -> EffectSet:
        """What the match added to the paper's model (empty: the paper's model)."""
        return self._match.effects

    @property
    def processed(self):
        """The recording as processed for the match (highjump.recording.processing)."""
        return self._match.build()[1]

    @property
    def recorded_angular_momentum(self) -> float:
        return self._match.target.angular_momentum_kg_m2_s

    def outcome(self, x, kind: int) -> Outcome:
        result = self.simulator.run(np.asarray(x, dtype=np.float64), keep_histories=False)
        return self.score(result, kind)

    def outcomes(self, X, kind: int, threads: int | None = None) -> list[Outcome]:
        """The outcomes of the rows of X, simulated side by side on Numba threads."""
        if self._batch is None:
            self._batch = BatchSimulator(self.simulator, reuse=self.reuse)
        self._batch.threads = threads
        return [self.score(r, kind) for r in self._batch.run_many(X)]

    def score(self, result, kind: int) -> Outcome:
        """A takeoff result scored as optimisation `kind` scores it."""
        if not result.ok:
            nan = float("nan")
            return Outcome(False, result.status, FAILED, nan, nan, nan, nan, nan, nan, 0.0,
                           0.0, result.contact_time_s)
        am_pen, lim_pen = penalties_m(kind, result.angular_momentum_kg_m2_s,
                                      self.recorded_angular_momentum,
                                      result.knee_flight_max_deg, result.ankle_flight_max_deg,
                                      self.am_target_kg_m2_s)
        peak_bw = result.peak_vertical_force_n / self.body_weight_n
        force_pen = force_penalty_m(peak_bw, self.force_limit_bw)
        return Outcome(True, result.status, result.peak_height_m - am_pen - lim_pen - force_pen,
                       result.peak_height_m, result.angular_momentum_kg_m2_s,
                       result.knee_takeoff_deg, result.knee_flight_max_deg,
                       result.ankle_takeoff_deg, result.ankle_flight_max_deg, am_pen, lim_pen,
                       result.contact_time_s, peak_bw, force_pen)

    @property
    def body_weight_n(self) -> float:
        if self._body_weight_n is None:
            from highjump.checks.audit import body_weight_n

            self._body_weight_n = body_weight_n(self.simulator)
        return self._body_weight_n


class StudyScore:
    """f(x) for Opt 1-3 (picklable for the pool)."""

    def __init__(self, model: MatchedModel, kind: int):
        if kind not in (1, 2, 3):
            raise ValueError("StudyScore is Opt 1, 2 or 3; Opt 4 is RobustEvaluator")
        self.model = model
        self.kind = kind

    def __call__(self, x) -> float:
        return self.model.outcome(x, self.kind).score_m


def perturbed(x: np.ndarray) -> list[np.ndarray]:
    return [shift_timings(x, shifts) for _, shifts in PERTURBATIONS]


class ThreadedStudyEvaluator(Evaluator):
    """Scores a batch of points for Opt 1, 2 or 3 on Numba threads in this process (the
    annealer's speculative batch: one point per thread). The thread count changes no value:
    each simulation has its own work arrays."""

    def __init__(self, model: MatchedModel, kind: int, threads: int = 2):
        if kind not in (1, 2, 3):
            raise ValueError("ThreadedStudyEvaluator is Opt 1, 2 or 3; Opt 4 is "
                             "RobustEvaluator over it (study_evaluator)")
        self.model = model
        self.kind = kind
        self.threads = threads
        self.workers = threads

    def evaluate_batch(self, X: np.ndarray) -> np.ndarray:
        outs = self.model.outcomes(np.atleast_2d(X), self.kind, self.threads)
        return np.array([o.score_m for o in outs])


class RobustEvaluator(Evaluator):
    """Opt 4 on any evaluator of the Opt 3 score (a pool, or serial): each point's score is
    the mean of its four perturbations, evaluated side by side on the inner evaluator."""

    workers = 1  # one point at a time: its four simulations already fill both cores

    def __init__(self, inner: Evaluator):
        self.inner = inner

    def evaluate_batch(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(X)
        stacked = np.array([p for x in X for p in perturbed(x)])
        scores = self.inner.evaluate_batch(stacked).reshape(len(X), len(PERTURBATIONS))
        return scores.mean(axis=1)

    def close(self) -> None:
        self.inner.close()


def study_evaluator(model: MatchedModel, kind: int, threads: int = 2) -> Evaluator:
    """Optimisation `kind`'s objective on Numba threads (faster than a process pool:
    bench.robust_parallel); Opt 4 runs a point's four perturbed simulations side by side."""
    inner = ThreadedStudyEvaluator(model, min(kind, 3), threads)
    return RobustEvaluator(inner) if kind == 4 else inner
