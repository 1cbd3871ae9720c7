"""Where the takeoff's angular momentum comes from (issue 8: why our Opt 1 rotates less than
the recording, where the paper's rotated twice as much).

Gravity has no moment about the mass centre, so over the contact the change of whole-body
angular momentum about it is the time integral of the ground forces' moments. With the
project's sign (positive forward: the somersault component, -H_z), for each foot point p:

    L(T) - L(0) = sum_p  integral of  [ -(x_p - x_c) Fy_p  +  (y_p - y_c) Fx_p ] dt

The first part is the vertical force's: a foot ahead of the mass centre pushing up turns the
body backward. The second is the horizontal force's: braking (Fx < 0) below the mass centre
turns it forward. A takeoff's angular momentum is the small difference of these two large
terms. Integrated at the RK4 stage points (highjump.checks.energy.stage_values), so the
closure against the body's own angular momentum checks the bookkeeping.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from highjump.checks.energy import integrate, stage_values
from highjump.generated import full as eom
from highjump.runtime.dynamics import CONTACT_INPUT, NQ, rhs

_CX, _CY = eom.BODY_OUTPUTS.index("com_x"), eom.BODY_OUTPUTS.index("com_y")
_HZ = eom.BODY_OUTPUTS.index("angular_momentum_z")
POINTS = ("toe", "heel")
TERMS = tuple(f"{p}_{axis}" for p in POINTS for axis in ("vertical", "horizontal"))


@njit(cache=True)
def _moments(t, y, model, controls, work, dy, out):
    """The forward moment (N m) of each ground force component about the mass centre."""
    ok = rhs(t, y, dy, model, controls, work)
    r, inputs, kin = work[2], work[3], work[4]
    body = np.zeros(len(eom.BODY_OUTPUTS))
    eom.body_outputs(y[:NQ], y[NQ:2 * NQ], r, model.p, body)
    for c in range(2):
        fx, fy = inputs[CONTACT_INPUT + 2 * c], inputs[CONTACT_INPUT + 2 * c + 1]
        out[2 * c] = -(kin[4 * c] - body[_CX]) * fy
        out[2 * c + 1] = (kin[4 * c + 1] - body[_CY]) * fx
    return ok


@dataclass
class RotationSources:
    """Angular momentum about the mass centre, forward positive (kg m^2/s): at touchdown, at
    takeoff, and the share of the change made by each ground-force component."""

    touchdown_kg_m2_s: float
    takeoff_kg_m2_s: float
    sources_kg_m2_s: dict  # TERMS -> kg m^2/s
    residual_kg_m2_s: float  # takeoff - touchdown - sum of sources
    time_s: np.ndarray  # the stored states' times
    cumulative_kg_m2_s: np.ndarray  # (n, 4): each source's running integral (trapezoid)

    @property
    def vertical_kg_m2_s(self) -> float:
        return sum(v for k, v in self.sources_kg_m2_s.items() if k.endswith("_vertical"))

    @property
    def horizontal_kg_m2_s(self) -> float:
        return sum(v for k, v in self.sources_kg_m2_s.items() if k.endswith("_horizontal"))

    def as_dict(self) -> dict:
        d = asdict(self)
        for k in ("time_s", "cumulative_kg_m2_s"):
            d.pop(k)
        return {**d, "vertical_kg_m2_s": self.vertical_kg_m2_s,
                "horizontal_kg_m2_s": self.horizontal_kg_m2_s}


def rotation_sources(sim, controls, histories: dict) -> RotationSources:
    """The sources of a run of `sim` with `controls` (histories: keep_histories=True)."""
    controls = sim.feasible_controls(controls)
    packed = sim.model.packed()

    def moments(t_s, y, work, dy, out):
        return _moments(t_s, y, packed, controls, work, dy, out)

    h, values = stage_values(sim, histories, moments, len(TERMS), controls)
    totals = integrate(h, values)
    t, state = histories["time_s"], histories["state"]
    ends = []
    for n in (0, len(t) - 1):
        r = sim.model.prescribed.at(t[n])
        body = np.zeros(len(eom.BODY_OUTPUTS))
        eom.body_outputs(state[n, :NQ], state[n, NQ:2 * NQ], r, sim.model.p, body)
        ends.append(-body[_HZ])
    at = values[:, 0]
    running = np.vstack([np.zeros(len(TERMS)),
                         np.cumsum(0.5 * h * (at[:-1] + at[1:]), axis=0)])
    return RotationSources(
        touchdown_kg_m2_s=float(ends[0]), takeoff_kg_m2_s=float(ends[1]),
        sources_kg_m2_s=dict(zip(TERMS, map(float, totals), strict=True)),
        residual_kg_m2_s=float(ends[1] - ends[0] - totals.sum()),
        time_s=np.asarray(t), cumulative_kg_m2_s=running)


def rotation_sentence(match: RotationSources, opt: RotationSources,
                      label: str = "Opt 1") -> str:
    """How `opt`'s takeoff rotation differs from the match's, by source (kg m^2/s)."""
    dv = opt.vertical_kg_m2_s - match.vertical_kg_m2_s
    dh = opt.horizontal_kg_m2_s - match.horizontal_kg_m2_s
    return (f"{label} takes off with {opt.takeoff_kg_m2_s:.1f} kg m^2/s against the match's "
            f"{match.takeoff_kg_m2_s:.1f} (both touch down with "
            f"{match.touchdown_kg_m2_s:.1f}): its vertical force turns it "
            f"{'backward' if dv < 0 else 'forward'} by {abs(dv):.1f} more, its horizontal "
            f"force {'forward' if dh > 0 else 'backward'} by {abs(dh):.1f} more "
            f"(vertical {opt.vertical_kg_m2_s:.0f} vs {match.vertical_kg_m2_s:.0f}, horizontal "
            f"{opt.horizontal_kg_m2_s:.0f} vs {match.horizontal_kg_m2_s:.0f}).")
