"""Figures drawn from the model itself: Figure 1 (angle definitions) and a takeoff summary."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from highjump.dynamics import NQ  # noqa: E402
from highjump.generated import full as eom  # noqa: E402

_LM = {name: i for i, name in enumerate(eom.LANDMARKS)}
_CHAINS = (("toe", "heel", "ankle", "toe"), ("ankle", "knee", "hip", "shoulder"),
           ("shoulder", "elbow", "wrist"), ("hip", "free_knee", "free_ankle"))


def landmark_points(sim, q, u, t) -> dict[str, np.ndarray]:
    out = np.zeros(len(eom.LANDMARKS))
    eom.landmarks(q, u, sim.model.prescribed.at(t), sim.model.p, out)
    names = sorted({n[:-2] for n in eom.LANDMARKS}, key=lambda n: _LM[n + "_x"])
    return {n: np.array([out[_LM[n + "_x"]], out[_LM[n + "_y"]]]) for n in names}


def _draw_stick(ax, pts, **kw):
    for chain in _CHAINS:
        xy = np.array([pts[n] for n in chain])
        ax.plot(xy[:, 0], xy[:, 1], "-o", ms=3, **kw)


def _arc(ax, centre, start_deg, sweep_deg, radius, label, color):
    th = np.radians(np.linspace(start_deg, start_deg + sweep_deg, 40))
    ax.plot(centre[0] + radius * np.cos(th), centre[1] + radius * np.sin(th), color=color, lw=1)
    mid = math.radians(start_deg + sweep_deg / 2)
    ax.text(centre[0] + 1.6 * radius * math.cos(mid), centre[1] + 1.6 * radius * math.sin(mid),
            label, color=color, ha="center", va="center", fontsize=8)


def draw_figure1(path, athlete_path=None, touchdown_path=None) -> Path:
    """The touchdown configuration of Table 1 with each angle drawn where it is measured."""
    from highjump.activation import STARTING_GUESS_PATH, load_activations
    from highjump.api import load_simulator

    sim = load_simulator(athlete_path, touchdown_path)
    y = sim.initial_state(load_activations(STARTING_GUESS_PATH))
    pts = landmark_points(sim, y[:NQ], y[NQ:2 * NQ], 0.0)
    seg = np.zeros(len(eom.SEGMENT_ANGLES))
    eom.segment_angles(y[:NQ], y[NQ:2 * NQ], sim.model.prescribed.at(0.0), sim.model.p, seg)
    phi = {n[4:]: math.degrees(v) for n, v in zip(eom.SEGMENT_ANGLES, seg, strict=True)}
    td = sim.touchdown
    deg = {k: math.degrees(td[k][0]) for k in ("ankle", "knee", "hip", "shoulder", "elbow",
                                                "free_hip", "free_knee", "trunk")}
    fig, ax = plt.subplots(figsize=(6, 7))
    _draw_stick(ax, pts, color="0.3")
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
    _arc(ax, pts["free_knee"], phi["free_thigh"] + 180, deg["free_knee"], 0.06,
         f"θrk {deg['free_knee']:.0f}°", "tab:blue")
    hip = pts["hip"]
    ax.plot([hip[0], hip[0] - 0.25], [hip[1], hip[1]], ":", color="tab:green")
    _arc(ax, hip, 180, -deg["trunk"], 0.2, f"θt {deg['trunk']:.0f}°", "tab:green")
    ax.annotate("run-up direction (+x)", xy=(0.35, -0.05), xytext=(-0.1, -0.05),
                arrowprops={"arrowstyle": "->"}, fontsize=8, va="center")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Angle definitions at touchdown (Table 1)\n"
                 "takeoff leg and arm red, free leg blue, trunk green", fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def plot_takeoff(sim, result, path) -> Path:
    """Stick-figure sequence, joint angles and ground reaction force of one takeoff."""
    from highjump.api import history_columns

    cols = history_columns(sim, result)
    t = cols["time_s"]
    state = result.histories["state"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.5))
    ax = axes[0]
    for k in np.linspace(0, len(t) - 1, 8).astype(int):
        pts = landmark_points(sim, state[k, :NQ], state[k, NQ:2 * NQ], t[k])
        _draw_stick(ax, pts, color=plt.cm.viridis(k / max(len(t) - 1, 1)), lw=1)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_aspect("equal")
    ax.set_title("contact phase (dark = touchdown)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    for name in ("ankle", "knee", "hip", "shoulder", "free_hip", "trunk"):
        axes[1].plot(t, cols[f"{name}_deg"], label=name)
    axes[1].set_xlabel("time (s)")
    axes[1].set_ylabel("angle (deg)")
    axes[1].legend(fontsize=7)
    axes[2].plot(t, cols["toe_fy_n"] + cols["heel_fy_n"], label="vertical")
    axes[2].plot(t, cols["toe_fx_n"] + cols["heel_fx_n"], label="horizontal")
    axes[2].set_xlabel("time (s)")
    axes[2].set_ylabel("ground reaction force (N)")
    axes[2].legend(fontsize=7)
    s = result
    fig.suptitle(f"{s.status}: peak height {s.peak_height_m:.3f} m, contact "
                 f"{s.contact_time_s:.3f} s, angular momentum "
                 f"{s.angular_momentum_kg_m2_s:.1f} kg m²/s", fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
