"""Physical effects the paper's model leaves out, switchable in the runtime.

The paper's model has neither; they exist so that a higher-fidelity reference model can make
the synthetic recording, and so that the sim-to-real gap can be diagnosed by adding them back
one at a time. Both are off by default.

- Passive joint torques at the anatomical limits (the paper: "Passive torque generators which
  prevent joints from exceeding their anatomical limits were not included"): a double
  exponential in the joint angle, after the form of Riener & Edrich (1999),
  ``T = k (exp((lo - theta)/w) - exp((theta - hi)/w))``, acting on the five torque-driven joints.
- Excitation-to-activation dynamics: the Figure 2 profile is taken as the neural excitation e
  and activation follows it at first order, ``da/dt = (e - a) / tau``, ``tau = tau_act`` when
  e > a and ``tau_deact`` otherwise (Zajac 1989; time constants of the order of Thelen 2003).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

JOINTS = ("ankle", "knee", "hip", "shoulder", "free_hip")
PASSIVE_LO, PASSIVE_HI, PASSIVE_K, PASSIVE_W = range(4)
OPT_PASSIVE, OPT_ACTIVATION_DYNAMICS = range(2)
ACT_TAU_RISE, ACT_TAU_FALL = range(2)


@dataclass
class Effects:
    passive_limits: bool = False
    # per joint: (lower limit deg, upper limit deg, scale N m, width deg)
    passive_table_deg: dict = field(default_factory=dict)
    activation_dynamics: bool = False
    activation_time_constants_s: tuple = (0.015, 0.05)

    def options(self) -> np.ndarray:
        return np.array([float(self.passive_limits), float(self.activation_dynamics)])

    def passive_array(self) -> np.ndarray:
        out = np.zeros((len(JOINTS), 4))
        out[:, PASSIVE_LO] = -1e3  # far away: no torque unless a limit is given
        out[:, PASSIVE_HI] = 1e3
        out[:, PASSIVE_W] = 1.0
        for j, name in enumerate(JOINTS):
            if name in self.passive_table_deg:
                lo, hi, k, w = self.passive_table_deg[name]
                out[j] = (math.radians(lo), math.radians(hi), k, math.radians(w))
        return out

    def activation_array(self) -> np.ndarray:
        return np.array(self.activation_time_constants_s, dtype=np.float64)

    @classmethod
    def from_dict(cls, data: dict, where: str) -> Effects:
        """Build from a TOML table (see highjump/data/recordings/provenance.toml)."""
        known = {"passive_limits", "passive_limits_deg", "activation_dynamics",
                 "activation_time_constants_s", "source"}
        for key in data:
            if key not in known:
                raise ValueError(f"{where}: unknown key '{key}' (expected {sorted(known)})")
        table = {}
        for joint, row in data.get("passive_limits_deg", {}).items():
            if joint not in JOINTS or len(row) != 4:
                raise ValueError(f"{where}: passive_limits_deg.{joint}: expected one of "
                                 f"{JOINTS} with [lower_deg, upper_deg, scale_n_m, width_deg]")
            table[joint] = tuple(float(v) for v in row)
        return cls(passive_limits=bool(data.get("passive_limits", False)),
                   passive_table_deg=table,
                   activation_dynamics=bool(data.get("activation_dynamics", False)),
                   activation_time_constants_s=tuple(
                       data.get("activation_time_constants_s", (0.015, 0.05))))


@njit(cache=True)
def passive_torque(theta, row):
    lo, hi, k, w = row[PASSIVE_LO], row[PASSIVE_HI], row[PASSIVE_K], row[PASSIVE_W]
    return k * (math.exp(min((lo - theta) / w, 50.0)) - math.exp(min((theta - hi) / w, 50.0)))


@njit(cache=True)
def activation_rate(excitation, activation, taus):
    tau = taus[ACT_TAU_RISE] if excitation > activation else taus[ACT_TAU_FALL]
    return (excitation - activation) / tau
