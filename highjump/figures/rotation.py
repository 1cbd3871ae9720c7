"""Where each takeoff's angular momentum is made: its running value over the contact, and the
running integrals of the vertical and the horizontal ground forces' moments about the mass
centre (highjump.checks.rotation)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from highjump.checks.rotation import TERMS, RotationSources  # noqa: E402
from highjump.figures.activations import TIME_LABEL, save  # noqa: E402

_VERTICAL = [i for i, k in enumerate(TERMS) if k.endswith("_vertical")]
_HORIZONTAL = [i for i, k in enumerate(TERMS) if k.endswith("_horizontal")]


def plot_rotation_sources(rows: dict[str, RotationSources], path, synthetic=True) -> Path:
    """One line per solution in each panel: angular momentum about the mass centre, and the
    part of it made by the vertical and by the horizontal ground force (forward positive)."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharex=True)
    for (label, s), color in zip(rows.items(), plt.cm.tab10.colors, strict=False):
        t_s = s.time_s
        c = s.cumulative_kg_m2_s
        style = {"color": color, "lw": 2.0 if label == "Match" else 1.3,
                 "ls": "-" if label == "Match" else "--", "label": label}
        axes[0].plot(t_s, s.touchdown_kg_m2_s + c.sum(axis=1), **style)
        axes[1].plot(t_s, c[:, _VERTICAL].sum(axis=1), **style)
        axes[2].plot(t_s, c[:, _HORIZONTAL].sum(axis=1), **style)
    titles = ("angular momentum about the mass centre",
              "made by the vertical force\n(foot ahead of the mass centre: backward)",
              "made by the horizontal force\n(braking below the mass centre: forward)")
    for ax, title in zip(axes, titles, strict=True):
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(TIME_LABEL)
    axes[0].set_ylabel("forward somersault [kg m^2/s]")
    axes[0].legend(fontsize=8, frameon=False)
    fig.suptitle("Where the takeoff rotation is made" + (" (SYNTHETIC recording's match)"
                                                         if synthetic else ""), fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    return save(fig, Path(path))
