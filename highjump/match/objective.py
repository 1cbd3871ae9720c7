"""The matching problem: a recorded trial, the model driven from its touchdown, and the score.

Varied, as the paper: the 55 activation parameters and three foot-ground stiffness factors
(heel vertical, toe vertical, horizontal) within +-50 % of the athlete file's estimates.
The objective (maximised) is minus the difference score minus the penalties, in %; with a
force plate (`force_plate`, a ForcePlate CSV) the score has the ground-force component too.
The object pickles without its simulator, so each pool worker builds its own once.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from highjump.body.athlete import load_athlete
from highjump.effects import EffectSet
from highjump.generated import full as eom
from highjump.match.score import SCORED_JOINTS, Target, difference, penalties
from highjump.physics import activation
from highjump.runtime.model import CONTACT_FACTOR_SLOTS
from highjump.runtime.scenario import Scenario
from highjump.runtime.simulation import DEFAULT_STEP_S, Simulator
from highjump.runtime.touchdown import touchdown_from_tables

STIFFNESS_NAMES = tuple(CONTACT_FACTOR_SLOTS)
PARAMETER_NAMES = activation.ACTIVATION_PARAMETER_NAMES + STIFFNESS_NAMES
LOWER = np.concatenate([activation.LOWER_BOUNDS, np.full(3, 0.5)])
UPPER = np.concatenate([activation.UPPER_BOUNDS, np.full(3, 1.5)])
_Q = {name: i for i, name in enumerate(eom.COORDINATES)}
FAILED_SCORE = -1000.0
GROUND_FORCE_POINTS = 100  # the ground-force component's grid over the plate's contact


def read_recording(path):
    from highjump.recording import read_c3d, read_csv

    path = Path(path)
    return read_c3d(path) if path.suffix.lower() == ".c3d" else read_csv(path)


def target_from(processed) -> Target:
    td, to = processed.touchdown_frame, processed.takeoff_frame
    kin = processed.frames
    t = processed.time_s[td:to + 1] - processed.touchdown_time_s
    deg = {j: np.degrees(kin.joint_angle_rad[j][td:to + 1]) for j in (*SCORED_JOINTS, "trunk")}
    tov = processed.takeoff_values()
    return Target(time_s=t, trunk_deg=deg.pop("trunk"), joints_deg=deg,
                  contact_time_s=processed.contact_time_s,
                  takeoff_velocity_m_s=(tov["com_vx_m_s"], tov["com_vy_m_s"]),
                  angular_momentum_kg_m2_s=tov["angular_momentum_kg_m2_s"],
                  peak_height_m=processed.peak_height_m)


def simulated_angles_deg(state: np.ndarray) -> dict:
    """Figure 1 angles of the torque-driven joints and the trunk from state histories."""
    q = state[:, :len(eom.COORDINATES)]
    out = {j: np.degrees(q[:, _Q[f"theta_{j}"]]) for j in SCORED_JOINTS}
    phi_trunk = (q[:, _Q["phi_foot"]] + q[:, _Q["theta_ankle"]] - q[:, _Q["theta_knee"]]
                 + q[:, _Q["theta_hip"]])
    out["trunk"] = 180.0 - np.degrees(phi_trunk)
    return out


class MatchObjective:
    """The score of parameters x (55 activations, 3 stiffness factors) against a recording,
    simulated by the paper's model plus `effects` (none by default)."""

    def __init__(self, recording_path, athlete_path=None, step_s: float = DEFAULT_STEP_S,
                 effects: EffectSet | None = None, force_plate=None, reuse: bool = True,
                 integrator: str = "rk4"):
        self.recording_path = str(recording_path)
        self.reuse = reuse  # runs start from recent runs' stored starts (exact)
        self.force_plate = None if force_plate is None else str(force_plate)
        self._plate = None
        self.athlete_path = None if athlete_path is None else str(athlete_path)
        self.step_s = step_s
        self.integrator = integrator  # highjump.runtime.integrator.SCHEMES
        self.effects = effects if effects is not None else EffectSet()
        self._built = None

    def __getstate__(self):
        return {**self.__dict__, "_built": None, "_plate": None}

    def copy(self) -> MatchObjective:
        """The same objective with its own simulator (built): for another thread."""
        twin = MatchObjective.__new__(MatchObjective)
        twin.__dict__.update(self.__getstate__())
        twin.build()
        return twin

    def build(self):
        if self._built is None:
            from highjump.recording.processing import process
            from highjump.recording.touchdown_estimate import flight_touchdown_conditions

            athlete = load_athlete(self.athlete_path)
            processed = process(read_recording(self.recording_path), athlete)
            td = touchdown_from_tables(
                {"touchdown": flight_touchdown_conditions(processed)}, self.recording_path)
            td["source"] = f"flight frames up to touchdown of {self.recording_path}"
            sim = Scenario(athlete, td, processed.prescribed_motion(), effects=self.effects,
                           step_s=self.step_s, reuse=self.reuse,
                           integrator=self.integrator).simulator()
            self._built = (sim, processed, target_from(processed))
            if self.force_plate is not None:
                from highjump.checks.audit import body_weight_n
                from highjump.diagnosis.force_channels import PlateComparison
                from highjump.recording.force_plate import read_force_plate

                on = PlateComparison.on(read_force_plate(self.force_plate), body_weight_n(sim),
                                        GROUND_FORCE_POINTS)
                self._plate = (on, on.recorded_series())
        return self._built

    @property
    def plate_view(self):
        """(PlateComparison, recorded series) of the force plate, None without one."""
        self.build()
        return self._plate

    @property
    def simulator(self) -> Simulator:
        return self.build()[0]

    @property
    def target(self) -> Target:
        return self.build()[2]

    def evaluate(self, x, keep_histories: bool = False) -> dict:
        sim, _, target = self.build()
        x = np.asarray(x, dtype=np.float64)
        sim.model.set_contact_factors(x[55:])
        result = sim.run(x[:55], keep_histories=True)
        if not result.ok:
            return {"result": result, "objective": FAILED_SCORE, "difference": None,
                    "penalties": None}
        hist = result.histories
        angles = simulated_angles_deg(hist["state"])
        diff = difference(target, hist["time_s"], angles["trunk"],
                          {j: angles[j] for j in SCORED_JOINTS}, result.contact_time_s,
                          result.takeoff_com_velocity_m_s, result.angular_momentum_kg_m2_s)
        if self._plate is not None:
            on, recorded = self._plate
            simulated = on.series(result)
            ground = (FAILED_SCORE if simulated is None
                      else 100.0 * float(np.sqrt(np.mean((simulated - recorded) ** 2))))
            diff = replace(diff, ground_force_pct=abs(ground))
        # the limits over the contact: the rows before the liftoff and the liftoff itself (the
        # last row is the end of the step the foot left in, up to a step later: a liftoff on
        # a step's end moved the quick match's knee by 0.36 deg, its score by 0.32 %)
        before = hist["time_s"] < result.contact_time_s
        pen = penalties(target, result.peak_height_m,
                        {"knee": np.append(angles["knee"][before], result.knee_takeoff_deg),
                         "ankle": np.append(angles["ankle"][before],
                                            result.ankle_takeoff_deg)})
        value = -(diff.score_pct + sum(pen.values()))
        if not keep_histories:
            result.histories = {}
        return {"result": result, "objective": value if math.isfinite(value) else FAILED_SCORE,
                "difference": diff, "penalties": pen}

    def __call__(self, x) -> float:
        return self.evaluate(x)["objective"]
