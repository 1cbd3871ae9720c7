"""Kane's-method derivation of the planar eight-segment takeoff model.

Each segment has a frame whose origin is the joint it hangs from (walking the chain from the
takeoff foot) and whose x axis points along the segment's angle in docs/conventions.md. The
segment table below says, per segment, its parent, the joint, and how the joint angle enters
the segment's absolute angle: ``phi = phi_parent + sign * theta + offset``.

Forces enter as inputs so the force laws (contact, wobbling springs, torque generators) stay
in hand-written runtime code: joint torques, contact forces at toe and heel, and the
spring-damper forces on each wobbling mass. The generalised forcing is linear in them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sm
import sympy.physics.mechanics as me

from derive.variants import Variant

PI = sm.pi


@dataclass(frozen=True)
class SegmentRow:
    name: str
    parent: str | None
    joint: str | None
    joint_sign: int
    angle_offset: sm.Expr
    # Where this segment's origin sits on the parent: "distal" = at the parent's length along
    # the parent's x axis, "origin" = at the parent's origin.
    attach: str


# phi_child = phi_parent + joint_sign * theta_joint + angle_offset (docs/conventions.md)
SEGMENTS = (
    SegmentRow("foot", None, None, 0, sm.S.Zero, "base"),
    SegmentRow("shank", "foot", "ankle", +1, sm.S.Zero, "origin"),
    SegmentRow("thigh", "shank", "knee", -1, PI, "distal"),
    SegmentRow("trunk", "thigh", "hip", +1, -PI, "distal"),
    SegmentRow("upper_arm", "trunk", "shoulder", +1, PI, "distal"),
    SegmentRow("lower_arm", "upper_arm", "elbow", -1, PI, "distal"),
    # free-leg frames point distally: hip->knee and knee->ankle
    SegmentRow("free_thigh", "trunk", "free_hip", -1, sm.S.Zero, "origin"),
    SegmentRow("free_shank", "free_thigh", "free_knee", +1, PI, "distal"),
)
SEGMENT_NAMES = tuple(s.name for s in SEGMENTS)
JOINT_NAMES = tuple(s.joint for s in SEGMENTS if s.joint)
# Segments whose length is a model parameter (a child hangs at their distal end).
LENGTH_SEGMENTS = ("shank", "thigh", "trunk", "upper_arm", "free_thigh")


@dataclass
class Symbolics:
    """Everything the code generator needs, in argument-slot order."""

    variant: Variant
    q: list
    u: list
    udot: list
    prescribed: list  # plain symbols replacing the prescribed functions and derivatives
    parameters: list
    inputs: list
    mass_matrix: sm.Matrix
    forcing: sm.Matrix
    outputs: dict = field(default_factory=dict)  # name -> list of (label, expr)


def _sym(name: str) -> sm.Symbol:
    return sm.Symbol(name, real=True)


def derive(variant: Variant) -> Symbolics:
    t = me.dynamicsymbols._t
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)

    free = variant.free_joints
    q_names = ["x_ankle", "y_ankle", "phi_foot"] + [f"theta_{j}" for j in free]
    for seg in variant.wobbling_segments:
        q_names += [f"wobble_{seg}_x", f"wobble_{seg}_y"]
    q = [me.dynamicsymbols(n) for n in q_names]
    u = [me.dynamicsymbols("u_" + n) for n in q_names]
    qd = dict(zip(q_names, q, strict=True))

    # prescribed joint angles are known functions of time
    prescribed_fn = {j: me.dynamicsymbols(f"theta_{j}") for j in variant.prescribed_joints}

    g = _sym("g")
    par: dict[str, sm.Symbol] = {"g": g}

    def p(name: str) -> sm.Symbol:
        if name not in par:
            par[name] = _sym(name)
        return par[name]

    frames: dict[str, me.ReferenceFrame] = {}
    phis: dict[str, sm.Expr] = {}
    origins: dict[str, me.Point] = {}
    for row in SEGMENTS:
        if row.parent is None:
            phi = qd["phi_foot"]
        else:
            theta = qd.get(f"theta_{row.joint}", prescribed_fn.get(row.joint))
            phi = phis[row.parent] + row.joint_sign * theta + row.angle_offset
        phis[row.name] = phi
        frame = N.orientnew(f"F_{row.name}", "Axis", (phi, N.z))
        frames[row.name] = frame
        if row.attach == "base":
            origin = O.locatenew("ankle", qd["x_ankle"] * N.x + qd["y_ankle"] * N.y)
        elif row.attach == "origin":
            origin = origins[row.parent].locatenew(f"o_{row.name}", 0)
        else:
            parent_len = p(f"length_{row.parent}")
            origin = origins[row.parent].locatenew(
                f"o_{row.name}", parent_len * frames[row.parent].x
            )
        origins[row.name] = origin

    def at(point: me.Point) -> me.Point:
        point.set_vel(N, point.pos_from(O).dt(N))
        return point

    bodies = []
    com_points: dict[str, list[tuple[me.Point, sm.Symbol]]] = {}
    wobble_pts: dict[str, tuple[me.Point, me.Point]] = {}
    for row in SEGMENTS:
        fr = frames[row.name]
        cm = at(origins[row.name].locatenew(
            f"cm_{row.name}", p(f"com_x_{row.name}") * fr.x + p(f"com_y_{row.name}") * fr.y))
        if row.name in variant.wobbling_segments:
            parts = []
            m_fix, m_wob = p(f"mass_{row.name}_fixed"), p(f"mass_{row.name}_wobbling")
            i_fix, i_wob = p(f"inertia_{row.name}_fixed"), p(f"inertia_{row.name}_wobbling")
            bodies.append(me.RigidBody(f"{row.name}_fixed", cm, fr, m_fix,
                                       (me.inertia(fr, 0, 0, i_fix), cm)))
            parts.append((cm, m_fix))
            dx, dy = qd[f"wobble_{row.name}_x"], qd[f"wobble_{row.name}_y"]
            wcm = at(cm.locatenew(f"wcm_{row.name}", dx * fr.x + dy * fr.y))
            bodies.append(me.RigidBody(f"{row.name}_wobbling", wcm, fr, m_wob,
                                       (me.inertia(fr, 0, 0, i_wob), wcm)))
            parts.append((wcm, m_wob))
            # the point of the fixed part that coincides with the wobbling mass centre:
            # the spring pair acts there so the internal forces are collinear
            coincident = cm.locatenew(f"wc_{row.name}", dx * fr.x + dy * fr.y)
            coincident.v2pt_theory(cm, N, fr)
            wobble_pts[row.name] = (wcm, coincident)
            com_points[row.name] = parts
        else:
            m, inert = p(f"mass_{row.name}"), p(f"inertia_{row.name}")
            bodies.append(me.RigidBody(row.name, cm, fr, m, (me.inertia(fr, 0, 0, inert), cm)))
            com_points[row.name] = [(cm, m)]

    foot = frames["foot"]
    toe = at(origins["foot"].locatenew("toe", p("toe_x") * foot.x + p("sole_y") * foot.y))
    heel = at(origins["foot"].locatenew("heel", p("heel_x") * foot.x + p("sole_y") * foot.y))

    # ---- loads -------------------------------------------------------------------------
    inputs: list[sm.Symbol] = []
    loads = []
    for body in bodies:
        loads.append((body.masscenter, -body.mass * g * N.y))
    for row in SEGMENTS:
        if row.joint in free:
            tau = _sym(f"torque_{row.joint}")
            inputs.append(tau)
            s = row.joint_sign
            loads.append((frames[row.name], s * tau * N.z))
            loads.append((frames[row.parent], -s * tau * N.z))
    for name, point in (("toe", toe), ("heel", heel)):
        fx, fy = _sym(f"force_{name}_x"), _sym(f"force_{name}_y")
        inputs += [fx, fy]
        loads.append((point, fx * N.x + fy * N.y))
    for seg in variant.wobbling_segments:
        fr = frames[seg]
        fx, fy = _sym(f"force_wobble_{seg}_x"), _sym(f"force_wobble_{seg}_y")
        inputs += [fx, fy]
        wcm, coincident = wobble_pts[seg]
        force = fx * fr.x + fy * fr.y  # on the wobbling mass, in the segment's frame
        loads.append((wcm, force))
        loads.append((coincident, -force))

    kd = [qi.diff(t) - ui for qi, ui in zip(q, u, strict=True)]
    kane = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    kane.kanes_equations(bodies, loads)
    mass_matrix = kane.mass_matrix
    forcing = kane.forcing

    # ---- replace functions of time by plain symbols --------------------------------------
    repl: dict = {}
    udot = []
    for name, qi, ui in zip(q_names, q, u, strict=True):
        repl[qi.diff(t)] = _sym("u_" + name)  # kinematic equations: qdot = u
        repl[ui.diff(t)] = _sym("udot_" + name)
        udot.append(repl[ui.diff(t)])
    prescribed = []
    for j, fn in prescribed_fn.items():
        s0, s1, s2 = _sym(f"theta_{j}"), _sym(f"omega_{j}"), _sym(f"alpha_{j}")
        repl[fn.diff(t, 2)] = s2
        repl[fn.diff(t)] = s1
        prescribed += [s0, s1, s2]
    for name, qi in zip(q_names, q, strict=True):
        repl[qi.diff(t, 2)] = _sym("udot_" + name)  # qddot = udot (prescribed torques)
    for name, ui in zip(q_names, u, strict=True):
        repl[ui] = _sym("u_" + name)
    for name, qi in zip(q_names, q, strict=True):
        repl[qi] = _sym(name)
    for j, fn in prescribed_fn.items():
        repl[fn] = _sym(f"theta_{j}")

    def plain(expr):
        # derivatives first, then the functions themselves
        expr = sm.sympify(expr)
        deriv = {k: v for k, v in repl.items() if isinstance(k, sm.Derivative)}
        funcs = {k: v for k, v in repl.items() if not isinstance(k, sm.Derivative)}
        return expr.xreplace(deriv).xreplace(funcs)

    def vec_xy(vec):
        return [plain(vec.dot(N.x)), plain(vec.dot(N.y))]

    # ---- outputs ------------------------------------------------------------------------
    all_parts = [pm for parts in com_points.values() for pm in parts]
    total_mass = sum(m for _, m in all_parts)
    com_pos = sum((pt.pos_from(O) * m for pt, m in all_parts), me.Vector(0)) / total_mass
    com_vel = sum((pt.vel(N) * m for pt, m in all_parts), me.Vector(0)) / total_mass
    com_x, com_y = vec_xy(com_pos)
    vcom_x, vcom_y = vec_xy(com_vel)
    ang_mom = 0
    kinetic = 0
    potential = 0
    for body in bodies:
        rel = body.masscenter.pos_from(O) - com_pos
        v = body.masscenter.vel(N)
        omega = body.frame.ang_vel_in(N).dot(N.z)
        izz = body.central_inertia.dot(N.z).dot(N.z)
        ang_mom += izz * omega + body.mass * (rel.cross(v - com_vel)).dot(N.z)
        kinetic += (body.mass * v.dot(v) + izz * omega**2) / 2
        potential += body.mass * g * body.masscenter.pos_from(O).dot(N.y)

    contact = vec_xy(toe.pos_from(O)) + vec_xy(toe.vel(N)) + vec_xy(heel.pos_from(O)) + \
        vec_xy(heel.vel(N))
    outputs = {
        "contact_kinematics": list(zip(
            ["toe_x", "toe_y", "toe_vx", "toe_vy", "heel_x", "heel_y", "heel_vx", "heel_vy"],
            contact, strict=True)),
        "body_outputs": [
            ("com_x", com_x), ("com_y", com_y), ("com_vx", vcom_x), ("com_vy", vcom_y),
            ("angular_momentum_z", plain(ang_mom)),
            ("kinetic_energy", plain(kinetic)), ("potential_energy", plain(potential)),
        ],
    }
    landmarks = []
    named_points = [("ankle", origins["foot"]), ("knee", origins["thigh"]),
                    ("hip", origins["trunk"]), ("shoulder", origins["upper_arm"]),
                    ("elbow", origins["lower_arm"]),
                    ("wrist", origins["lower_arm"].locatenew(
                        "wrist", p("length_lower_arm") * frames["lower_arm"].x)),
                    ("free_knee", origins["free_shank"]),
                    ("free_ankle", origins["free_shank"].locatenew(
                        "free_ankle", p("length_free_shank") * frames["free_shank"].x)),
                    ("toe", toe), ("heel", heel)]
    for name, pt in named_points:
        x, y = vec_xy(pt.pos_from(O))
        landmarks += [(f"{name}_x", x), (f"{name}_y", y)]
    outputs["landmarks"] = landmarks
    # The free foot, held at right angles to the free shank with the takeoff foot's geometry
    # (frame x = knee -> ankle, so forward is y and up is -x): it has no ground contact, so
    # the integrator stops a takeoff whose free foot reaches the ground.
    free = frames["free_shank"]
    free_ankle = dict(named_points)["free_ankle"]
    free_foot = []
    for name in ("toe", "heel"):
        pt = free_ankle.locatenew(f"free_{name}",
                                  p(f"{name}_x") * free.y - p("sole_y") * free.x)
        free_foot.append((f"free_{name}_y", vec_xy(pt.pos_from(O))[1]))
    outputs["free_foot_heights"] = free_foot
    outputs["segment_angles"] = [(f"phi_{n}", plain(phis[n])) for n in SEGMENT_NAMES]
    # Figure 1 joint angles (docs/conventions.md): generalised or prescribed, plus the trunk
    joint_angles = []
    for row in SEGMENTS:
        if row.joint:
            joint_angles.append((f"theta_{row.joint}", plain(qd.get(
                f"theta_{row.joint}", prescribed_fn.get(row.joint)))))
    joint_angles.append(("theta_trunk", plain(PI - phis["trunk"])))
    outputs["joint_angles"] = joint_angles
    # the torque of a prescribed leaf joint (nothing hangs from its child segment)
    leaves = [j for j in prescribed_fn if _is_leaf(j)]
    if leaves:
        outputs["prescribed_torques"] = [
            (f"torque_{j}", plain(_leaf_joint_torque(j, bodies, frames, phis, origins, g, N)))
            for j in leaves]

    parameters = [par[k] for k in sorted(par, key=_param_sort_key)]
    return Symbolics(
        variant=variant,
        q=[_sym(n) for n in q_names],
        u=[_sym("u_" + n) for n in q_names],
        udot=udot,
        prescribed=prescribed,
        parameters=parameters,
        inputs=inputs,
        mass_matrix=mass_matrix.applyfunc(plain),
        forcing=forcing.applyfunc(plain),
        outputs=outputs,
    )


def _is_leaf(joint: str) -> bool:
    row = next(r for r in SEGMENTS if r.joint == joint)
    return not any(r.parent == row.name for r in SEGMENTS)


def _leaf_joint_torque(joint, bodies, frames, phis, origins, g, N):
    """Torque driving a prescribed joint (on its angle, so power = torque * omega): Newton-Euler
    of the child segment about the joint, which must be a leaf (no segment hangs from it), so
    the joint's reaction force has no moment there. Contains the udot and alpha symbols."""
    t = me.dynamicsymbols._t
    row = next(r for r in SEGMENTS if r.joint == joint)
    if any(r.parent == row.name for r in SEGMENTS):
        raise ValueError(f"prescribed joint {joint}: child segment {row.name} is not a leaf")
    joint_point = origins[row.name]
    moment = 0
    for body in bodies:
        if body.frame is not frames[row.name]:
            continue
        acc = body.masscenter.vel(N).dt(N) + g * N.y  # gravity moved to the inertial side
        arm = body.masscenter.pos_from(joint_point)
        izz = body.central_inertia.dot(N.z).dot(N.z)
        moment += izz * phis[row.name].diff(t, 2) + body.mass * arm.cross(acc).dot(N.z)
    # the torque acts as +sign * tau on the child (the loads above)
    return row.joint_sign * moment


def _param_sort_key(name: str) -> tuple:
    order = ["g", "mass", "inertia", "length", "com", "toe", "heel", "sole"]
    head = next((i for i, o in enumerate(order) if name.startswith(o)), len(order))
    return head, name
