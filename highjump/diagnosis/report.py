"""The diagnosis written for people and scripts: where.json, where.md and where.png; the
angle-driven split's section of the report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from highjump.diagnosis.channels import CHANNELS, WORDS
from highjump.diagnosis.phases import PHASES

UNITS = {"deg": "deg", "m_s": "m/s", "kg_m2_s": "kg m^2/s"}
_PHASE_COLOURS = {"impact": "#f4cccc", "braking": "#fff2cc", "propulsion": "#d9ead3",
                  "toe_off": "#cfe2f3"}


def unit_of(channel: str) -> str:
    for suffix, unit in UNITS.items():
        if channel.endswith(suffix):
            return unit
    return ""


def write_where(out_dir, table: dict) -> dict[str, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "where.json", "markdown": out / "where.md", "figure": out / "where.png"}
    paths["json"].write_text(json.dumps(table, indent=1))
    paths["figure"] = plot_where(table, paths["figure"])
    paths["markdown"].write_text(markdown(table, paths["figure"].name))
    return paths


def markdown(table: dict, figure: str) -> str:
    synthetic = " (SYNTHETIC recording)" if table["synthetic_recording"] else ""
    lines = [f"# Where the gap lies: {table['recording']}{synthetic}", "",
             table["sentence"], "",
             f"Residual = recorded minus simulated, both processed alike; floor = the spread "
             f"{table['noise_sigma_m'] * 1000:.1f} mm digitising noise alone leaves after that "
             f"processing ({table['draws']} draws). Contact: recorded "
             f"{table['recorded_contact_time_s']:.3f} s, simulated "
             f"{table['simulated_contact_time_s']:.3f} s. Phases (s from touchdown): "
             + ", ".join(f"{p.replace('_', '-')} {lo:.3f}-{hi:.3f}"
                         for p, (lo, hi) in table["phases_s"].items()) + ".", "",
             f"![residuals]({figure})", "",
             "| channel | " + " | ".join(p.replace("_", "-") for p in PHASES) + " |",
             "|---|" + "---|" * len(PHASES)]
    by = {(r["channel"], r["phase"]): r for r in table["rows"]}
    for c in CHANNELS:
        cells = [f"{by[(c, p)]['rms_residual']:.3g} ({by[(c, p)]['floor_units']:.1f}x)"
                 for p in PHASES]
        lines.append(f"| {WORDS[c]} [{unit_of(c)}] | " + " | ".join(cells) + " |")
    lines += ["", "Cells: rms residual in the channel's unit (in units of the noise floor).", ""]
    return "\n".join(lines)


def plot_where(table: dict, path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = table["series"]
    t_ms = 1000 * np.asarray(series["time_from_touchdown_s"])
    fig, axes = plt.subplots(3, 3, figsize=(11, 8), sharex=True)
    for ax, c in zip(axes.flat, CHANNELS, strict=True):
        s = series[c]
        res = np.asarray(s["recorded"]) - np.asarray(s["simulated"])
        band = 2 * np.asarray(s["floor"])
        for ph, (lo, hi) in table["phases_s"].items():
            ax.axvspan(1000 * lo, 1000 * hi, color=_PHASE_COLOURS[ph], lw=0)
        ax.fill_between(t_ms, -band, band, color="0.6", alpha=0.5, lw=0,
                        label="2 x noise floor")
        ax.plot(t_ms, res, color="C3", lw=1.5, label="recorded - simulated")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_title(f"{WORDS[c]} [{unit_of(c)}]", fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("time from touchdown [ms]")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    from matplotlib.patches import Patch
    handles += [Patch(color=col, label=ph.replace("_", "-")) for ph, col in
                _PHASE_COLOURS.items()]
    fig.legend(handles=handles, loc="lower center", ncol=6, fontsize=9, frameon=False)
    synthetic = " (SYNTHETIC recording)" if table["synthetic_recording"] else ""
    fig.suptitle(f"Where the match differs from the recording{synthetic}", fontsize=12)
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


SPLIT_MODELS = ("torque_driven", "angle_driven")


def split_markdown(split: dict, figure: str | None = None) -> str:
    """The split as a section of the diagnosis report."""
    lines = ["", "## Passive mechanics or torque generators (angle-driven split)", "",
             split["verdict"], ""]
    if not split["ok"]:
        return "\n".join(lines)
    ad = split["angle_driven_run"]
    lines += [
        "Angle-driven model: every joint from the recording's smoothing splines, the matched "
        "contact and wobbling masses (Wilson et al. 2006). Both models are processed like the "
        "recording; values at takeoff are read at the recorded takeoff frame. Floors from "
        f"{split['draws']} noisy copies of the matched simulation "
        f"({1000 * split['noise_sigma_m']:.1f} mm): the match's is the noise floor; the "
        "angle-driven model's is its rms miss of "
        "each copy when driven by that copy's processed angles (bias included). Contact: "
        f"recorded {split['recorded_contact_time_s']:.3f} s, match "
        f"{split['torque_driven_contact_time_s']:.3f} s, angle-driven "
        f"{ad['contact_time_s']:.3f} s.", ""]
    if figure:
        lines += [f"![split]({figure})", ""]
    lines += ["| channel | recorded | match: residual (floor, floors) | "
              "angle-driven: residual (floor, floors) |", "|---|---|---|---|"]
    for r in split["rows"]:
        rec = "" if r["recorded"] is None else f"{r['recorded']:.3g}"
        cells = [f"{r[f'{m}_residual']:+.3g} ({r[f'{m}_floor']:.2g}, "
                 f"{r[f'{m}_floor_units']:.1f})" for m in SPLIT_MODELS]
        lines.append(f"| {r['channel']} | {rec} | " + " | ".join(cells) + " |")
    ratio = [r["angle_driven_floor"] / r["torque_driven_floor"] for r in split["rows"]]
    lines += ["", f"A model reproduces the recording when every row is under "
              f"{split['threshold_floor_units']:g} of its floors. The angle-driven floors are "
              f"{min(ratio):.1f}-{max(ratio):.1f} x the match's: the split sees a gap in the "
              "passive mechanics only when it stands out of that wider floor.", ""]
    return "\n".join(lines)
