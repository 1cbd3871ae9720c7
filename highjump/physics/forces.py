"""Passive force laws evaluated at every right-hand-side call: foot-ground and wobbling masses.

Foot-ground (toe and heel, each while the point is below the ground, y < 0). Vertical: a pad
that stiffens with depth (heel pad and shoe) with damping proportional to the penetration
depth (Hunt-Crossley with exponent 1, as in Rottier's SprintingModel, literature.md section 3,
so the force is continuous at touchdown and lift-off). Horizontal: spikes anchor the point
where it lands; a spring-damper on its displacement from the anchor, limited by Coulomb
friction (an elasto-plastic element: while the spring force would exceed mu Fy the anchor is
dragged along, so sliding dissipates instead of storing energy). Both are passive: the
springs store what they are stretched by, the damper and sliding only take energy out.

    d  = -y,  Fy = max(0, kv d (1 + (d / d_s)^2) - cv d y'),
    Fx = clip(-kh clip(x - x0, -mu Fy / kh, mu Fy / kh) - ch x', -mu Fy, mu Fy),

the anchor x0 dragged between steps to within the spring's reach mu Fy / kh (the inner clip
makes the stages inside a step see that dragged anchor), and set where the point crossed the
ground when it lands.

A linear pad (d_s infinite) rebounded off the heel within 10 ms of heel strike while the toe
was still 5 cm up; a smooth tanh clip released, at high load, spring energy stored at low
load. We first used the public models' horizontal law, Fx = Fy (-kh (x - x0) - ch x'), a spring
whose stiffness scales with the vertical load. That is not conservative: stretched while the
load is low and released while it is high, it returns more energy than it took, and the
unconstrained optimisation used it (4.1 m peak height from a 16 kN collision on a locked
knee, +1,100 J of mechanical energy in 25 ms).

Wobbling mass, per axis of its segment's frame (literature.md section 3, Pain & Challis):
    F = -k d - k3 d^3 - c d'
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# contact parameter slots
HEEL_KV, TOE_KV, CV, KH, CH, MU, D_STIFF = range(7)
CONTACT_PARAMETERS = (
    "heel_vertical_stiffness_n_m", "toe_vertical_stiffness_n_m", "vertical_damping_n_s_m2",
    "horizontal_stiffness_n_m", "horizontal_damping_n_s_m", "friction_coefficient",
    "stiffening_depth_m",
)
# wobbling parameter slots (one row per wobbling segment)
WOB_K, WOB_K3, WOB_C = range(3)
# a landing point is anchored at most this far back along its path (above the largest step)
LANDING_LOOKBACK_S = 0.001


@njit(cache=True)
def landing_x(x, y, vx, vy):
    """Where a point now at depth -y crossed the ground, back along its velocity (linear; at
    most LANDING_LOOKBACK_S back, as far for a point not moving down)."""
    if vy >= 0.0:  # (the limit as vy rises to zero: no jump in the force there)
        return x - vx * LANDING_LOOKBACK_S
    return x - vx * min(y / vy, LANDING_LOOKBACK_S)


@njit(cache=True)
def point_contact(y, x, vx, vy, anchor_x, kv, cv, kh, ch, mu, d_stiff):
    """(Fx, Fy) on one foot point; anchor_x is NaN until the point has touched down.

    The anchor is the contact's memory and moves only between steps (update_anchors). So that
    a step's stages see the anchor the point has dragged since the step began, the spring's
    stretch is held within its reach mu Fy / kh here, and a point that landed during the step
    is anchored where it crossed the ground (landing_x). Without both, the step's result
    depended on where its end fell: first-order error while a point slides, and a landing
    step with no spring (session 22, README Step convergence).
    """
    if y >= 0.0:
        return 0.0, 0.0
    depth = -y
    ratio = depth / d_stiff
    fy = kv * depth * (1.0 + ratio * ratio) - cv * depth * vy
    if fy <= 0.0:
        return 0.0, 0.0
    if math.isnan(anchor_x):
        anchor_x = landing_x(x, y, vx, vy)
    limit = mu * fy
    reach = limit / kh
    stretch = min(max(x - anchor_x, -reach), reach)
    fx = min(max(-kh * stretch - ch * vx, -limit), limit)  # Coulomb limit
    return fx, fy


@njit(cache=True)
def drag_anchor(x, anchor_x, fy, kh, mu):
    """Where the anchor must be for the spring force not to exceed the friction limit."""
    reach = mu * fy / kh
    if x - anchor_x > reach:
        return x - reach
    if anchor_x - x > reach:
        return x + reach
    return anchor_x


@njit(cache=True)
def contact_forces(kin, anchors, contact, out):
    """kin = generated contact_kinematics (toe x, y, vx, vy, heel x, y, vx, vy).

    out = (toe Fx, toe Fy, heel Fx, heel Fy), the order of the generated INPUTS.
    """
    fx, fy = point_contact(kin[1], kin[0], kin[2], kin[3], anchors[0], contact[TOE_KV],
                           contact[CV], contact[KH], contact[CH], contact[MU],
                           contact[D_STIFF])
    out[0] = fx
    out[1] = fy
    fx, fy = point_contact(kin[5], kin[4], kin[6], kin[7], anchors[1], contact[HEEL_KV],
                           contact[CV], contact[KH], contact[CH], contact[MU],
                           contact[D_STIFF])
    out[2] = fx
    out[3] = fy


@njit(cache=True)
def update_anchors(kin, anchors, contact, f):
    """After a step: anchor each point where it touches down, release it when it leaves,
    drag it along while the point slides (friction dissipates); f gets the forces at kin.
    Returns True while a point is in the ground."""
    for c in range(2):
        if kin[4 * c + 1] < 0.0:
            if math.isnan(anchors[c]):
                anchors[c] = landing_x(kin[4 * c], kin[4 * c + 1], kin[4 * c + 2],
                                       kin[4 * c + 3])
        else:
            anchors[c] = np.nan
    contact_forces(kin, anchors, contact, f)
    for c in range(2):
        if not math.isnan(anchors[c]) and f[2 * c + 1] > 0.0:
            anchors[c] = drag_anchor(kin[4 * c], anchors[c], f[2 * c + 1], contact[KH],
                                     contact[MU])
    return kin[1] < 0.0 or kin[5] < 0.0


@njit(cache=True)
def wobbling_force(d, v, k, k3, c):
    return -k * d - k3 * d * d * d - c * v


@njit(cache=True)
def wobbling_forces(q, u, wobble_q, wobble, inputs, start):
    """Each wobbling mass's two forces into inputs[start:] (x, y per mass, the generated
    INPUTS order; an offset, not a view, on the hot path); wobble_q: where each mass's x
    coordinate sits in q."""
    for w in range(wobble_q.shape[0]):
        for axis in range(2):
            k = wobble_q[w] + axis
            inputs[start + 2 * w + axis] = wobbling_force(q[k], u[k], wobble[w, WOB_K],
                                                          wobble[w, WOB_K3], wobble[w, WOB_C])


@njit(cache=True)
def wobbling_energy(d, k, k3):
    return 0.5 * k * d * d + 0.25 * k3 * d * d * d * d
