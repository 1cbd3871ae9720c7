"""The study report's rotation section: where each solution's takeoff angular momentum comes
from (highjump.checks.rotation), as a table, a CSV, a figure and a sentence for Opt 1."""

from __future__ import annotations

import csv
from pathlib import Path

from highjump.checks.rotation import TERMS, RotationSources, rotation_sentence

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
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return path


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
