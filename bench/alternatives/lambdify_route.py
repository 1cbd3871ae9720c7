"""The takeoff model as a user would otherwise write it: SymPy `lambdify` + `solve_ivp`.

The mass matrix M(q, r, p) and forcing F(q, u, r, p, inputs) come from the project's own
derivation (derive.model.derive, the "full" variant) and are turned into Python by
`sympy.lambdify` (modules "math", cse=True by default: on lists of Python floats that is about
twice as fast per call as modules "numpy", and cse=True is both quicker to lambdify and about
fifteen times quicker to evaluate than cse=False). The toe and heel kinematics and the
whole-body outputs (mass centre for the peak height) are lambdified from the same derivation.
Everything else is the project's own code called from Python, in the order of
highjump.runtime.dynamics.rhs: prescribed elbow and free knee, activations (and the activation
effect, if on), torque generators, joint torques (and the joint-torque effects), contact
forces, wobbling forces; then M udot = F by numpy.linalg.solve.

Step-wise logic. The runtime holds the contact anchors fixed over each 0.4 ms RK4 step and
updates them after it (highjump.physics.forces.update_anchors), then applies the takeoff rule
(highjump.runtime.simulation._integrate). This route keeps that logic exactly: the contact is
integrated as a loop of short `solve_ivp` calls over windows of the simulator's step (0.4 ms by
default), no dense output; between windows the anchors are updated by the project's
`update_anchors` from the lambdified toe and heel kinematics, and the depth bound and the
takeoff rule (both points out of the ground and neither moving down) are checked. The anchors
are therefore the same piecewise-constant parameter as in the runtime and only the integrator
differs: the route and the runtime integrate the same discrete-anchor model (but for the
runtime's split of a step in which a point lands, session 22: inside the route's window the
force law anchors that point where it crossed the ground), which is what makes the
reproduction check meaningful. Each window's `solve_ivp` starts with `first_step` set
to the last full step of the window before, so an explicit method does not pay the initial
step selection again; implicit methods (Radau, LSODA once stiff) do pay for a new
finite-difference Jacobian and a restart at low order in every window: that is the price of
the step-wise anchor logic with `solve_ivp`. (Rejected alternatives: anchors updated after
every accepted step of one long integration change the anchor cadence with the tolerance,
hence the model; touchdown/lift-off events cannot express the anchor being dragged while a
point slides.)

What it costs: at loose tolerances RK45 is held by the window (no step longer than a window,
plus the first evaluation solve_ivp makes in each call), so its cost hardly depends on rtol
there; LSODA restarts at order one in every window; Radau spends most of its evaluations on
the finite-difference Jacobian (48 states) each window needs.

Accuracy. Each solve_ivp method runs at rtol from the list TOLERANCES with atol = rtol *
ATOL_PER_RTOL against its own reference (REFERENCE_RTOLS); the method is timed at the loosest
tolerance whose peak height, and that of the next tighter one, is within 1 mm of the
reference. The project's runtime is timed at its default step and its error reported
against its own run at FINE_STEP_S (where the anchors are updated at the finer step).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import sympy as sm
from numba import njit
from scipy.integrate import solve_ivp

from bench.alternatives.common import jsonable, load_subject
from bench.timing import median_time
from highjump.generated import effect_terms
from highjump.generated import full as eom
from highjump.physics import forces, prescribed
from highjump.physics.activation import activation_levels
from highjump.physics.torque_generators import generator_torques, joint_torques
from highjump.runtime.dynamics import rhs as project_rhs
from highjump.runtime.simulation import Simulator

N_GEN = 10
TORQUE_JOINTS = ("ankle", "knee", "hip", "shoulder", "free_hip")
METHODS = ("RK45", "LSODA", "Radau")
# rtol scanned, loosest first; atol = rtol * ATOL_PER_RTOL (wobbling displacements are mm)
TOLERANCES = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
ATOL_PER_RTOL = 1e-2
# each method's reference: the first of these that reaches takeoff. Tighter ones stall or fail
# on the kinks of the force laws (Coulomb clip, slack/taut generators, their iterative solve):
# RK45 at 1e-9 took 1.9 million evaluations, LSODA at 1e-9 and Radau at 1e-6 and 1e-5 stopped
# with "step size less than spacing between numbers" (starting guess, this machine)
REFERENCE_RTOLS = {"RK45": (1e-7, 3e-7), "LSODA": (1e-7, 3e-7), "Radau": (3e-6, 1e-6, 3e-5)}
PEAK_TOLERANCE_M = 1e-3
FINE_STEP_S = 2.5e-5
MATCH_PATH = "results/match/summary.json"


# ---- the lambdified model ---------------------------------------------------------------

@dataclass
class LambdifiedModel:
    """The derived equations as Python functions of (q, u, r, p[, inputs]) lists."""

    names: dict            # slot -> tuple of symbol names (q, u, r, p, inputs)
    mass_forcing: object   # (q, u, r, p, inputs) -> [M upper triangle row-major..., F...]
    contact_kinematics: object  # (q, u, r, p) -> toe x, y, vx, vy, heel x, y, vx, vy
    body_outputs: object   # (q, u, r, p) -> body_labels
    body_labels: tuple
    derive_s: float
    lambdify_s: float
    modules: str
    cse: bool


def lambdify_model(modules: str = "math", cse: bool = True) -> LambdifiedModel:
    """Derive the full model (derive.model) and lambdify its M, F and outputs."""
    from derive.model import derive
    from derive.variants import FULL

    start = time.perf_counter()
    sym = derive(FULL)
    derived = time.perf_counter()
    args = [sym.q, sym.u, sym.prescribed, sym.parameters, sym.inputs]
    n = len(sym.q)
    rows, cols = np.triu_indices(n)
    exprs = [sym.mass_matrix[i, j] for i, j in zip(rows, cols, strict=True)]
    exprs += list(sym.forcing)
    mass_forcing = sm.lambdify(args, exprs, modules=modules, cse=cse)
    kin_items = sym.outputs["contact_kinematics"]
    body_items = sym.outputs["body_outputs"]
    contact = sm.lambdify(args[:4], [e for _, e in kin_items], modules=modules, cse=cse)
    body = sm.lambdify(args[:4], [e for _, e in body_items], modules=modules, cse=cse)
    done = time.perf_counter()
    names = {slot: tuple(s.name for s in syms)
             for slot, syms in zip(("q", "u", "r", "p", "inputs"), args, strict=True)}
    if tuple(lbl for lbl, _ in kin_items)[:4] != ("toe_x", "toe_y", "toe_vx", "toe_vy"):
        raise ValueError("unexpected contact kinematics order")
    return LambdifiedModel(names, mass_forcing, contact, body,
                           tuple(lbl for lbl, _ in body_items), derived - start,
                           done - derived, modules, cse)


# ---- the right-hand side ----------------------------------------------------------------

class LambdifyRHS:
    """f(t, y) of the full model on the runtime's state layout
    y = [q, u, theta_cc (10), activation states (10)], from the lambdified M and F and the
    project's force laws. `anchors` (toe, heel; NaN before landing) is the caller's to update.
    """

    def __init__(self, lam: LambdifiedModel, model, controls):
        q_names, in_names = lam.names["q"], lam.names["inputs"]
        if tuple(lam.names["p"]) != tuple(eom.PARAMETERS):
            raise ValueError("the derived parameters are not in the packed model's order")
        self.lam = lam
        self.nq = nq = len(q_names)
        self.joint_q = np.array([q_names.index(f"theta_{j}") for j in TORQUE_JOINTS])
        segs = [n[len("wobble_"):-2] for n in q_names if n.startswith("wobble_")
                and n.endswith("_x")]
        self.wobble = [(q_names.index(f"wobble_{s}_{a}"), in_names.index(f"force_wobble_{s}_{a}"),
                        w) for w, s in enumerate(segs) for a in ("x", "y")]
        if [in_names.index(f"torque_{j}") for j in TORQUE_JOINTS] != list(range(5)):
            raise ValueError("torque inputs are not the first five")  # joint_torques writes 5
        self.c0 = in_names.index("force_toe_x")
        if in_names[self.c0:self.c0 + 4] != ("force_toe_x", "force_toe_y", "force_heel_x",
                                            "force_heel_y"):
            raise ValueError("contact inputs out of order")
        packed = model.packed()
        self.p = model.p.tolist()
        self.gen, self.cc_damping = packed.gen, packed.cc_damping
        self.contact, self.wobble_par = packed.contact, packed.wobble
        self.pp = (packed.pp_breaks, packed.pp_coefs, packed.pp_n)
        self.switches, self.params = packed.effect_switches, packed.effect_params
        self.gravity = model.gravity
        self.controls = np.ascontiguousarray(controls, dtype=np.float64)
        self.anchors = np.full(2, np.nan)
        self.a0 = 2 * nq + N_GEN
        self.n_state = 2 * nq + 2 * N_GEN
        self.r = np.zeros(len(lam.names["r"]))
        self.inputs = np.zeros(len(in_names))
        self.excitation, self.act = np.zeros(N_GEN), np.zeros(N_GEN)
        self.torque, self.damper = np.zeros(N_GEN), np.zeros(N_GEN)
        self.triu = np.triu_indices(nq)
        self.n_tri = self.triu[0].size
        self.calls = 0

    def prescribed_at(self, t: float) -> np.ndarray:
        prescribed.evaluate_all(*self.pp, t, self.r)
        return self.r

    def kinematics(self, t: float, y: np.ndarray) -> np.ndarray:
        """Toe and heel (x, y, vx, vy) at (t, y), lambdified."""
        nq = self.nq
        r = self.prescribed_at(t).tolist()
        return np.array(self.lam.contact_kinematics(y[:nq].tolist(), y[nq:2 * nq].tolist(), r,
                                                    self.p))

    def body(self, t: float, y: np.ndarray) -> dict:
        nq = self.nq
        r = self.prescribed_at(t).tolist()
        values = self.lam.body_outputs(y[:nq].tolist(), y[nq:2 * nq].tolist(), r, self.p)
        return dict(zip(self.lam.body_labels, values, strict=True))

    def mass_forcing(self, t: float, y: np.ndarray, inputs: np.ndarray):
        """(M, F) at (t, y) for the given inputs, lambdified."""
        nq = self.nq
        r = self.prescribed_at(t).tolist()
        vals = np.array(self.lam.mass_forcing(y[:nq].tolist(), y[nq:2 * nq].tolist(), r,
                                              self.p, inputs.tolist()))
        M = np.empty((nq, nq))
        M[self.triu] = vals[:self.n_tri]
        M[self.triu[1], self.triu[0]] = vals[:self.n_tri]
        return M, vals[self.n_tri:]

    def __call__(self, t, y):
        self.calls += 1
        nq, a0 = self.nq, self.a0
        y = np.ascontiguousarray(y, dtype=np.float64)
        dy = np.empty(self.n_state)
        r, inputs, act = self.r, self.inputs, self.act
        prescribed.evaluate_all(*self.pp, t, r)
        activation_levels(t, self.controls, self.excitation)
        act_rate = np.empty(N_GEN)
        effect_terms.activations(self.excitation, y[a0:], self.switches, self.params, act,
                                 act_rate)
        theta_j = y[self.joint_q]
        omega_j = y[nq + self.joint_q]
        cc_rate = np.empty(N_GEN)
        generator_torques(t, act, theta_j, omega_j, y[2 * nq:a0], self.gen, self.cc_damping,
                          self.torque, cc_rate, self.damper)
        joint_torques(self.torque, inputs[:5])
        effect_terms.add_joint_torques(t, theta_j, self.torque, self.switches, self.params,
                                       inputs[:5])

        ql, ul, rl = y[:nq].tolist(), y[nq:2 * nq].tolist(), r.tolist()
        kin = np.array(self.lam.contact_kinematics(ql, ul, rl, self.p))
        forces.contact_forces(kin, self.anchors, self.contact, inputs[self.c0:self.c0 + 4])
        wob = self.wobble_par
        for k, slot, w in self.wobble:
            inputs[slot] = forces.wobbling_force(ql[k], ul[k], wob[w, forces.WOB_K],
                                                 wob[w, forces.WOB_K3], wob[w, forces.WOB_C])

        vals = np.array(self.lam.mass_forcing(ql, ul, rl, self.p, inputs.tolist()))
        M = np.empty((nq, nq))
        M[self.triu] = vals[:self.n_tri]
        M[self.triu[1], self.triu[0]] = vals[:self.n_tri]
        dy[:nq] = y[nq:2 * nq]
        dy[nq:2 * nq] = np.linalg.solve(M, vals[self.n_tri:])
        dy[2 * nq:a0] = cc_rate
        dy[a0:] = act_rate
        return dy


# ---- one takeoff through solve_ivp ------------------------------------------------------

@dataclass
class RouteResult:
    ok: bool
    status: str
    contact_time_s: float = math.nan
    peak_height_m: float = math.nan
    rhs_evaluations: int = 0
    steps: int = 0      # accepted solve_ivp steps
    windows: int = 0    # solve_ivp calls (anchor updates)
    state: np.ndarray | None = field(default=None, repr=False)


class LambdifyRoute:
    """Takeoffs of one simulator's model (touchdown, athlete, step) through lambdify and
    solve_ivp; see the module docstring for the window loop."""

    def __init__(self, simulator, lam: LambdifiedModel | None = None):
        self.sim = simulator
        self.lam = lam if lam is not None else lambdify_model()
        self.rhs = LambdifyRHS(self.lam, simulator.model, np.zeros(55))
        self.window_s = simulator.step_s
        self.max_depth_m = simulator.max_depth_m
        self.max_windows = simulator.hist_y.shape[0] - 1  # the simulator's time limit

    def run(self, controls, method: str = "RK45", rtol: float = 1e-6,
            atol: float | None = None) -> RouteResult:
        atol = rtol * ATOL_PER_RTOL if atol is None else atol
        controls = self.sim.feasible_controls(np.asarray(controls, dtype=np.float64))
        rhs = self.rhs
        rhs.controls = controls
        rhs.calls = 0
        y = self.sim.initial_state(controls)
        rhs.anchors[:] = np.nan
        rhs.anchors[1] = rhs.kinematics(0.0, y)[4]  # the heel touches down at t = 0
        h = self.window_s
        first = None
        f = np.empty(4)
        steps = 0

        def fail(status, n):
            return RouteResult(False, status, n * h, rhs_evaluations=rhs.calls, steps=steps,
                               windows=n)

        for n in range(self.max_windows):
            t0, t1 = n * h, (n + 1) * h
            try:
                sol = solve_ivp(rhs, (t0, t1), y, method=method, rtol=rtol, atol=atol,
                                first_step=None if first is None else min(first, t1 - t0))
            except np.linalg.LinAlgError:
                return fail("singular mass matrix", n + 1)
            if sol.status != 0:
                return fail(f"solve_ivp: {sol.message}", n + 1)
            y = sol.y[:, -1].copy()
            taken = np.diff(sol.t)
            steps += taken.size
            first = float(taken[-2] if taken.size > 1 else taken[-1])
            if not np.all(np.isfinite(y)):
                return fail("state became non-finite (NaN or inf)", n + 1)
            kin = rhs.kinematics(t1, y)
            if kin[1] < -self.max_depth_m or kin[5] < -self.max_depth_m:
                return fail("a foot point penetrated the ground beyond the depth bound", n + 1)
            in_ground = forces.update_anchors(kin, rhs.anchors, rhs.contact, f)
            if not in_ground and kin[3] >= 0.0 and kin[7] >= 0.0:
                body = rhs.body(t1, y)
                peak = body["com_y"] + max(body["com_vy"], 0.0) ** 2 / (2 * rhs.gravity)
                return RouteResult(True, "takeoff", t1, float(peak), rhs.calls, steps, n + 1,
                                   y)
        return fail("no takeoff within the time limit", self.max_windows)


# ---- measurements -----------------------------------------------------------------------

@njit(cache=True)
def _project_rhs_loop(n, y, dy, model, controls, work):
    for i in range(n):
        project_rhs(1e-3 * (i % 100), y, dy, model, controls, work)


def _project_rhs_us(sim, controls, y, repeats) -> float:
    dy = np.zeros_like(y)
    model, work = sim.model.packed(), sim.work.arrays()
    n = 20000
    _project_rhs_loop(10, y.copy(), dy, model, controls, work)
    return median_time(lambda: _project_rhs_loop(n, y.copy(), dy, model, controls, work),
                       repeats) / n * 1e6


def fine_simulator(sim, step_s: float = FINE_STEP_S):
    """A Simulator of the same model and touchdown at another step (shares sim.model)."""
    return Simulator(sim.model, sim.touchdown, step_s=step_s, max_depth_m=sim.max_depth_m,
                     athlete=sim.athlete)


def reference_run(route: LambdifyRoute, controls, method: str):
    """(rtol, result) of the method's own tight-tolerance run: the first of its
    REFERENCE_RTOLS that reaches takeoff (Radau, and LSODA at its tightest, can stop with
    "step size less than spacing between numbers" near lift-off)."""
    res = None
    for rtol in REFERENCE_RTOLS.get(method, (1e-7,)):
        res = route.run(controls, method, rtol)
        if res.ok:
            return rtol, res
    return rtol, res


def reproduction(route: LambdifyRoute, controls, method: str = "RK45") -> dict:
    """The route (at its reference tolerance) against the project's runtime at the same step:
    the same discrete-anchor model, two integrators."""
    rtol, ours = reference_run(route, controls, method)
    theirs = route.sim.run(controls, keep_histories=False)
    fine = fine_simulator(route.sim).run(controls, keep_histories=False)
    return {
        "reproduction_method": method, "reproduction_rtol": rtol,
        "route_ok": ours.ok, "route_status": ours.status,
        "route_peak_height_m": ours.peak_height_m,
        "route_contact_time_s": ours.contact_time_s,
        "project_peak_height_m": theirs.peak_height_m,
        "project_contact_time_s": theirs.contact_time_s,
        "project_fine_step_s": FINE_STEP_S,
        "project_fine_step_peak_height_m": fine.peak_height_m,
        "project_fine_step_contact_time_s": fine.contact_time_s,
        "peak_height_difference_mm": (ours.peak_height_m - theirs.peak_height_m) * 1e3,
        "contact_time_difference_ms": (ours.contact_time_s - theirs.contact_time_s) * 1e3,
    }


def tolerance_scan(route: LambdifyRoute, controls, method: str, tolerances=TOLERANCES,
                   reference=None, log=print) -> dict:
    """Peak height at each rtol (loosest first) against the method's own reference run; the
    chosen rtol is the loosest within PEAK_TOLERANCE_M whose next tighter rtol is too (so a
    lucky cancellation at a loose tolerance is not taken). Failed runs are recorded."""
    ref_rtol, ref = reference if reference is not None else reference_run(route, controls,
                                                                           method)
    out = {"reference_rtol": ref_rtol, "reference_status": ref.status,
           "reference_peak_height_m": ref.peak_height_m,
           "reference_contact_time_s": ref.contact_time_s,
           "reference_rhs_evaluations": ref.rhs_evaluations, "chosen_rtol": None,
           "chosen": None, "rows": []}
    if not ref.ok:
        return out
    rows: dict = {}

    def row(tol):
        if tol not in rows:
            start = time.perf_counter()
            res = route.run(controls, method, tol)
            elapsed = time.perf_counter() - start
            err = abs(res.peak_height_m - ref.peak_height_m) if res.ok else math.inf
            rows[tol] = {"rtol": tol, "atol": tol * ATOL_PER_RTOL, "ok": res.ok,
                         "status": res.status, "peak_error_mm": err * 1e3,
                         "contact_time_difference_ms":
                             (res.contact_time_s - ref.contact_time_s) * 1e3,
                         "rhs_evaluations": res.rhs_evaluations, "steps": res.steps,
                         "takeoff_s": elapsed}
            log(f"  {method:6s} rtol {tol:.0e}: peak error {err * 1e3:8.4f} mm, "
                f"{res.rhs_evaluations:7d} rhs, {elapsed:7.2f} s ({res.status})")
        return rows[tol]

    def passes(tol):
        return row(tol)["peak_error_mm"] < PEAK_TOLERANCE_M * 1e3

    order = sorted(tolerances, reverse=True)
    for i, tol in enumerate(order):
        if passes(tol) and (i + 1 == len(order) or passes(order[i + 1])):
            out["chosen_rtol"], out["chosen"] = tol, rows[tol]
            break
    out["rows"] = [rows[t] for t in order if t in rows]
    return out


def run(simulator, controls, repeats: int = 3, methods=METHODS, lam=None,
        log=print) -> dict:
    """JSON-able figures of the lambdify/solve_ivp route against the project's runtime."""
    controls = np.asarray(controls, dtype=np.float64)
    lam = lam if lam is not None else lambdify_model()
    route = LambdifyRoute(simulator, lam)
    log(f"derive {lam.derive_s:.1f} s, lambdify ({lam.modules}, cse={lam.cse}) "
        f"{lam.lambdify_s:.2f} s")
    figures: dict = {"derive_s": lam.derive_s, "lambdify_s": lam.lambdify_s,
                     "lambdify_modules": lam.modules, "lambdify_cse": lam.cse,
                     "window_s": route.window_s, "atol_per_rtol": ATOL_PER_RTOL,
                     "peak_tolerance_mm": PEAK_TOLERANCE_M * 1e3}

    # per right-hand side
    feasible = simulator.feasible_controls(controls)
    y0 = simulator.initial_state(feasible)
    rhs = route.rhs
    rhs.controls = feasible
    rhs.anchors[:] = [np.nan, rhs.kinematics(0.0, y0)[4]]
    n_calls = 2000
    times = [1e-3 * (i % 100) for i in range(n_calls)]
    rhs(0.0, y0)
    figures["lambdify_rhs_us"] = median_time(
        lambda: [rhs(t, y0) for t in times], repeats) / n_calls * 1e6
    inputs = np.zeros(len(lam.names["inputs"]))
    figures["lambdify_mass_forcing_us"] = median_time(
        lambda: [rhs.mass_forcing(t, y0, inputs) for t in times], repeats) / n_calls * 1e6
    figures["project_rhs_us"] = _project_rhs_us(simulator, feasible, y0, repeats)
    figures["rhs_cost_ratio"] = figures["lambdify_rhs_us"] / figures["project_rhs_us"]
    log(f"rhs: lambdify {figures['lambdify_rhs_us']:.1f} us (M and F alone "
        f"{figures['lambdify_mass_forcing_us']:.1f} us), project "
        f"{figures['project_rhs_us']:.2f} us")

    # the project's runtime at its default step, against its own fine step
    proj = simulator.run(controls, keep_histories=False)
    fine = fine_simulator(simulator).run(controls, keep_histories=False)
    n_sims = 20
    t_proj = median_time(lambda: [simulator.run(controls, keep_histories=False)
                                  for _ in range(n_sims)], repeats) / n_sims
    figures.update({
        "project_step_s": simulator.step_s, "project_fine_step_s": FINE_STEP_S,
        "project_peak_height_m": proj.peak_height_m,
        "project_contact_time_s": proj.contact_time_s,
        "project_peak_error_mm": abs(proj.peak_height_m - fine.peak_height_m) * 1e3,
        "project_takeoff_ms": t_proj * 1e3, "project_takeoffs_per_s": 1.0 / t_proj})
    log(f"project: {1 / t_proj:.0f} takeoffs/s at {simulator.step_s * 1e3:.2f} ms, peak "
        f"{proj.peak_height_m:.4f} m, error vs {FINE_STEP_S * 1e3:.3f} ms step "
        f"{figures['project_peak_error_mm']:.3f} mm")

    scans = {}
    for method in methods:
        ref_rtol, ref = reference_run(route, controls, method)
        log(f"{method}: reference rtol {ref_rtol:.0e}: {ref.status}, peak "
            f"{ref.peak_height_m:.5f} m, {ref.rhs_evaluations} rhs")
        key = method.lower()
        figures.update({
            f"{key}_reference_rtol": ref_rtol,
            f"{key}_reference_peak_height_m": ref.peak_height_m,
            f"{key}_reference_contact_time_s": ref.contact_time_s,
            f"{key}_reference_vs_project_peak_mm":
                (ref.peak_height_m - proj.peak_height_m) * 1e3,
            f"{key}_reference_vs_project_contact_ms":
                (ref.contact_time_s - proj.contact_time_s) * 1e3})
        log(f"reproduction ({method} at its reference): peak {ref.peak_height_m:.5f} m "
            f"({figures[f'{key}_reference_vs_project_peak_mm']:+.4f} mm against the project), "
            f"contact {ref.contact_time_s:.4f} s "
            f"({figures[f'{key}_reference_vs_project_contact_ms']:+.1f} ms)")
        scan = tolerance_scan(route, controls, method, reference=(ref_rtol, ref), log=log)
        scans[method] = scan
        figures[f"{key}_rtol"] = scan["chosen_rtol"]
        if scan["chosen_rtol"] is None:
            log(f"{method}: no tolerance within {PEAK_TOLERANCE_M * 1e3:g} mm")
            continue
        rtol = scan["chosen_rtol"]
        chosen = scan["chosen"]
        t_run = median_time(lambda m=method, r=rtol: route.run(controls, m, r), repeats)
        figures.update({
            f"{key}_atol": rtol * ATOL_PER_RTOL,
            f"{key}_peak_error_mm": chosen["peak_error_mm"],
            f"{key}_rhs_evaluations": chosen["rhs_evaluations"], f"{key}_steps": chosen["steps"],
            f"{key}_takeoff_ms": t_run * 1e3, f"{key}_takeoffs_per_s": 1.0 / t_run,
            f"project_speedup_vs_{key}": t_run / t_proj})
        log(f"{method}: rtol {rtol:.0e}, {1 / t_run:.3f} takeoffs/s "
            f"({chosen['rhs_evaluations']} rhs); the project is x{t_run / t_proj:.0f} faster")
    figures["scans"] = scans
    return figures


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.alternatives.lambdify_route",
                                     description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", help="write the figures to this JSON file")
    parser.add_argument("--repeats", type=int, default=3, help="timing repeats (median)")
    parser.add_argument("--methods", default=",".join(METHODS),
                        help="solve_ivp methods, comma-separated (default %(default)s)")
    parser.add_argument("--match", default=MATCH_PATH,
                        help="the matched model of this match summary when it exists "
                        "(default %(default)s); otherwise the starting guess")
    parser.add_argument("--starting-guess", action="store_true",
                        help="the shipped athlete and starting guess even if a match exists")
    parser.add_argument("--modules", default="math", choices=("math", "numpy"),
                        help="lambdify modules (default %(default)s)")
    parser.add_argument("--no-cse", action="store_true", help="lambdify with cse=False")
    parser.add_argument("--reproduce", action="store_true",
                        help="only the reproduction check (starting guess and, if there is "
                        "one, the matched model) and exit")
    args = parser.parse_args(argv)
    lam = lambdify_model(args.modules, not args.no_cse)
    if args.reproduce:
        out = {}
        for label, match in (("starting_guess", None), ("matched_model", args.match)):
            sim, controls, what = load_subject(match)
            if label == "matched_model" and what != "matched model":
                continue
            out[label] = rep = reproduction(LambdifyRoute(sim, lam), controls)
            print(f"{what}: route peak {rep['route_peak_height_m']:.4f} m, contact "
                  f"{rep['route_contact_time_s']:.4f} s; project {rep['project_peak_height_m']:.4f}"
                  f" m, {rep['project_contact_time_s']:.4f} s: difference "
                  f"{rep['peak_height_difference_mm']:+.3f} mm, "
                  f"{rep['contact_time_difference_ms']:+.1f} ms")
    else:
        sim, controls, what = load_subject(None if args.starting_guess else args.match)
        print(f"model: {what}")
        out = run(sim, controls, args.repeats, tuple(m for m in args.methods.split(",") if m),
                  lam)
        out["model"] = what
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(out, indent=1, default=jsonable))


if __name__ == "__main__":
    main()
