"""Convenience entry points: build a simulator from files, tabulate a result for people.

Everything here is outside the hot path: it loads files, converts to degrees and named
columns, and writes JSON.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from highjump.checks.audit import body_weight_n, generator_maxima
from highjump.effects import EffectSet
from highjump.generated import full as eom
from highjump.physics.torque_generators import GENERATOR_NAMES
from highjump.runtime.dynamics import AUX_ACTIVATIONS, AUX_CONTACT, AUX_TORQUES, NQ
from highjump.runtime.scenario import Scenario
from highjump.runtime.simulation import DEFAULT_STEP_S, Simulator, TakeoffResult
from highjump.runtime.touchdown import TABLE1_PATH


def load_simulator(athlete_path=None, touchdown_path=TABLE1_PATH, step_s=DEFAULT_STEP_S,
                   prescribed=None, effects=None) -> Simulator:
    """A Simulator for an athlete file and touchdown file (defaults: the shipped ones).

    Without `prescribed`, the elbow and free knee follow the touchdown file's interim history.
    """
    return Scenario(athlete_path, touchdown_path, prescribed, step_s=step_s,
                    effects=effects if effects is not None else EffectSet()).simulator()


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


def result_json(sim: Simulator, result: TakeoffResult, extra: dict | None = None) -> dict:
    doc = {
        "athlete": getattr(sim.athlete, "name", None),
        "synthetic_athlete": bool(getattr(sim.athlete, "synthetic", False)),
        "touchdown_source": sim.touchdown.get("source", ""),
        "prescribed_source": sim.model.prescribed.source,
        "step_s": sim.step_s,
        "summary": result.summary(),
        # what `highjump audit` needs besides the histories
        "body_weight_n": body_weight_n(sim),
        "generator_max_torque_n_m": generator_maxima(sim),
    }
    if extra:
        doc.update(extra)
    if result.histories:
        doc["histories"] = {k: np.asarray(v).tolist()
                            for k, v in history_columns(sim, result).items()}
    return doc


def write_json(path: str | Path, doc: dict) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1, allow_nan=True))
    return path
