"""Figures drawn from the model itself: Figure 1 (angle definitions) and a takeoff summary."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from highjump.figures.activations import TIME_LABEL, mark_takeoff, save, x_end  # noqa: E402
from highjump.generated import full as eom  # noqa: E402
from highjump.runtime.dynamics import NQ  # noqa: E402

_LM = {name: i for i, name in enumerate(eom.LANDMARKS)}
_CHAINS = (("toe", "heel", "ankle", "toe"), ("ankle", "knee", "hip", "shoulder", "neck"),
           ("shoulder", "elbow", "wrist"), ("hip", "free_knee", "free_ankle"))
# the takeoff figure's body parts: (legend label, colour, chains), drawn back to front
_PARTS = (
    ("free leg", "tab:blue", (("hip", "free_knee", "free_ankle"),
                              ("free_heel", "free_toe", "free_ankle", "free_heel"))),
    ("takeoff leg", "tab:red", (("hip", "knee", "ankle"), ("heel", "toe", "ankle", "heel"))),
    ("trunk and head", "0.15", (("hip", "shoulder", "neck"),)),
    ("arm", "tab:green", (("shoulder", "elbow", "wrist", "knuckle"),)),
)
FRAME_SPACING_S = 0.02  # Yeadon's group shows a figure every 20-25 ms of contact
_GAP_M = 0.05  # clearance between neighbouring figures when they must be spread out
_ANGLES = ("ankle", "knee", "hip", "shoulder", "free_hip", "trunk")


def landmark_points(sim, q, u, t) -> dict[str, np.ndarray]:
    out = np.zeros(len(eom.LANDMARKS))
    eom.landmarks(q, u, sim.model.prescribed.at(t), sim.model.p, out)
    names = sorted({n[:-2] for n in eom.LANDMARKS}, key=lambda n: _LM[n + "_x"])
    return {n: np.array([out[_LM[n + "_x"]], out[_LM[n + "_y"]]]) for n in names}


def body_points(sim, q, u, t) -> dict[str, np.ndarray]:
    """The digitised landmarks (head, hand, free foot) plus `neck`, where the head circle
    (`_head_radius`, centred at the ear) meets the trunk line."""
    from highjump.body.landmarks import LANDMARK_NAMES, landmark_positions

    xy = landmark_positions(sim.athlete, q, u, sim.model.prescribed.at(t), sim.model.p)
    pts = dict(zip(LANDMARK_NAMES, xy, strict=True))
    axis = pts["ear"] - pts["shoulder"]
    pts["neck"] = pts["ear"] - _head_radius(pts) * axis / np.linalg.norm(axis)
    return pts


def _head_radius(pts) -> float:
    return float(np.linalg.norm(pts["head_vertex"] - pts["ear"]))


def _head(ax, pts, color, **kw):
    ax.add_patch(Circle(pts["ear"], _head_radius(pts), fill=False, color=color, gid="head",
                        **kw))


def _draw_stick(ax, pts, **kw):
    for chain in _CHAINS:
        xy = np.array([pts[n] for n in chain])
        ax.plot(xy[:, 0], xy[:, 1], "-o", ms=3, gid="segment", **kw)
    _head(ax, pts, kw.get("color", "k"))


def _arc(ax, centre, start_deg, sweep_deg, radius, label, color, label_xy=None, **text_kw):
    th = np.radians(np.linspace(start_deg, start_deg + sweep_deg, 40))
    ax.plot(centre[0] + radius * np.cos(th), centre[1] + radius * np.sin(th), color=color, lw=1)
    mid = math.radians(start_deg + sweep_deg / 2)
    if label_xy is None:
        label_xy = (centre[0] + 1.6 * radius * math.cos(mid),
                    centre[1] + 1.6 * radius * math.sin(mid))
    ax.text(*label_xy, label, color=color, **{"ha": "center", "va": "center", "fontsize": 8,
                                               **text_kw})


def figure1(sim):
    """The touchdown configuration of Table 1 with each angle drawn where it is measured."""
    from highjump.physics.activation import STARTING_GUESS_PATH, load_activations

    y = sim.initial_state(load_activations(STARTING_GUESS_PATH))
    q, u = y[:NQ], y[NQ:2 * NQ]
    body = body_points(sim, q, u, 0.0)
    pts = {**landmark_points(sim, q, u, 0.0),
           **{k: body[k] for k in ("ear", "neck", "head_vertex")}}
    seg = np.zeros(len(eom.SEGMENT_ANGLES))
    eom.segment_angles(q, u, sim.model.prescribed.at(0.0), sim.model.p, seg)
    phi = {n[4:]: math.degrees(v) for n, v in zip(eom.SEGMENT_ANGLES, seg, strict=True)}
    td = sim.touchdown
    deg = {k: math.degrees(td[k][0]) for k in ("ankle", "knee", "hip", "shoulder", "elbow",
                                                "free_hip", "free_knee", "trunk")}
    fig, ax = plt.subplots(figsize=(6, 7.5))
    _draw_stick(ax, pts, color="0.45")
    ax.axhline(0.0, color="k", lw=0.8)
    c = "tab:red"
    # each arc sweeps from the reference direction to the segment, as the definition reads
    _arc(ax, pts["ankle"], phi["foot"], deg["ankle"], 0.06, f"θa {deg['ankle']:.0f}°", c)
    _arc(ax, pts["knee"], phi["shank"] + 180, -deg["knee"], 0.07, f"θk {deg['knee']:.0f}°", c)
    _arc(ax, pts["hip"], phi["trunk"], -deg["hip"], 0.08, f"θh {deg['hip']:.0f}°", c)
    _arc(ax, pts["shoulder"], phi["trunk"] + 180, deg["shoulder"], 0.08,
         f"θs {deg['shoulder']:.0f}°", c)
    _arc(ax, pts["elbow"], phi["upper_arm"] + 180, -deg["elbow"], 0.06,
         f"θe {deg['elbow']:.0f}°", c)
    _arc(ax, pts["hip"], phi["trunk"], -deg["free_hip"], 0.13, f"θrh {deg['free_hip']:.0f}°",
         "tab:blue")
    # below the knee: the acute angle between free thigh and shank leaves no room inside
    knee = pts["free_knee"]
    _arc(ax, knee, phi["free_thigh"] + 180, deg["free_knee"], 0.06,
         f"θrk {deg['free_knee']:.0f}°", "tab:blue", label_xy=(knee[0], knee[1] - 0.04),
         va="top")
    hip = pts["hip"]
    ax.plot([hip[0], hip[0] - 0.25], [hip[1], hip[1]], ":", color="tab:green")
    # at the end of its horizontal reference line, clear of the arm above the hip
    _arc(ax, hip, 180, -deg["trunk"], 0.2, f"θt {deg['trunk']:.0f}°", "tab:green",
         label_xy=(hip[0] - 0.27, hip[1]), ha="right")
    ax.annotate("run-up direction (+x)", xy=(0.35, -0.05), xytext=(-0.1, -0.05),
                arrowprops={"arrowstyle": "->"}, fontsize=8, va="center")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Angle definitions at touchdown (Table 1); segments grey, angles of the\n"
                 "takeoff leg and arm red, free leg blue, trunk (from horizontal) green",
                 fontsize=10)
    fig.tight_layout()
    return fig


def draw_figure1(path, athlete_path=None, touchdown_path=None) -> Path:
    """Figure 1 of the model loaded from the given files, as a PNG."""
    from highjump.api import load_simulator
    from highjump.runtime.touchdown import TABLE1_PATH

    # the CLI passes None for "no --touchdown": the shipped Table 1 file
    sim = load_simulator(athlete_path, touchdown_path or TABLE1_PATH)
    return save(figure1(sim), path, dpi=130)


def _frames(t) -> list[int]:
    """Indices of evenly spaced frames ~FRAME_SPACING_S apart, touchdown and last included."""
    n = max(2, round((t[-1] - t[0]) / FRAME_SPACING_S) + 1)
    return sorted({int(np.argmin(np.abs(t - tk))) for tk in np.linspace(t[0], t[-1], n)})


def _sequence(ax, sim, cols, state, takeoff):
    t = cols["time_s"]
    ks = _frames(t)
    bodies = [body_points(sim, state[k, :NQ], state[k, NQ:2 * NQ], t[k]) for k in ks]
    xs = [np.array([v[0] for v in b.values()] + [b["ear"][0] + d * _head_radius(b)
                                                  for d in (-1, 1)]) for b in bodies]
    # move each figure forward just enough to clear the last one (true travel kept)
    need = [max(0.0, a.max() - b.min() + _GAP_M) for a, b in zip(xs[:-1], xs[1:], strict=True)]
    offsets = np.concatenate([[0.0], np.cumsum(need)])
    for off, b, k in zip(offsets, bodies, ks, strict=True):
        p = {n: v + (off, 0.0) for n, v in b.items()}
        for _, color, chains in _PARTS:
            for chain in chains:
                xy = np.array([p[n] for n in chain])
                ax.plot(xy[:, 0], xy[:, 1], "-", color=color, lw=1.6, solid_capstyle="round")
        _head(ax, p, _PARTS[2][1], lw=1.4)
        top = max(v[1] for v in p.values()) + 0.06
        when = "takeoff" if takeoff is not None and k == len(t) - 1 else f"{1e3 * t[k]:.0f} ms"
        ax.text(p["hip"][0], top, when, ha="center", va="bottom", fontsize=7)
    com_x = cols["com_x_m"] + np.interp(t, t[ks], offsets)
    ax.plot(com_x, cols["com_y_m"], ":", color="k", lw=1.0)
    ax.plot(com_x[ks], cols["com_y_m"][ks], "o", ms=4, mfc="w", mec="k")
    ax.axhline(0.0, color="0.4", lw=1.0)
    ax.set_aspect("equal")
    ax.set_ylim(-0.05, ax.get_ylim()[1] + 0.12)
    ax.set_ylabel("height [m]")
    if offsets[-1] > 0.0:  # positions along x are no longer true: no x scale
        ax.set_xticks([])
        ax.set_xlabel(f"figures spread {offsets[-1]:.1f} m further apart than their true "
                      "positions to keep them clear of each other; heights to scale")
    else:
        ax.set_xlabel("horizontal position [m]")
    handles = [Line2D([], [], color=c, lw=1.6, label=lab) for lab, c, _ in _PARTS]
    handles.append(Line2D([], [], color="k", ls=":", marker="o", ms=4, mfc="w",
                          label="mass centre"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    spacing = 1e3 * (t[-1] - t[0]) / max(len(ks) - 1, 1)
    ax.set_title(f"contact phase, a figure every {spacing:.0f} ms from touchdown", fontsize=10)


def takeoff_figure(sim, result):
    """Stick-figure sequence, joint angles and ground reaction force of one takeoff."""
    from highjump.checks.audit import body_weight_n
    from highjump.runtime.histories import history_columns

    cols = history_columns(sim, result)
    t = cols["time_s"]
    takeoff = result.contact_time_s if math.isfinite(result.contact_time_s) else None
    fig = plt.figure(figsize=(13, 7.2), layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=(0.85, 1.0))
    seq = fig.add_subplot(grid[0, :])
    _sequence(seq, sim, cols, result.histories["state"], takeoff)
    ax = fig.add_subplot(grid[1, 0])
    for name in _ANGLES:
        ax.plot(t, cols[f"{name}_deg"], label=name.replace("_", " "))
    ax.set_ylabel("angle [deg]")
    ax.legend(fontsize=7, ncols=2)
    bw = body_weight_n(sim)
    ax2 = fig.add_subplot(grid[1, 1])
    ax2.plot(t, (cols["toe_fy_n"] + cols["heel_fy_n"]) / bw, label="vertical")
    ax2.plot(t, (cols["toe_fx_n"] + cols["heel_fx_n"]) / bw, label="horizontal")
    ax2.axhline(0.0, color="0.6", lw=0.6)
    ax2.set_ylabel("ground reaction force [body weights]")
    ax2.secondary_yaxis("right", functions=(lambda b: b * bw, lambda n: n / bw)) \
        .set_ylabel("force [N]")
    ax2.legend(fontsize=7)
    for a in (ax, ax2):
        mark_takeoff(a, takeoff)
        a.set_xlim(0.0, x_end(takeoff, t[-1]))
        a.set_xlabel(TIME_LABEL)
        a.grid(True, alpha=0.3)
    s = result
    fig.suptitle(f"{s.status}: peak height {s.peak_height_m:.3f} m, contact "
                 f"{s.contact_time_s:.3f} s, angular momentum "
                 f"{s.angular_momentum_kg_m2_s:.1f} kg m²/s", fontsize=10)
    return fig


def plot_takeoff(sim, result, path) -> Path:
    """`takeoff_figure` as a PNG; returns its path."""
    return save(takeoff_figure(sim, result), path, dpi=110)
