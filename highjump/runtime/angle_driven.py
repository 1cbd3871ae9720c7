"""The angle-driven model (Wilson et al. 2006): every joint angle prescribed, the foot's
position and angle and the wobbling masses free, the same contact law and wobbling forces.

It asks whether the recorded joint motion, fed through the model's passive mechanics (inertia,
wobbling masses, foot-ground contact), gives the recorded mass-centre motion and angular
momentum; no torque generator or activation takes part. Equations: highjump.generated.
angle_driven (`make derive`); fixed-step RK4 at the matched simulator's step, a step in which
a foot point lands split at the landing, and its takeoff rule (highjump.runtime.simulation).
A run that fails returns a flagged result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.interpolate import PPoly

from highjump.generated import angle_driven as ad
from highjump.generated import full
from highjump.physics import forces, prescribed
from highjump.physics.prescribed import PrescribedMotion
from highjump.runtime.landing import landing_point
from highjump.runtime.simulation import (
    DEFAULT_MAX_DEPTH_M,
    DEFAULT_MAX_TIME_S,
    DEFAULT_STEP_S,
)
from highjump.runtime.takeoff import (
    LIFTOFF_ITERATIONS,
    NO_TAKEOFF,
    NOT_FINITE,
    NOT_POSITIVE_DEFINITE,
    STATUS,
    TAKEOFF,
    TOO_DEEP,
    confirmation_steps,
    liftoff_newton,
)
from highjump.runtime.touchdown import place_at_touchdown

JOINTS = ad.PRESCRIBED_JOINTS
NQ = len(ad.COORDINATES)
_WOBBLE_Q = np.array([ad.COORDINATES.index(f"wobble_{s}_x") for s in ad.WOBBLING_SEGMENTS],
                     dtype=np.int64)
_CONTACT_IN = ad.INPUTS.index("force_toe_x")
_WOBBLE_IN = ad.INPUTS.index(f"force_wobble_{ad.WOBBLING_SEGMENTS[0]}_x")
_BODY = {name: i for i, name in enumerate(ad.BODY_OUTPUTS)}
# contact parameters that give no force at any depth (flight; backward integration)
NO_CONTACT = np.zeros(len(forces.CONTACT_PARAMETERS))
NO_CONTACT[forces.D_STIFF] = 1.0


@njit(cache=True)
def rhs(t, y, dy, p, contact, wobble, anchors, breaks, coefs, n_pieces, work):
    """dy = f(t, y); False when the mass matrix is not positive definite."""
    M, F, r, inputs, kin = work
    q, u = y[:NQ], y[NQ:]
    prescribed.evaluate_all(breaks, coefs, n_pieces, t, r)
    ad.contact_kinematics(q, u, r, p, kin)
    forces.contact_forces(kin, anchors, contact, inputs[_CONTACT_IN:_CONTACT_IN + 4])
    forces.wobbling_forces(q, u, _WOBBLE_Q, wobble, inputs, _WOBBLE_IN)
    ad.mass_matrix_forcing(q, u, r, p, inputs, M, F)
    for i in range(NQ):
        dy[i] = u[i]
    return ad.solve_mass_matrix(M, F, dy[NQ:])


@njit(cache=True)
def _rk4(t, y, h, p, contact, wobble, anchors, breaks, coefs, n_pieces, work, stages,
         force_out):
    """One RK4 step of rhs from (t, y) by h, in place; force_out gets the contact forces at
    (t, y). False if a stage failed."""
    k1, k2, k3, k4, tmp = stages
    n_state = y.shape[0]
    ok = rhs(t, y, k1, p, contact, wobble, anchors, breaks, coefs, n_pieces, work)
    force_out[:] = work[3][_CONTACT_IN:_CONTACT_IN + 4]
    for i in range(n_state):
        tmp[i] = y[i] + 0.5 * h * k1[i]
    ok &= rhs(t + 0.5 * h, tmp, k2, p, contact, wobble, anchors, breaks, coefs, n_pieces,
              work)
    for i in range(n_state):
        tmp[i] = y[i] + 0.5 * h * k2[i]
    ok &= rhs(t + 0.5 * h, tmp, k3, p, contact, wobble, anchors, breaks, coefs, n_pieces,
              work)
    for i in range(n_state):
        tmp[i] = y[i] + h * k3[i]
    ok &= rhs(t + h, tmp, k4, p, contact, wobble, anchors, breaks, coefs, n_pieces, work)
    for i in range(n_state):
        y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return ok


@njit(cache=True)
def _landing_step(t, y_start, y, dt, c, p, contact, wobble, anchors, breaks, coefs, n_pieces,
                  work, stages, scratch):
    """The step in which foot point c lands, split at the landing
    (highjump.runtime.landing.landing_step, whose search this repeats on this model's
    right-hand side), into y. False if a stage failed."""
    r, kin = work[2], work[4]
    force = np.empty(4)
    prescribed.evaluate_all(breaks, coefs, n_pieces, t, r)
    ad.contact_kinematics(y_start[:NQ], y_start[NQ:], r, p, scratch)
    h0 = scratch[4 * c + 1]
    prescribed.evaluate_all(breaks, coefs, n_pieces, t + dt, r)
    ad.contact_kinematics(y[:NQ], y[NQ:], r, p, scratch)
    lo, hi = 0.0, dt
    tau = dt * h0 / (h0 - scratch[4 * c + 1])
    tau_state = dt
    ok = True
    for _ in range(LIFTOFF_ITERATIONS):
        if not lo < tau < hi:
            tau = 0.5 * (lo + hi)
        y[:] = y_start
        ok = _rk4(t, y, tau, p, contact, wobble, anchors, breaks, coefs, n_pieces, work, stages,
                  force)
        tau_state = tau
        prescribed.evaluate_all(breaks, coefs, n_pieces, t + tau, r)
        ad.contact_kinematics(y[:NQ], y[NQ:], r, p, scratch)
        tau, lo, hi, done = liftoff_newton(tau, -scratch[4 * c + 1], -scratch[4 * c + 3], lo,
                                           hi)
        if done or not ok:
            break
    anchors[c] = scratch[4 * c]
    ok &= _rk4(t + tau_state, y, dt - tau_state, p, contact, wobble, anchors, breaks, coefs,
               n_pieces, work, stages, force)
    prescribed.evaluate_all(breaks, coefs, n_pieces, t + dt, r)
    ad.contact_kinematics(y[:NQ], y[NQ:], r, p, kin)
    return ok


@njit(cache=True)
def _integrate(y, t0, dt, n_max, stop_at_takeoff, p, contact, wobble, anchors, breaks, coefs,
               n_pieces, max_depth, hist_y, hist_force, hist_anchor, n_confirm):
    """RK4 from t0 by dt (negative: backwards) for up to n_max steps. Returns (status, step of
    takeoff or -1, last step). Takeoff as the torque-driven simulation's
    (highjump.runtime.simulation._step_until_takeoff): the end of the first step after which
    neither foot point is in the ground and neither moves down, once no point is back in the
    ground for n_confirm steps after it. hist_force[n] = contact forces at (t_n, y_n) (toe
    Fx, Fy, heel Fx, Fy); hist_anchor[n]: the contact anchors at the start of step n."""
    n_state = y.shape[0]
    work = (np.zeros((NQ, NQ)), np.zeros(NQ), np.zeros(breaks.shape[0] * 3),
            np.zeros(len(ad.INPUTS)), np.zeros(8))
    stages = (np.zeros(n_state), np.zeros(n_state), np.zeros(n_state), np.zeros(n_state),
              np.zeros(n_state))
    force_start = np.empty(4)  # the contact forces at the step's start (histories)
    y_start, kin_start = np.empty(n_state), np.empty(8)
    f = np.empty(4)
    kin, r = work[4], work[2]
    status, takeoff, candidate, n = NO_TAKEOFF, -1, -1, 0
    hist_y[0] = y
    while n < n_max:
        t = t0 + n * dt
        hist_anchor[n, 0], hist_anchor[n, 1] = anchors[0], anchors[1]
        y_start[:] = y
        ok = _rk4(t, y, dt, p, contact, wobble, anchors, breaks, coefs, n_pieces, work, stages,
                  force_start)
        hist_force[n] = force_start
        # a landing (a point without an anchor): the step split there, as the torque-driven
        # model's
        if ok and dt > 0.0 and (math.isnan(anchors[0]) or math.isnan(anchors[1])):
            prescribed.evaluate_all(breaks, coefs, n_pieces, t, r)
            ad.contact_kinematics(y_start[:NQ], y_start[NQ:], r, p, kin_start)
            prescribed.evaluate_all(breaks, coefs, n_pieces, t + dt, r)
            ad.contact_kinematics(y[:NQ], y[NQ:], r, p, kin)
            c = landing_point(anchors, kin_start, kin)
            if c >= 0:
                ok = _landing_step(t, y_start, y, dt, c, p, contact, wobble, anchors, breaks,
                                   coefs, n_pieces, work, stages, kin_start)
        n += 1
        hist_y[n] = y
        if not ok:
            status = NOT_POSITIVE_DEFINITE
            break
        finite = True
        for i in range(n_state):
            finite &= math.isfinite(y[i])
        if not finite:
            status = NOT_FINITE
            break
        prescribed.evaluate_all(breaks, coefs, n_pieces, t + dt, r)
        ad.contact_kinematics(y[:NQ], y[NQ:], r, p, kin)
        if kin[1] < -max_depth or kin[5] < -max_depth:
            status = TOO_DEEP
            break
        in_ground = forces.update_anchors(kin, anchors, contact, f)
        if takeoff < 0:
            if in_ground:
                candidate = -1
            elif candidate < 0 and kin[3] >= 0.0 and kin[7] >= 0.0:
                candidate = n
            if candidate >= 0 and n - candidate >= n_confirm:
                takeoff = candidate
                status = TAKEOFF
                if stop_at_takeoff:
                    break
    if takeoff < 0 and candidate >= 0:  # out until the end
        takeoff, status = candidate, TAKEOFF
    # the forces at the last state complete the histories
    hist_anchor[n, 0], hist_anchor[n, 1] = anchors[0], anchors[1]
    rhs(t0 + n * dt, y, stages[0], p, contact, wobble, anchors, breaks, coefs, n_pieces,
        work)
    hist_force[n] = work[3][_CONTACT_IN:_CONTACT_IN + 4]
    return status, takeoff, n


@dataclass
class AngleDrivenResult:
    """Takeoff values (SI; angular momentum as -H_z, forward somersault positive, as the
    torque-driven TakeoffResult) and histories from touchdown (to takeoff, or beyond when
    asked)."""

    ok: bool
    status: str
    contact_time_s: float = math.nan
    peak_height_m: float = math.nan
    takeoff_com_m: tuple = (math.nan, math.nan)
    takeoff_com_velocity_m_s: tuple = (math.nan, math.nan)
    angular_momentum_kg_m2_s: float = math.nan
    takeoff_step: int = -1
    histories: dict = field(default_factory=dict, repr=False)

    def summary(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "histories"}


class AngleDriven:
    """The angle-driven model of one athlete on one track.

    p: generated PARAMETERS of the full model by name (`full_p`, mapped by name); contact and
    wobble: highjump.runtime.model arrays (stiffness factors applied); motion: one piecewise
    quintic per joint of JOINTS, t = 0 at touchdown; touchdown: a highjump.runtime.touchdown
    dict (mass-centre velocity, trunk angle and rate at touchdown)."""

    def __init__(self, full_p, contact, wobble, motion: PrescribedMotion, touchdown: dict,
                 step_s: float = DEFAULT_STEP_S, max_time_s: float = DEFAULT_MAX_TIME_S,
                 max_depth_m: float = DEFAULT_MAX_DEPTH_M):
        if tuple(motion.joints) != JOINTS:
            raise ValueError(f"the angle-driven model needs the joints {JOINTS} in that order, "
                             f"got {tuple(motion.joints)}")
        by_name = dict(zip(full.PARAMETERS, full_p, strict=True))
        self.full_p = np.asarray(full_p, dtype=np.float64)
        self.p = np.array([by_name[n] for n in ad.PARAMETERS])
        self.gravity = by_name["g"]
        self.contact = np.array(contact, dtype=np.float64)
        self.wobble = np.ascontiguousarray(wobble, dtype=np.float64)
        self.motion = motion
        self.touchdown = touchdown
        self.step_s = step_s
        self.max_time_s = max_time_s
        self.max_depth_m = max_depth_m

    @classmethod
    def from_matched(cls, matched) -> AngleDriven:
        """The angle-driven model of a match (highjump.studies.objectives.MatchedModel): its
        athlete, stiffness factors, wobbling masses, touchdown state and step, every joint from
        the recording's smoothing splines."""
        sim = matched.simulator
        return cls.from_processed(matched.processed, sim.model, sim.step_s, sim.touchdown)

    @classmethod
    def from_processed(cls, processed, model, step_s: float = DEFAULT_STEP_S,
                       touchdown: dict | None = None) -> AngleDriven:
        """Every joint from the smoothing splines of a processed recording (the processing
        that gives the torque-driven model its elbow and free knee); `model`: the torque-driven
        ModelArrays (parameters, contact with its stiffness factors, wobbling masses);
        touchdown: None for the flight-frame estimate the match uses."""
        if touchdown is None:
            from highjump.recording.touchdown_estimate import flight_touchdown_conditions
            from highjump.runtime.touchdown import touchdown_from_tables

            touchdown = touchdown_from_tables(
                {"touchdown": flight_touchdown_conditions(processed)}, processed.name)
        return cls(model.p, model.contact, model.wobble, processed.prescribed_motion(JOINTS),
                   touchdown, step_s)

    def initial_state(self) -> np.ndarray:
        """[q, u] at touchdown: joints from the motion at t = 0; the trunk's angle and rate and
        the mass-centre velocity from the touchdown dict; heel on the ground at x = 0;
        wobbling masses at rest in their segments (as highjump.runtime.touchdown)."""
        r = self.motion.at(0.0)
        th = {j: r[3 * k] for k, j in enumerate(JOINTS)}
        om = {j: r[3 * k + 1] for k, j in enumerate(JOINTS)}
        q, u = np.zeros(NQ), np.zeros(NQ)
        i = ad.COORDINATES.index("phi_foot")
        # phi_trunk = phi_foot + ankle - knee + hip (docs/conventions.md)
        q[i] = math.pi - self.touchdown["trunk"][0] - th["ankle"] + th["knee"] - th["hip"]
        u[i] = -self.touchdown["trunk"][1] - om["ankle"] + om["knee"] - om["hip"]
        place_at_touchdown(ad, q, u, r, self.p, self.touchdown["com_velocity"])
        return np.concatenate([q, u])

    def integrate(self, y0, t0: float, dt: float, n_steps: int, contact=None,
                  stop_at_takeoff: bool = True, anchors=None):
        """(status, takeoff step, histories) of a plain integration (contact=NO_CONTACT for
        flight); the histories' "anchor" rows are the contact anchors at each step's start."""
        contact = self.contact if contact is None else contact
        anchors = np.full(2, np.nan) if anchors is None else anchors
        hist_y = np.zeros((n_steps + 1, 2 * NQ))
        hist_f = np.zeros((n_steps + 1, 4))
        hist_a = np.zeros((n_steps + 1, 2))
        m = self.motion
        status, takeoff, n = _integrate(
            np.array(y0, dtype=np.float64), t0, dt, n_steps, stop_at_takeoff, self.p,
            contact, self.wobble, anchors, m.breaks, m.coefs, m.n_pieces, self.max_depth_m,
            hist_y, hist_f, hist_a, confirmation_steps(abs(dt)))
        hist = self.histories(t0 + dt * np.arange(n + 1), hist_y[:n + 1], hist_f[:n + 1])
        hist["anchor"] = hist_a[:n + 1]
        return status, takeoff, hist

    def _lowest_point(self, t: float, y) -> tuple[float, float]:
        kin = np.zeros(8)
        ad.contact_kinematics(y[:NQ], y[NQ:], self.motion.at(t), self.p, kin)
        c = 0 if kin[1] <= kin[5] else 4
        return kin[c + 1], kin[c + 3]

    def liftoff(self, hist: dict, k: int) -> tuple[float, np.ndarray]:
        """(instant, state) at which the foot left the ground for good before the takeoff
        step k: in the last step before it that starts with a foot point in the ground, the
        RK4 sub-step from that step's start whose end has the lower point at ground level (a
        bracketed Newton iteration, as the torque-driven liftoff_state)."""
        t, states = hist["time_s"], hist["state"]
        j = k - 1
        while j >= 0 and self._lowest_point(t[j], states[j])[0] >= 0.0:
            j -= 1
        if j < 0:
            return float(t[k]), states[k].copy()
        h = self.step_s
        h0 = self._lowest_point(t[j], states[j])[0]
        h1 = self._lowest_point(t[j + 1], states[j + 1])[0]
        lo, hi, tau = 0.0, h, h * h0 / (h0 - h1)
        y, at = states[j + 1].copy(), h
        for _ in range(LIFTOFF_ITERATIONS):
            if not lo < tau < hi:
                tau = 0.5 * (lo + hi)
            _, _, sub = self.integrate(states[j], float(t[j]), tau, 1, stop_at_takeoff=False,
                                       anchors=hist["anchor"][j].copy())
            y, at = sub["state"][-1], tau
            tau, lo, hi, done = liftoff_newton(tau, *self._lowest_point(t[j] + tau, y), lo, hi)
            if done:
                break
        return float(t[j] + at), y

    def run(self, y0=None, until_s: float | None = None) -> AngleDrivenResult:
        """Touchdown to takeoff; with `until_s` (s from touchdown) integrated on past takeoff
        to that time, contact law still on (histories for sampling video frames). The takeoff
        values are at the liftoff (`liftoff`); the histories go to the takeoff step."""
        y0 = self.initial_state() if y0 is None else np.asarray(y0, dtype=np.float64)
        anchors = np.full(2, np.nan)
        kin = np.zeros(8)
        ad.contact_kinematics(y0[:NQ], y0[NQ:], self.motion.at(0.0), self.p, kin)
        anchors[1] = kin[4]  # the heel touches down at t = 0
        h = self.step_s
        status, k, hist = self.integrate(y0, 0.0, h, int(math.ceil(self.max_time_s / h)),
                                         anchors=anchors)
        if status != TAKEOFF:
            return AngleDrivenResult(False, STATUS[status],
                                     contact_time_s=float(hist["time_s"][-1]), histories=hist)
        hist = {key: v[:k + 1] for key, v in hist.items()}
        t_lift, y_lift = self.liftoff(hist, k)
        at_lift = self.histories(np.array([t_lift]), y_lift[None, :], np.zeros((1, 4)))
        if until_s is not None and until_s > k * h:
            more, _, after = self.integrate(hist["state"][-1], k * h, h,
                                            int(math.ceil(until_s / h)) - k,
                                            stop_at_takeoff=False,
                                            anchors=hist["anchor"][-1].copy())
            if more in (NOT_FINITE, NOT_POSITIVE_DEFINITE, TOO_DEEP):
                return AngleDrivenResult(False, f"after takeoff: {STATUS[more]}",
                                         contact_time_s=t_lift, histories=hist)
            hist = {key: np.concatenate([v, after[key][1:]]) for key, v in hist.items()}
        vx, vy = at_lift["com_velocity_m_s"][0]
        com = at_lift["com_m"][0]
        return AngleDrivenResult(
            True, STATUS[TAKEOFF], contact_time_s=t_lift,
            peak_height_m=float(com[1] + max(vy, 0.0) ** 2 / (2 * self.gravity)),
            takeoff_com_m=(float(com[0]), float(com[1])),
            takeoff_com_velocity_m_s=(float(vx), float(vy)),
            angular_momentum_kg_m2_s=float(at_lift["angular_momentum_kg_m2_s"][0]),
            takeoff_step=k, histories=hist)

    def histories(self, t, states, ground_forces) -> dict:
        """Named histories (SI) of states at times t."""
        body = np.zeros((len(t), len(ad.BODY_OUTPUTS)))
        for n, (tn, y) in enumerate(zip(t, states, strict=True)):
            ad.body_outputs(y[:NQ], y[NQ:], self.motion.at(tn), self.p, body[n])
        b = _BODY
        return {"time_s": np.asarray(t), "state": states,
                "com_m": body[:, [b["com_x"], b["com_y"]]],
                "com_velocity_m_s": body[:, [b["com_vx"], b["com_vy"]]],
                "angular_momentum_kg_m2_s": -body[:, b["angular_momentum_z"]],
                "kinetic_energy_j": body[:, b["kinetic_energy"]],
                "potential_energy_j": body[:, b["potential_energy"]],
                "ground_force_n": ground_forces}

    def full_state(self, y, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, u, r) of the full (torque-driven) model in the same configuration: its free
        joints take the prescribed angles and rates; for landmarks and cross-checks."""
        r = self.motion.at(t)
        slot = {n: i for i, n in enumerate(ad.PRESCRIBED)}
        q, u = np.zeros(len(full.COORDINATES)), np.zeros(len(full.COORDINATES))
        for i, name in enumerate(full.COORDINATES):
            if name in ad.COORDINATES:
                k = ad.COORDINATES.index(name)
                q[i], u[i] = y[k], y[NQ + k]
            else:  # theta_<joint>
                q[i] = r[slot[name]]
                u[i] = r[slot["omega_" + name.removeprefix("theta_")]]
        return q, u, np.array([r[slot[n]] for n in full.PRESCRIBED])


def motion_from_samples(t, theta, omega, alpha, joints=JOINTS, source="samples"):
    """Piecewise quintics through (angle, rate, acceleration) samples at times t (rows: time,
    columns: joints), each piece the quintic Hermite interpolant of its two ends."""
    t = np.asarray(t, dtype=float)
    h = np.diff(t)
    pieces = []
    for j in range(len(joints)):
        a0, a1 = theta[:-1, j], theta[1:, j]
        v0, v1 = omega[:-1, j] * h, omega[1:, j] * h
        c0, c1 = alpha[:-1, j] * h * h, alpha[1:, j] * h * h
        # quintic Hermite in s = (t - t_k) / h, coefficients of s^3, s^4, s^5
        d = a1 - a0 - v0 - 0.5 * c0
        e = v1 - v0 - c0
        f = c1 - c0
        s3 = 10 * d - 4 * e + 0.5 * f
        s4 = -15 * d + 7 * e - f
        s5 = 6 * d - 3 * e + 0.5 * f
        coef = np.stack([s5 / h**5, s4 / h**4, s3 / h**3, 0.5 * c0 / h**2, v0 / h, a0])
        pieces.append(PPoly(coef, t))
    return PrescribedMotion(pieces, tuple(joints), source=source)
