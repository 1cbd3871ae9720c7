"""The study report's rotation section: where each solution's takeoff angular momentum comes
from (highjump.checks.rotation), as a table, a CSV, a figure and a sentence for Opt 1."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from highjump.checks.rotation import TERMS, RotationSources, rotation_sentence
from highjump.studies.energy_table import write_rows_csv

COLUMNS = (
    ("touchdown_kg_m2_s", "at touchdown"),
    ("toe_vertical_kg_m2_s", "toe, vertical force"),
    ("heel_vertical_kg_m2_s", "heel, vertical force"),
    ("toe_horizontal_kg_m2_s", "toe, horizontal force"),
    ("heel_horizontal_kg_m2_s", "heel, horizontal force"),
    ("takeoff_kg_m2_s", "at takeoff"),
    ("residual_kg_m2_s", "closure residual"),
)


def rotation_row(label: str, s: RotationSources) -> dict:
    return {"row": label, "touchdown_kg_m2_s": s.touchdown_kg_m2_s,
            **{f"{k}_kg_m2_s": s.sources_kg_m2_s[k] for k in TERMS},
            "vertical_kg_m2_s": s.vertical_kg_m2_s, "horizontal_kg_m2_s": s.horizontal_kg_m2_s,
            "takeoff_kg_m2_s": s.takeoff_kg_m2_s, "residual_kg_m2_s": s.residual_kg_m2_s}


def write_rotation_table(rows: list[dict], path: Path) -> Path:
    return write_rows_csv(rows, path)


def rotation_markdown(rows: list[dict], sources: dict[str, RotationSources]) -> list[str]:
    """The report's section: one column per solution, one row per source (kg m^2/s)."""
    out = ["## Where the rotation comes from", "",
           "Angular momentum about the mass centre, forward positive [kg m^2/s]: at touchdown, "
           "the part of its change made by each ground-force component's moment about the mass "
           "centre (gravity has none), and at takeoff (highjump/checks/rotation.py; RK4-stage "
           "quadrature; tables/rotation_sources.csv). A foot ahead of the mass centre pushing "
           "up turns the body backward; braking below it turns it forward: the takeoff value "
           "is the small difference of the two.", "",
           "| | " + " | ".join(r["row"] for r in rows) + " |",
           "|---|" + "---|" * len(rows)]
    for key, label in COLUMNS:
        fmt = "{:.2g}" if key == "residual_kg_m2_s" else "{:.1f}"
        out.append(f"| {label} | " + " | ".join(fmt.format(r[key]) for r in rows) + " |")
    if "Match" in sources and "Opt 1" in sources:
        out += ["", rotation_sentence(sources["Match"], sources["Opt 1"])]
    return out + ["", "![Where the rotation is made](figures/rotation_sources.png)", ""]


def rotation_cost_markdown(results: Path) -> list[str]:
    """The rotation-cost sweep's section (`highjump rotation-cost`), when it has been run;
    copies its figure beside the report's."""
    folder = Path(results) / "studies" / "rotation_cost"
    path = folder / "rotation_cost.json"
    if not path.exists():
        return []
    from highjump.studies.rotation_cost import height_at_recorded_rotation

    doc = json.loads(path.read_text())
    base = height_at_recorded_rotation(doc)
    figs = Path(results) / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    if (folder / "rotation_cost.png").exists():
        shutil.copyfile(folder / "rotation_cost.png", figs / "rotation_cost.png")
    out = ["## What rotation costs", "",
           "`highjump rotation-cost`: the best peak height at each target takeoff angular "
           "momentum (Opt 2's +-10 % band centred on the target; the studies' force limit; "
           f"budget {doc['budget']}; studies/rotation_cost/). The paper: 2.21 m held to the "
           "recording's 23.4 kg m^2/s +-10 %, 2.37 m free at 55.", "",
           "| target [kg m^2/s] | takeoff angular momentum [kg m^2/s] | peak height [m] | "
           "vs at the recording's rotation [mm] | vertical force's part [kg m^2/s] | "
           "horizontal force's part [kg m^2/s] | contact time [s] |",
           "|---|---|---|---|---|---|---|"]
    for q in doc["points"]:
        r = q["rotation_sources"]
        out.append(f"| {q['target_kg_m2_s']:.1f} | {q['angular_momentum_kg_m2_s']:.1f} | "
                   f"{q['peak_height_m']:.3f} | {1e3 * (q['peak_height_m'] - base):+.0f} | "
                   f"{r['vertical_kg_m2_s']:.0f} | {r['horizontal_kg_m2_s']:.0f} | "
                   f"{q['contact_time_s']:.4f} |")
    return out + ["", "![What rotation costs](figures/rotation_cost.png)", ""]
