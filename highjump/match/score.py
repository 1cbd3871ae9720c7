"""The paper's difference score between a simulation and a recorded performance.

Root mean square of five components, with 1 degree counted as 1 % (King et al. 2006, as the
paper uses it): trunk orientation and joint angles (RMS differences over the contact phase,
deg), time of contact, linear momentum at takeoff and angular momentum at takeoff (%).

With a force plate (not the paper's: its recording had none) a sixth component: the RMS
difference of the low-passed ground force over the plate's contact, both axes, in per cent of
body weight (1 % of body weight counted as 1 %, like a degree: an estimate).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

COMPONENTS = ("trunk_orientation_deg", "joint_angles_deg", "contact_time_pct",
              "linear_momentum_pct", "angular_momentum_pct")
# the torque-driven joints: the prescribed elbow and free knee follow the recording exactly
SCORED_JOINTS = ("ankle", "knee", "hip", "shoulder", "free_hip")


@dataclass(frozen=True)
class Target:
    """What the recording says, on its own time grid (s from touchdown)."""

    time_s: np.ndarray
    trunk_deg: np.ndarray
    joints_deg: dict  # joint -> (n,)
    contact_time_s: float
    takeoff_velocity_m_s: tuple  # (vx, vy)
    angular_momentum_kg_m2_s: float
    peak_height_m: float


@dataclass(frozen=True)
class Difference:
    trunk_orientation_deg: float
    joint_angles_deg: float
    contact_time_pct: float
    linear_momentum_pct: float
    angular_momentum_pct: float
    ground_force_pct: float | None = None  # with a force plate only

    def components(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v is not None}

    @property
    def score_pct(self) -> float:
        return rms(list(self.components().values()))

    def as_dict(self) -> dict:
        return {**self.components(), "score_pct": self.score_pct}


def rms(values) -> float:
    values = [float(v) for v in values]
    return math.sqrt(sum(v * v for v in values) / len(values))


def difference(target: Target, sim_time_s, sim_trunk_deg, sim_joints_deg: dict,
               sim_contact_time_s, sim_velocity_m_s, sim_angular_momentum) -> Difference:
    """Compare a simulation's histories with the target over the common contact time."""
    end = min(target.contact_time_s, sim_contact_time_s)
    keep = target.time_s <= end + 1e-12
    t = target.time_s[keep]

    def rms_diff(sim_series, rec_series):
        return float(np.sqrt(np.mean((np.interp(t, sim_time_s, sim_series)
                                      - rec_series[keep]) ** 2)))

    joint_sq = [rms_diff(sim_joints_deg[j], target.joints_deg[j]) ** 2 for j in SCORED_JOINTS]
    v_rec = np.asarray(target.takeoff_velocity_m_s)
    v_sim = np.asarray(sim_velocity_m_s)
    return Difference(
        trunk_orientation_deg=rms_diff(sim_trunk_deg, target.trunk_deg),
        joint_angles_deg=math.sqrt(sum(joint_sq) / len(joint_sq)),
        contact_time_pct=100.0 * abs(sim_contact_time_s - target.contact_time_s)
        / target.contact_time_s,
        linear_momentum_pct=100.0 * float(np.linalg.norm(v_sim - v_rec) / np.linalg.norm(v_rec)),
        angular_momentum_pct=100.0 * abs(sim_angular_momentum - target.angular_momentum_kg_m2_s)
        / abs(target.angular_momentum_kg_m2_s),
    )


# Penalties (in score %), as the paper: the peak height close to the recording's and the
# joint angles within the anatomical limits. Their sizes are estimates: large enough that
# the optimum carries none (the paper reports every penalty zero at its optima).
HEIGHT_TOLERANCE_M = 0.02
HEIGHT_PENALTY_PCT_PER_CM = 5.0
ANATOMICAL_LIMITS_DEG = {"knee": 180.0, "ankle": 160.0}
LIMIT_PENALTY_PCT_PER_DEG = 1.0


def penalties(target: Target, peak_height_m: float, joints_deg: dict) -> dict:
    miss_cm = max(0.0, abs(peak_height_m - target.peak_height_m) - HEIGHT_TOLERANCE_M) * 100
    beyond = {j: max(0.0, float(np.max(joints_deg[j])) - lim)
              for j, lim in ANATOMICAL_LIMITS_DEG.items()}
    return {"peak_height_pct": HEIGHT_PENALTY_PCT_PER_CM * miss_cm,
            "anatomical_limits_pct": LIMIT_PENALTY_PCT_PER_DEG * sum(beyond.values())}
