"""A result's histories as named columns with units, one row per integration step (what
`highjump simulate --out` writes, the audit reads and the figures draw)."""

from __future__ import annotations

import numpy as np

from highjump.generated import full as eom
from highjump.physics.torque_generators import GENERATOR_NAMES
from highjump.runtime.dynamics import AUX_ACTIVATIONS, AUX_CONTACT, AUX_TORQUES, NQ
from highjump.runtime.simulation import Simulator
from highjump.runtime.takeoff import TakeoffResult


def joint_angle_table(sim: Simulator, time_s: np.ndarray, state: np.ndarray) -> dict:
    """Figure 1 angles (deg) over time, from the generated joint_angles output."""
    out = np.zeros(len(eom.JOINT_ANGLES))
    table = np.zeros((len(time_s), len(eom.JOINT_ANGLES)))
    for k, t in enumerate(time_s):
        eom.joint_angles(state[k, :NQ], state[k, NQ:2 * NQ], sim.model.prescribed.at(t),
                         sim.model.p, out)
        table[k] = np.degrees(out)
    return {f"{name[len('theta_'):]}_deg": table[:, i]
            for i, name in enumerate(eom.JOINT_ANGLES)}


def history_columns(sim: Simulator, result: TakeoffResult) -> dict:
    """Named columns with units, one row per integration step."""
    h = result.histories
    t, state, aux = h["time_s"], h["state"], h["aux"]
    cols: dict = {"time_s": t}
    cols.update(joint_angle_table(sim, t, state))
    body = np.zeros((len(t), len(eom.BODY_OUTPUTS)))
    kin = np.zeros((len(t), len(eom.CONTACT_KINEMATICS)))
    free = np.zeros((len(t), len(eom.FREE_FOOT_HEIGHTS)))
    for k, tk in enumerate(t):  # each row's generated outputs from one prescribed evaluation
        q, u, r = state[k, :NQ], state[k, NQ:2 * NQ], sim.model.prescribed.at(tk)
        eom.body_outputs(q, u, r, sim.model.p, body[k])
        eom.contact_kinematics(q, u, r, sim.model.p, kin[k])
        eom.free_foot_heights(q, u, r, sim.model.p, free[k])
    bi = {n: i for i, n in enumerate(eom.BODY_OUTPUTS)}
    cols.update(com_x_m=body[:, bi["com_x"]], com_y_m=body[:, bi["com_y"]],
                com_vx_m_s=body[:, bi["com_vx"]], com_vy_m_s=body[:, bi["com_vy"]],
                angular_momentum_kg_m2_s=-body[:, bi["angular_momentum_z"]])
    for k, name in enumerate(("toe_fx_n", "toe_fy_n", "heel_fx_n", "heel_fy_n")):
        cols[name] = aux[:, AUX_CONTACT][:, k]
    ki = {n: i for i, n in enumerate(eom.CONTACT_KINEMATICS)}
    for point in ("toe", "heel"):
        for axis in ("x", "y"):
            cols[f"{point}_{axis}_m"] = kin[:, ki[f"{point}_{axis}"]]
    for i, name in enumerate(eom.FREE_FOOT_HEIGHTS):
        cols[f"{name}_m"] = free[:, i]
    for k, name in enumerate(GENERATOR_NAMES):
        cols[f"{name}_torque_n_m"] = aux[:, AUX_TORQUES][:, k]
        cols[f"{name}_activation"] = aux[:, AUX_ACTIVATIONS][:, k]
    return cols
