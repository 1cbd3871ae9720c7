"""The energy budget of every solution, for the study report (issue 8, item 3).

Each row is one takeoff: the work done on the skeleton by the ten torque generators, the
angle-driven elbow and free knee, the ground (toe and heel: energy lost in contact), the
wobbling-mass dampers and the passive limits, against the change of kinetic, potential and
wobbling-spring energy, and the residual; the generators' internal SEC damping beside them
(highjump.checks.energy).
"""

from __future__ import annotations

import csv
from pathlib import Path

from highjump.checks.energy import EnergyBudget

COLUMNS = (
    ("generators_j", "torque generators [J]"),
    ("positive_generator_work_j", "of which positive [J]"),
    ("prescribed_joints_j", "elbow and free knee [J]"),
    ("contact_j", "ground (toe + heel) [J]"),
    ("wobbling_dampers_j", "wobbling dampers [J]"),
    ("effect_torques_j", "effect torques [J]"),
    ("kinetic_energy_change_j", "change of kinetic [J]"),
    ("potential_energy_change_j", "change of potential [J]"),
    ("wobbling_spring_change_j", "change of wobbling springs [J]"),
    ("residual_pct", "residual [%]"),
    ("cc_damping_j", "SEC damping inside the generators [J]"),
    ("cc_damping_share_pct", "SEC damping / positive generator work [%]"),
)


def budget_row(label: str, b: EnergyBudget) -> dict:
    return {"row": label,
            "generators_j": b.generator_total_j,
            "positive_generator_work_j": sum(max(v, 0.0) for v in b.generator_work_j.values()),
            "prescribed_joints_j": sum(b.prescribed_work_j.values()),
            "contact_j": sum(b.contact_work_j.values()),
            "wobbling_dampers_j": b.wobbling_damper_work_j,
            "effect_torques_j": b.effect_torque_work_j,
            "kinetic_energy_change_j": b.kinetic_energy_change_j,
            "potential_energy_change_j": b.potential_energy_change_j,
            "wobbling_spring_change_j": b.wobbling_spring_energy_change_j,
            "residual_pct": 100.0 * b.relative_residual,
            "cc_damping_j": sum(b.cc_damping_dissipation_j.values()),
            "cc_damping_share_pct": 100.0 * b.cc_damping_share,
            **{f"{name}_work_j": w for name, w in b.generator_work_j.items()}}


def write_energy_table(rows: list[dict], path: Path) -> Path:
    """Every row with every generator's work, as CSV."""
    return write_rows_csv(rows, path)


def write_rows_csv(rows: list[dict], path: Path) -> Path:
    """Rows of one report table (dicts with the same keys) as CSV, the keys as header."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    return path


def energy_markdown(rows: list[dict]) -> list[str]:
    """The report's section: one column per solution, one row per term."""
    out = ["## Energy budget over the contact", "",
           "Work on the skeleton by every force but gravity against the change of mechanical "
           "energy (highjump/checks/energy.py; RK4-stage quadrature). The damping across "
           "each SEC (Kelvin-Voigt) is inside the generators (their SEC torque is what the "
           "skeleton feels), so it is shown beside the balance, not in it. Each generator's "
           "work: tables/energy_budget.csv.", "",
           "| | " + " | ".join(r["row"] for r in rows) + " |",
           "|---|" + "---|" * len(rows)]
    for key, label in COLUMNS:
        fmt = "{:.3f}" if key == "residual_pct" else "{:.0f}" if key.endswith("_j") else \
            "{:.1f}"
        out.append(f"| {label} | " + " | ".join(fmt.format(r[key]) for r in rows) + " |")
    return out + [""]
