"""Plots (matplotlib, Agg backend): activation profiles like the paper's Figure 3."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from highjump.activation import activation_profiles  # noqa: E402
from highjump.torque_generators import GENERATOR_NAMES  # noqa: E402

__all__ = ["plot_activation_profiles"]

# Panels in the paper's Figure 3 order: (title, agonist index, antagonist index).
_PANELS = (
    ("Ankle", 0, 1),
    ("Knee", 2, 3),
    ("Hip", 4, 5),
    ("Free hip", 8, 9),
    ("Shoulder", 6, 7),
)


def _label(g: int) -> str:
    return GENERATOR_NAMES[g].replace("_", " ")


def plot_activation_profiles(params, path, title: str = "Activation profiles",
                             t_end: float = 0.25, takeoff_time: float | None = None) -> Path:
    """Draw the ten activation profiles (five joint panels, agonist solid, antagonist dashed)
    from touchdown (t = 0) to ``t_end`` seconds; mark ``takeoff_time`` if given. Returns the
    PNG path."""
    times = np.linspace(0.0, t_end, 501)
    act = activation_profiles(params, times)
    fig, axes = plt.subplots(len(_PANELS), 1, figsize=(6.5, 9.0), sharex=True,
                             constrained_layout=True)
    for ax, (name, ag, an) in zip(axes, _PANELS, strict=True):
        ax.plot(times, act[:, ag], "-", color="tab:blue", lw=2.0, label=_label(ag))
        ax.plot(times, act[:, an], "--", color="tab:red", lw=2.0, label=_label(an))
        if takeoff_time is not None:
            ax.axvline(takeoff_time, color="0.5", lw=1.0, ls=":")
        ax.set_ylim(-0.03, 1.05)
        ax.set_yticks([0.0, 0.5, 1.0])
        ax.set_xlim(times[0], times[-1])
        ax.set_ylabel("activation")
        ax.set_title(name, loc="left", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="center right", fontsize=8, framealpha=0.9)
    axes[-1].set_xlabel("time from touchdown (s)")
    fig.suptitle(title)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
