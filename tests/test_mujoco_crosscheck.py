"""Cross-check the generated rigid-chain equations of motion against MuJoCo.

MuJoCo builds the same chain from the same parameter values (highjump.validation.mujoco_model)
and computes the mass matrix and bias forces by its own recursive algorithms; with the
constant map qvel = J u the two must agree to round-off.
"""

import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from highjump.generated import rigid  # noqa: E402
from highjump.validation import mujoco_model as mm  # noqa: E402

N_STATES = 100
REL_TOL = 1e-8
N_INPUTS = len(rigid.INPUTS)
R_EMPTY = np.zeros(1)

# (mass kg, length m) ranges per segment, roughly adult human
_SEGMENT_RANGES = {
    "foot": ((0.6, 1.8), (0.18, 0.30)),
    "shank": ((2.5, 5.0), (0.35, 0.50)),
    "thigh": ((6.0, 12.0), (0.38, 0.52)),
    "trunk": ((25.0, 45.0), (0.50, 0.70)),
    "upper_arm": ((1.5, 3.0), (0.26, 0.36)),
    "lower_arm": ((1.0, 2.5), (0.35, 0.48)),
    "free_thigh": ((6.0, 12.0), (0.38, 0.52)),
    "free_shank": ((2.5, 5.0), (0.35, 0.50)),
}


def random_parameters(rng) -> dict[str, float]:
    p = {"g": rng.uniform(9.78, 9.83)}
    for seg, ((m_lo, m_hi), (l_lo, l_hi)) in _SEGMENT_RANGES.items():
        mass, length = rng.uniform(m_lo, m_hi), rng.uniform(l_lo, l_hi)
        p[f"mass_{seg}"] = mass
        p[f"length_{seg}"] = length
        p[f"inertia_{seg}"] = mass * (rng.uniform(0.2, 0.35) * length) ** 2
        p[f"com_x_{seg}"] = rng.uniform(0.2, 0.8) * length
        p[f"com_y_{seg}"] = rng.uniform(-0.06, 0.06)
    p.update(toe_x=rng.uniform(0.10, 0.20), heel_x=rng.uniform(-0.09, -0.03),
             sole_y=rng.uniform(-0.09, -0.03))
    del p["length_foot"]  # the foot's size enters only through its CoM, toe and heel
    return p


def random_state(rng) -> tuple[np.ndarray, np.ndarray]:
    q = np.concatenate([rng.uniform(-2.0, 2.0, 2), rng.uniform(-2 * math.pi, 2 * math.pi, 8)])
    u = np.concatenate([rng.normal(0.0, 5.0, 2), rng.normal(0.0, 10.0, 8)])
    return q, u


def ours(q, u, p_vec, inputs=None):
    n = len(rigid.COORDINATES)
    M, F = np.zeros((n, n)), np.zeros(n)
    inputs = np.zeros(N_INPUTS) if inputs is None else inputs
    rigid.mass_matrix_forcing(q, u, R_EMPTY, p_vec, inputs, M, F)
    return M, F


def p_vector(p: dict) -> np.ndarray:
    return np.array([p[name] for name in rigid.PARAMETERS])


def rel_err(a, ref) -> float:
    return float(np.max(np.abs(a - ref)) / np.max(np.abs(ref)))


@pytest.fixture(scope="module")
def cases():
    rng = np.random.default_rng(20240611)
    out = []
    for _ in range(N_STATES):
        p = random_parameters(rng)
        q, u = random_state(rng)
        model, data = mm.build_model(p)
        out.append((p, q, u, model, data))
    return out


def test_layout_matches_generated_code():
    assert mm.COORDINATES == rigid.COORDINATES
    assert set(rigid.PARAMETERS) == set(random_parameters(np.random.default_rng(0)))
    assert rigid.INPUTS[:7] == tuple(f"torque_{j}" for j in mm.JOINTS)


def test_chain_table_matches_derivation():
    """The MJCF chain (written from docs/conventions.md) is the one derive/model.py uses."""
    model_mod = pytest.importorskip("derive.model")
    rows = {row.name: row for row in model_mod.SEGMENTS}
    assert set(rows) == set(mm.SEGMENTS)
    for link in mm.CHAIN:
        row = rows[link.segment]
        assert (row.parent, row.joint, row.joint_sign, row.attach) == (
            link.parent, link.joint, link.sign, link.attach)
        diff = float(row.angle_offset) - link.offset
        assert abs(math.remainder(diff, 2 * math.pi)) < 1e-15


def test_landmarks_match_mujoco_kinematics(cases):
    """Body origins and foot sites in MuJoCo are the generated model's landmarks."""
    where = {"ankle": "shank", "knee": "thigh", "hip": "trunk", "shoulder": "upper_arm",
             "elbow": "lower_arm", "free_knee": "free_shank"}
    for p, q, u, model, data in cases[:20]:
        data.qpos[:], data.qvel[:] = mm.to_mujoco_state(q, u)
        mujoco.mj_kinematics(model, data)
        out = np.zeros(len(rigid.LANDMARKS))
        rigid.landmarks(q, u, R_EMPTY, p_vector(p), out)
        lm = dict(zip(rigid.LANDMARKS, out, strict=True))
        for point, body in where.items():
            xpos = data.body(body).xpos
            np.testing.assert_allclose([lm[f"{point}_x"], lm[f"{point}_y"]], xpos[:2],
                                       rtol=0, atol=1e-12)
            assert abs(xpos[2]) < 1e-15
        for site in ("toe", "heel"):
            np.testing.assert_allclose([lm[f"{site}_x"], lm[f"{site}_y"]],
                                       data.site(site).xpos[:2], rtol=0, atol=1e-12)
        ang = np.zeros(len(rigid.SEGMENT_ANGLES))
        rigid.segment_angles(q, u, R_EMPTY, p_vector(p), ang)
        for name, phi in zip(rigid.SEGMENT_ANGLES, ang, strict=True):
            xmat = data.body(name.removeprefix("phi_")).xmat.reshape(3, 3)
            assert abs(math.remainder(math.atan2(xmat[1, 0], xmat[0, 0]) - phi,
                                      2 * math.pi)) < 1e-12


def test_mass_matrix_and_forcing_match_mujoco(cases):
    worst_m = worst_f = 0.0
    for p, q, u, model, data in cases:
        M, F = ours(q, u, p_vector(p))
        M_mj, F_mj = mm.mass_matrix_forcing(model, data, q, u)
        np.testing.assert_array_equal(M, M.T)
        em, ef = rel_err(M, M_mj), rel_err(F, F_mj)
        worst_m, worst_f = max(worst_m, em), max(worst_f, ef)
        assert em <= REL_TOL, f"mass matrix differs: rel {em:.3e} at q={q}, u={u}"
        assert ef <= REL_TOL, f"forcing differs: rel {ef:.3e} at q={q}, u={u}"
    print(f"\nmax relative difference: M {worst_m:.3e}, F {worst_f:.3e}")


def test_static_forcing_is_gravity(cases):
    """With u = 0 the forcing is pure gravity; compare separately so it cannot hide."""
    for p, q, _u, model, data in cases[:20]:
        zero = np.zeros_like(q)
        _, F = ours(q, zero, p_vector(p))
        _, F_mj = mm.mass_matrix_forcing(model, data, q, zero)
        assert rel_err(F, F_mj) <= REL_TOL
        # translational rows: total weight on y, nothing on x
        total_mass = sum(v for k, v in p.items() if k.startswith("mass_"))
        assert abs(F[0]) < 1e-9 * total_mass * p["g"]
        assert F[1] == pytest.approx(-total_mass * p["g"], rel=1e-12)


@pytest.mark.parametrize("joint", mm.JOINTS)
def test_joint_torque_input_maps_to_hinge(cases, joint):
    k = mm.JOINTS.index(joint)
    link = mm.CHAIN[k]
    rng = np.random.default_rng(k)
    for p, q, u, model, data in cases[:10]:
        tau = rng.uniform(-300.0, 300.0)
        inputs = np.zeros(N_INPUTS)
        inputs[rigid.INPUTS.index(f"torque_{joint}")] = tau
        _, F0 = ours(q, u, p_vector(p))
        _, F1 = ours(q, u, p_vector(p), inputs)
        dF = F1 - F0

        # (a) a motor on the MuJoCo hinge: its angle is sign * theta, so ctrl = sign * tau
        mm.mass_matrix_forcing(model, data, q, u)
        data.ctrl[:] = 0.0
        data.ctrl[k] = link.sign * tau
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(dF, mm.J.T @ data.qfrc_actuator, rtol=0,
                                   atol=1e-10 * abs(tau))

        # (b) the physical torque pair: sign * tau about +z on the child, minus on the parent
        qfrc = np.zeros(model.nv)
        for body, torque in ((link.segment, link.sign * tau), (link.parent, -link.sign * tau)):
            bid = data.body(body).id
            mujoco.mj_applyFT(model, data, np.zeros(3), np.array([0.0, 0.0, torque]),
                              data.xipos[bid].copy(), bid, qfrc)
        np.testing.assert_allclose(dF, mm.J.T @ qfrc, rtol=0, atol=1e-10 * abs(tau))
        assert dF[mm.COORDINATES.index(f"theta_{joint}")] == pytest.approx(tau, rel=1e-12)


@pytest.mark.parametrize("site", ["toe", "heel"])
def test_contact_force_input_maps_through_foot_point(cases, site):
    rng = np.random.default_rng(7)
    for p, q, u, model, data in cases[:10]:
        force = rng.uniform(-3000.0, 3000.0, 2)
        inputs = np.zeros(N_INPUTS)
        inputs[rigid.INPUTS.index(f"force_{site}_x")] = force[0]
        inputs[rigid.INPUTS.index(f"force_{site}_y")] = force[1]
        _, F0 = ours(q, u, p_vector(p))
        _, F1 = ours(q, u, p_vector(p), inputs)
        mm.mass_matrix_forcing(model, data, q, u)
        qfrc = np.zeros(model.nv)
        mujoco.mj_applyFT(model, data, np.array([force[0], force[1], 0.0]), np.zeros(3),
                          data.site(site).xpos.copy(), data.body("foot").id, qfrc)
        scale = float(np.max(np.abs(force)))
        np.testing.assert_allclose(F1 - F0, mm.J.T @ qfrc, rtol=0, atol=1e-10 * scale)
