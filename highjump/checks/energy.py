"""Mechanical energy budget of one simulated takeoff (issue 8, item 3).

Over the contact, the work done on the skeleton by every force that is not gravity must equal
the change of kinetic, gravitational and wobbling-spring energy:

- each torque generator: sign * SEC torque * joint angular velocity;
- the prescribed (angle-driven) elbow and free knee: the driving torque from the generated
  `prescribed_torques` (Newton-Euler of the leaf segment about its joint) at the
  accelerations of `dynamics.rhs`, times the prescribed rate;
- toe and heel: F . v of the point (negative: energy lost in the contact);
- the wobbling-mass dampers (the wobbling force minus its spring part) and the joint
  torques of the effects that are on (passive limits, biarticular coupling).

The damping inside the generators' contractile elements (cc_damping * w^2) is internal to the
actuator (its SEC torque already is what the skeleton sees), so it is reported beside the
generator work, not in the balance.

Quadrature consistent with RK4: the powers are evaluated at the four stage points of every
step and combined with the step's weights (h/6, h/3, h/3, h/6), which is exact to the
integrator's own order. The stage points need the contact anchors in force during each step:
the histories carry them, and the budget checks that the replay gives back the recorded
auxiliaries and the next stored state (it raises otherwise).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from highjump.generated import effect_terms
from highjump.generated import full as eom
from highjump.physics import forces, prescribed
from highjump.physics.torque_generators import GENERATOR_JOINTS, GENERATOR_NAMES, GENERATOR_SIGNS
from highjump.runtime.dynamics import (
    AUX_DAMPER_RATES,
    CONTACT_INPUT,
    JOINT_Q,
    N_AUX,
    N_GEN,
    N_STATE,
    NQ,
    WOBBLE_Q,
    new_work_arrays,
    rhs,
)
from highjump.runtime.integrator import Stages
from highjump.runtime.landing import landing_in_step, landing_step

# columns of a power row (W): generators, prescribed joints (eom.PRESCRIBED_JOINTS order),
# toe, heel, wobbling dampers, joint-torque effects, then the CC dampers (not on the skeleton)
_N_PRESCRIBED_JOINTS = len(eom.PRESCRIBED_JOINTS)
P_GEN = slice(0, N_GEN)
P_PRESCRIBED = slice(N_GEN, N_GEN + _N_PRESCRIBED_JOINTS)
P_TOE = N_GEN + _N_PRESCRIBED_JOINTS
P_HEEL, P_DAMPER, P_EFFECTS, P_CC0 = P_TOE + 1, P_TOE + 2, P_TOE + 3, P_TOE + 4
P_CC_DAMPING = slice(P_CC0, P_CC0 + N_GEN)
N_POWER = P_CC0 + N_GEN
_KE, _PE = eom.BODY_OUTPUTS.index("kinetic_energy"), eom.BODY_OUTPUTS.index("potential_energy")
_DAMPER0 = AUX_DAMPER_RATES.start
RK4_WEIGHTS = np.array([1.0, 2.0, 2.0, 1.0]) / 6.0


@njit(cache=True)
def _powers(t, y, model, controls, work, cc_damping, dy, out):
    """Every power term at (t, y) into `out` (N_POWER); dy gets rhs's derivative.
    cc_damping: each generator's damper across its SEC (N m s/rad)."""
    ok = rhs(t, y, dy, model, controls, work)
    p, wobble = model.p, model.wobble
    r, inputs, kin, torque, theta_j = work[2], work[3], work[4], work[6], work[7]
    u = y[NQ:2 * NQ]
    aux = work[-1]
    for g in range(N_GEN):
        out[g] = GENERATOR_SIGNS[g] * torque[g] * u[JOINT_Q[GENERATOR_JOINTS[g]]]
        rate = aux[_DAMPER0 + g]  # across the SEC damper (0 while the SEC is unloaded)
        out[P_CC0 + g] = cc_damping[g] * rate * rate
    tau = np.zeros(_N_PRESCRIBED_JOINTS)
    eom.prescribed_torques(y[:NQ], u, dy[NQ:2 * NQ], r, p, tau)
    for j in range(_N_PRESCRIBED_JOINTS):
        out[N_GEN + j] = tau[j] * r[3 * j + 1]
    for c in range(2):
        f = inputs[CONTACT_INPUT + 2 * c:CONTACT_INPUT + 2 * c + 2]
        out[P_TOE + c] = f[0] * kin[4 * c + 2] + f[1] * kin[4 * c + 3]
    damper = 0.0
    for w in range(WOBBLE_Q.shape[0]):
        for axis in range(2):
            k = WOBBLE_Q[w] + axis
            # the damper part: the force law with its springs set to zero
            f = forces.wobbling_force(y[k], u[k], 0.0, 0.0, wobble[w, forces.WOB_C])
            damper += f * u[k]
    out[P_DAMPER] = damper
    # the joint-torque effects' part of the net joint torques rhs applied
    extra = np.zeros(JOINT_Q.shape[0])
    effect_terms.add_joint_torques(t, theta_j, torque, model.effect_switches,
                                   model.effect_params, extra)
    pas = 0.0
    for j in range(JOINT_Q.shape[0]):
        pas += extra[j] * u[JOINT_Q[j]]
    out[P_EFFECTS] = pas
    return ok


@njit(cache=True)
def _energies(t, y, model, r, body):
    """(kinetic, potential, wobbling-spring) energy at (t, y) in J."""
    p, wobble = model.p, model.wobble
    prescribed.evaluate_all(model.pp_breaks, model.pp_coefs, model.pp_n, t, r)
    eom.body_outputs(y[:NQ], y[NQ:2 * NQ], r, p, body)
    spring = 0.0
    for w in range(WOBBLE_Q.shape[0]):
        for axis in range(2):
            spring += forces.wobbling_energy(y[WOBBLE_Q[w] + axis], wobble[w, forces.WOB_K],
                                             wobble[w, forces.WOB_K3])
    return body[_KE], body[_PE], spring


@dataclass
class EnergyBudget:
    """Works and energy changes over the contact (J); `relative_residual` is a fraction."""

    generator_work_j: dict
    prescribed_work_j: dict
    contact_work_j: dict
    wobbling_damper_work_j: float
    effect_torque_work_j: float
    cc_damping_dissipation_j: dict
    kinetic_energy_change_j: float
    potential_energy_change_j: float
    wobbling_spring_energy_change_j: float
    total_work_j: float
    energy_change_j: float
    residual_j: float
    relative_residual: float
    quadrature: str

    @property
    def generator_total_j(self) -> float:
        return float(sum(self.generator_work_j.values()))

    @property
    def cc_damping_share(self) -> float:
        """SEC damping loss as a fraction of the generators' gross positive work."""
        positive = sum(max(v, 0.0) for v in self.generator_work_j.values())
        lost = sum(self.cc_damping_dissipation_j.values())
        return lost / positive if positive > 0 else math.nan

    def as_dict(self) -> dict:
        return {**asdict(self), "generator_total_j": self.generator_total_j,
                "cc_damping_share_of_positive_generator_work": self.cc_damping_share}


def energy_budget(sim, controls, histories: dict, quadrature: str = "rk4") -> EnergyBudget:
    """The budget of a run of `sim` with `controls` (its histories: keep_histories=True).

    quadrature "rk4": powers at the RK4 stage points with the step's weights; "trapezoid":
    powers at the stored states only (for comparison).
    """
    if quadrature not in ("rk4", "trapezoid"):
        raise ValueError(f"quadrature must be 'rk4' or 'trapezoid', not {quadrature!r}")
    t, state = histories["time_s"], histories["state"]
    model = sim.model
    packed = model.packed()
    # one value or one per generator (the athlete file decides)
    cc_damping = np.broadcast_to(np.asarray(model.cc_damping, dtype=np.float64), N_GEN).copy()
    controls = sim.feasible_controls(controls)

    def powers(t_s, y, work, dy, out):
        return _powers(t_s, y, packed, controls, work, cc_damping, dy, out)

    h, stage_p = stage_values(sim, histories, powers, N_POWER, controls)
    works = integrate(h, stage_p, quadrature)

    r = np.zeros(max(len(eom.PRESCRIBED), 1))
    body = np.zeros(len(eom.BODY_OUTPUTS))
    e0 = np.array(_energies(t[0], state[0], packed, r, body))
    e1 = np.array(_energies(t[-1], state[-1], packed, r, body))
    d_ke, d_pe, d_spring = e1 - e0
    skeleton = np.concatenate([works[P_GEN], works[P_PRESCRIBED],
                               works[[P_TOE, P_HEEL, P_DAMPER, P_EFFECTS]]])
    total = float(skeleton.sum())
    change = float(d_ke + d_pe + d_spring)
    residual = total - change
    scale = float(np.abs(skeleton).sum())
    return EnergyBudget(
        generator_work_j=dict(zip(GENERATOR_NAMES, map(float, works[P_GEN]), strict=True)),
        prescribed_work_j=dict(zip(eom.PRESCRIBED_JOINTS, map(float, works[P_PRESCRIBED]),
                                   strict=True)),
        contact_work_j={"toe": float(works[P_TOE]), "heel": float(works[P_HEEL])},
        wobbling_damper_work_j=float(works[P_DAMPER]),
        effect_torque_work_j=float(works[P_EFFECTS]),
        cc_damping_dissipation_j=dict(zip(GENERATOR_NAMES, map(float, works[P_CC_DAMPING]),
                                          strict=True)),
        kinetic_energy_change_j=float(d_ke), potential_energy_change_j=float(d_pe),
        wobbling_spring_energy_change_j=float(d_spring), total_work_j=total,
        energy_change_j=change, residual_j=float(residual),
        relative_residual=abs(residual) / scale if scale > 0 else math.nan,
        quadrature=quadrature)


def stage_values(sim, histories: dict, evaluate, n_out: int, controls):
    """`evaluate(t, y, work, dy, out)` (fills `out`, n_out values, and `dy` with rhs's
    derivative; controls: the run's feasible controls, which it evaluates the right-hand side
    with) at the four RK4 stage points of every stored step, with the contact anchors
    in force during it; checks that the replay gives back the recorded auxiliaries and the
    next stored state. Returns (step h, values (n_steps + 1, 4, n_out)); the last row holds
    the end state's values at stage 0 only.

    A step the simulator split at a landing (highjump.runtime.landing) is replayed the same
    way: its row holds the value at its start at stage 0 and, at stages 1-3, the value with
    which RK4's weights give the two parts' integral."""
    if np.any(histories.get("interpolated", False)):
        raise ValueError("a stage quadrature (energy budget, rotation sources) replays the "
                         "run's RK4 steps, and this run has hybrid (RKC2) steps with "
                         "interpolated rows: simulate it with integrator='rk4'")
    t, state, aux = histories["time_s"], histories["state"], histories["aux"]
    if len(t) < 2:
        raise ValueError("a stage quadrature needs at least one integration step of histories")
    model = sim.model
    saved = model.anchors.copy()
    if "anchor" not in histories:
        raise ValueError("a stage quadrature needs the contact anchors of every step "
                         "(histories['anchor'], as Simulator.run keeps them)")
    anchors = histories["anchor"]
    packed = model.packed()
    r, kin0, kin1 = np.zeros(max(len(eom.PRESCRIBED), 1)), np.zeros(8), np.zeros(8)
    work = new_work_arrays()
    h = float(t[1] - t[0])
    n_steps = len(t) - 1
    values = np.zeros((n_steps + 1, 4, n_out))
    locate = sim.scheme.locate_landings
    try:
        for n in range(n_steps + 1):
            model.anchors[:] = anchors[n]
            k0 = np.zeros(N_STATE)
            evaluate(t[n], state[n], work, k0, values[n, 0])
            _check(np.allclose(work[-1], aux[n], rtol=1e-9, atol=1e-9), n,
                   "the recorded forces, torques and activations")
            if n == n_steps:
                break
            step = _rk4_stages(evaluate, t[n], state[n], h, k0, values[n], work)
            c = landing_in_step(t[n], h, state[n], step, packed, r, kin0, kin1) if locate else -1
            if c >= 0:  # the simulator split this step at the landing: so does the replay
                step, integral = _landing_parts(packed, evaluate, controls, c, t[n], state[n],
                                                h, step, k0, values[n, 0], work)
                values[n, 1:] = (integral - values[n, 0] / 6.0) * 6.0 / 5.0
            _check(_same_state(step, state[n + 1]), n, "the next stored state")
    finally:
        model.anchors[:] = saved
    return h, values


def _same_state(a, b) -> bool:
    return bool(np.allclose(a, b, rtol=1e-9, atol=1e-12))


def _rk4_stages(evaluate, t, y, h, k0, out, work):
    """One RK4 step from (t, y) whose first derivative is k0: the stages' values into out
    (4, n_out; out[0] is left as it is), returns the step's end state."""
    k = np.zeros((4, N_STATE))
    k[0] = k0
    tmp = np.zeros(N_STATE)
    for s, c in enumerate((0.5, 0.5, 1.0), start=1):
        np.add(y, c * h * k[s - 1], out=tmp)
        evaluate(t + c * h, tmp, work, k[s], out[s])
    return y + h / 6.0 * (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3])


def _landing_parts(packed, evaluate, controls, c, t, y, h, y_plain, k0, v0, work):
    """A step the simulator split at point c's landing (highjump.runtime.landing), replayed:
    (end state, the values' integral over the step / h). y_plain: the unsplit step's end; k0
    and v0: the right-hand side and the values at its start."""
    anchors = packed.anchors
    before = anchors.copy()
    _, tau = landing_step(t, y, y_plain.copy(), h, c, packed, controls, new_work_arrays(),
                          _stages_at(k0), np.zeros(N_AUX),
                          np.zeros(max(len(eom.PRESCRIBED), 1)), np.zeros(8))
    landed = anchors.copy()
    stage = np.zeros((4, len(v0)))
    anchors[:] = before
    stage[0] = v0
    mid = _rk4_stages(evaluate, t, y, tau, k0, stage, work)
    integral = tau * (RK4_WEIGHTS @ stage)
    anchors[:] = landed
    k = np.zeros(N_STATE)
    evaluate(t + tau, mid, work, k, stage[0])
    end = _rk4_stages(evaluate, t + tau, mid, h - tau, k, stage, work)
    integral += (h - tau) * (RK4_WEIGHTS @ stage)
    return end, integral / h


def _stages_at(k0):
    """RK4 stage arrays whose first holds k0, the right-hand side at the step's start, as
    landing_step takes them."""
    stages = Stages(N_STATE).arrays()
    stages[0][:] = k0
    return stages


def integrate(h: float, values: np.ndarray, quadrature: str = "rk4") -> np.ndarray:
    """The time integrals of stage_values' columns: RK4 weights, or the trapezoid rule on
    the stored states only (for comparison)."""
    if quadrature == "rk4":
        return h * np.einsum("s,nsp->p", RK4_WEIGHTS, values[:-1])
    return 0.5 * h * (values[:-1, 0] + values[1:, 0]).sum(axis=0)


def _check(ok: bool, n: int, what: str) -> None:
    if not ok:
        raise ValueError(f"stage quadrature (energy budget, rotation sources): replaying step "
                         f"{n} does not give back {what}; the "
                         "simulation's step or contact bookkeeping changed (update "
                         "highjump.checks.energy.replay_anchors)")

