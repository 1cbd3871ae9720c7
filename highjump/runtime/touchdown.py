"""Touchdown conditions (the paper's Table 1) and the initial state they imply.

Configuration and angular velocities come from the table; the foot's orientation follows from
the chain (docs/conventions.md); the foot is placed with the heel on the ground at x = 0; the
ankle's velocity is chosen so the mass centre has the table's velocity; wobbling masses start
at rest relative to their segments; CC angles are consistent with the initial torques.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from highjump.generated import full as eom
from highjump.physics.activation import activation_levels, parameter_index
from highjump.physics.torque_generators import JOINT_NAMES, initial_cc_angles
from highjump.physics.touchdown_torque import BOUNDED_JOINTS, limit_initial_levels

TABLE1_PATH = Path(__file__).parent.parent / "data" / "touchdown" / "wilson_table1.toml"
ANGLES = ("ankle", "knee", "hip", "shoulder", "elbow", "free_hip", "free_knee", "trunk")
NQ = len(eom.COORDINATES)


class TouchdownFileError(ValueError):
    pass


def load_touchdown(path: str | Path = TABLE1_PATH) -> dict:
    """Touchdown conditions in SI: {'com_velocity': (vx, vy), joint: (rad, rad/s), ...}."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise TouchdownFileError(f"{path}: cannot read touchdown file: {err}") from err
    return touchdown_from_tables(data, str(path))


def touchdown_from_tables(data: dict, where: str) -> dict:
    """The same from already-parsed tables (`[touchdown]`, optional `[interim_prescribed]`),
    keys with units as in the shipped Table 1 file (degrees, deg/s, m/s)."""

    def number(table: str, key: str, unit: str) -> float:
        tab = data.get(table)
        if not isinstance(tab, dict) or key not in tab:
            raise TouchdownFileError(f"{where}: missing key '{table}.{key}' (a number, {unit})")
        value = tab[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise TouchdownFileError(
                f"{where}: '{table}.{key}' = {value!r}: expected a number in {unit}")
        return float(value)

    td = {"source": data.get("touchdown", {}).get("source", "")}
    td["com_velocity"] = (number("touchdown", "com_vx_m_s", "m/s"),
                          number("touchdown", "com_vy_m_s", "m/s"))
    for name in ANGLES:
        td[name] = (math.radians(number("touchdown", f"{name}_deg", "deg")),
                    math.radians(number("touchdown", f"{name}_deg_s", "deg/s")))
    if "interim_prescribed" in data:
        td["interim_prescribed"] = {j: _interim_stages(data["interim_prescribed"], j, number,
                                                       where)
                                    for j in ("elbow", "free_knee")}
    return td


def _interim_stages(table: dict, joint: str, number, where: str) -> tuple:
    """(target rad, target time s[, final rad, final time s]) of one interim history."""
    stages = (math.radians(number("interim_prescribed", f"{joint}_target_deg", "deg")),
              number("interim_prescribed", f"{joint}_target_time_s", "s"))
    final = [f"{joint}_final_deg", f"{joint}_final_time_s"]
    present = [k for k in final if k in table]
    if not present:
        return stages
    if len(present) == 1:
        missing = next(k for k in final if k not in table)
        raise TouchdownFileError(f"{where}: 'interim_prescribed.{present[0]}' needs "
                                 f"'interim_prescribed.{missing}' too")
    t_final = number("interim_prescribed", final[1], "s")
    if not t_final > stages[1]:
        raise TouchdownFileError(
            f"{where}: 'interim_prescribed.{final[1]}' = {t_final!r}: expected a time after "
            f"'{joint}_target_time_s' ({stages[1]!r} s)")
    return stages + (math.radians(number("interim_prescribed", final[0], "deg")), t_final)


def configuration(td: dict) -> tuple[np.ndarray, np.ndarray]:
    """Joint-level q and u (ankle position and velocity still zero) from the table."""
    q = np.zeros(NQ)
    u = np.zeros(NQ)
    idx = {n: i for i, n in enumerate(eom.COORDINATES)}
    # phi_trunk = pi - theta_trunk; walk the chain down to the foot
    phi_trunk = math.pi - td["trunk"][0]
    dphi_trunk = -td["trunk"][1]
    (ta, wa), (tk, wk), (th, wh) = td["ankle"], td["knee"], td["hip"]
    q[idx["phi_foot"]] = phi_trunk - ta + tk - th
    u[idx["phi_foot"]] = dphi_trunk - wa + wk - wh
    for joint in eom.FREE_JOINTS:
        q[idx[f"theta_{joint}"]], u[idx[f"theta_{joint}"]] = td[joint]
    return q, u


_JOINT_IDX = [eom.COORDINATES.index(f"theta_{j}") for j in JOINT_NAMES]
_BOUNDED = np.array([JOINT_NAMES.index(j) for j in BOUNDED_JOINTS], dtype=np.int64)
INITIAL_LEVELS = np.array([parameter_index(g, "initial_level") for g in range(10)],
                        dtype=np.int64)


def feasible_controls(model, td: dict, controls: np.ndarray) -> np.ndarray:
    """A copy of `controls` whose initial levels give a net ankle and knee torque at
    touchdown that an airborne leg can have (highjump.physics.touchdown_torque); the identity on
    controls that already do."""
    out = np.array(controls, dtype=np.float64, copy=True)
    q, u = configuration(td)
    act = np.zeros(10)
    activation_levels(0.0, out, act)
    limit_initial_levels(out, act, q[_JOINT_IDX].copy(), u[_JOINT_IDX].copy(), model.gen,
                         model.cc_damping, _BOUNDED, model.touchdown_torque_bounds,
                         INITIAL_LEVELS)
    return out


def place_at_touchdown(module, q, u, r, p, com_velocity) -> None:
    """Shift q and u (in place, for the generated `module`'s coordinates) so the heel is on
    the ground at x = 0 and the mass centre moves at `com_velocity` (m/s): every part moves
    with the ankle's velocity plus its own."""
    kin = np.zeros(8)
    module.contact_kinematics(q, u, r, p, kin)
    q[0] -= kin[4]
    q[1] -= kin[5]
    out = np.zeros(len(module.BODY_OUTPUTS))
    module.body_outputs(q, u, r, p, out)
    u[0] = com_velocity[0] - out[module.BODY_OUTPUTS.index("com_vx")]
    u[1] = com_velocity[1] - out[module.BODY_OUTPUTS.index("com_vy")]


def initial_state(model, td: dict, controls: np.ndarray) -> np.ndarray:
    """Full state [q, u, theta_cc, activation] at touchdown for the packed `model` (ModelArrays).
    Call with `feasible_controls`' output: the torque state is taken as given."""
    q, u = configuration(td)
    place_at_touchdown(eom, q, u, model.prescribed.at(0.0), model.p, td["com_velocity"])
    act = np.zeros(10)
    activation_levels(0.0, controls, act)
    theta_cc = np.zeros(10)
    initial_cc_angles(act, q[_JOINT_IDX].copy(), u[_JOINT_IDX].copy(), model.gen,
                      model.cc_damping, theta_cc)
    # activation states start at the excitation (used only with activation dynamics)
    return np.concatenate([q, u, theta_cc, act])
