"""The fifteen digitised body landmarks and where they sit on the model.

A planar video analysis of a takeoff digitises these points (names used in recordings, CSV
columns and C3D labels). Joint centres come from the generated `landmarks` output; the rest
are offsets on a segment, from the athlete file's `[landmarks]` and foot tables. The free
foot is held at right angles to the free shank with the takeoff foot's geometry.
"""

from __future__ import annotations

import math

import numpy as np

from highjump.generated import full as eom

LANDMARK_NAMES = (
    "toe", "heel", "ankle", "knee", "hip", "shoulder", "elbow", "wrist", "knuckle", "ear",
    "head_vertex", "free_knee", "free_ankle", "free_toe", "free_heel",
)
# docs/conventions.md: phi_segment is the angle of the vector from the first landmark to the
# second, anticlockwise from +x (recording processing measures segment angles this way)
SEGMENT_DIRECTIONS = {
    "foot": ("heel", "toe"),
    "shank": ("ankle", "knee"),
    "thigh": ("knee", "hip"),
    "trunk": ("hip", "shoulder"),
    "upper_arm": ("shoulder", "elbow"),
    "lower_arm": ("elbow", "wrist"),
    "free_thigh": ("free_knee", "hip"),
    "free_shank": ("free_ankle", "free_knee"),
}
_GEN = {name: i for i, name in enumerate(eom.LANDMARKS)}
_SEG = {name: i for i, name in enumerate(eom.SEGMENT_ANGLES)}


def _unit(angle: np.ndarray) -> np.ndarray:
    # math's cos and sin, as before vectorising (numpy's may differ in the last bit)
    return np.array([(math.cos(a), math.sin(a)) for a in angle]).reshape(len(angle), 2)


def landmark_positions(athlete, q, u, r, p) -> np.ndarray:
    """(15, 2) positions in m, LANDMARK_NAMES order, for one model state."""
    return landmark_array(athlete, np.atleast_2d(q), np.atleast_2d(u), np.atleast_2d(r), p)[0]


def landmark_array(athlete, q, u, r, p) -> np.ndarray:
    """(m, 15, 2) positions in m, LANDMARK_NAMES order, for m model states (rows of q, u, r)."""
    m = q.shape[0]
    joints = np.zeros((m, len(eom.LANDMARKS)))
    phi = np.zeros((m, len(eom.SEGMENT_ANGLES)))
    for k in range(m):
        eom.landmarks(q[k], u[k], r[k], p, joints[k])
        eom.segment_angles(q[k], u[k], r[k], p, phi[k])

    def joint(name):
        return np.stack([joints[:, _GEN[name + "_x"]], joints[:, _GEN[name + "_y"]]], axis=-1)

    lm = athlete.landmarks
    foot = athlete.segments["foot"]
    trunk_axis = _unit(phi[:, _SEG["phi_trunk"]])
    forearm_axis = _unit(phi[:, _SEG["phi_lower_arm"]])
    shank_down = _unit(phi[:, _SEG["phi_free_shank"]])  # free-shank frame x: knee -> ankle
    free_forward = np.stack([-shank_down[:, 1], shank_down[:, 0]], axis=-1)  # 90 deg anticlockwise
    free_up = -shank_down
    free_ankle = joint("free_ankle")
    # the heel marker is the heel's posterior edge, behind the contact point the model's
    # generated `heel` is (athlete.contact.heel_contact_forward_m ahead of it)
    foot_forward = _unit(phi[:, _SEG["phi_foot"]])
    foot_up = np.stack([-foot_forward[:, 1], foot_forward[:, 0]], axis=-1)
    heel_marker = joint("ankle") + foot.heel_x_m * foot_forward + foot.sole_y_m * foot_up
    out = {
        "toe": joint("toe"), "heel": heel_marker, "ankle": joint("ankle"),
        "knee": joint("knee"), "hip": joint("hip"), "shoulder": joint("shoulder"),
        "elbow": joint("elbow"), "wrist": joint("wrist"),
        "knuckle": joint("wrist") + lm.knuckle_from_wrist_m * forearm_axis,
        "ear": joint("shoulder") + lm.ear_from_shoulder_m * trunk_axis,
        "head_vertex": joint("shoulder") + lm.head_vertex_from_shoulder_m * trunk_axis,
        "free_knee": joint("free_knee"), "free_ankle": free_ankle,
        "free_toe": free_ankle + foot.toe_x_m * free_forward + foot.sole_y_m * free_up,
        "free_heel": free_ankle + foot.heel_x_m * free_forward + foot.sole_y_m * free_up,
    }
    return np.stack([out[name] for name in LANDMARK_NAMES], axis=1)
