"""The study report: tables, onset sensitivity, figures and the paper's pattern, checked."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np

from highjump.checks.energy import energy_budget
from highjump.checks.rotation import rotation_sources
from highjump.physics.activation import shift_timings
from highjump.physics.torque_generators import GENERATOR_NAMES
from highjump.studies.energy_table import budget_row, energy_markdown, write_energy_table
from highjump.studies.objectives import (
    AM_TOLERANCE_PCT,
    FORCE_PENALTY_M_PER_BW,
    LIMITS_DEG,
    MatchedModel,
    study_evaluator,
)
from highjump.studies.rotation_table import (
    rotation_cost_markdown,
    rotation_markdown,
    rotation_row,
    write_rotation_table,
)
from highjump.studies.tables import _study_x, markdown, write_tables

SHIFT_S = 0.005


def sensitivity(model: MatchedModel, x: np.ndarray) -> list[dict]:
    """Each generator's timing (onset and fall start) shifted by +-5 ms from x: change of the
    Opt 3 score."""
    base = model.outcome(x, 3)
    rows = []
    for name in GENERATOR_NAMES:
        changes = []
        for shift in (+SHIFT_S, -SHIFT_S):
            o = model.outcome(shift_timings(x, {name: shift}), 3)
            changes.append((o.score_m - base.score_m, o.peak_height_m - base.peak_height_m,
                            o.angular_momentum_kg_m2_s - base.angular_momentum_kg_m2_s))
        c = np.array(changes)
        rows.append({"generator": name,
                     "score_change_plus_5ms_m": c[0, 0], "score_change_minus_5ms_m": c[1, 0],
                     "mean_abs_score_change_m": float(np.mean(np.abs(c[:, 0]))),
                     "mean_abs_peak_height_change_m": float(np.mean(np.abs(c[:, 1]))),
                     "mean_abs_angular_momentum_change_kg_m2_s": float(np.mean(np.abs(c[:, 2])))})
    return sorted(rows, key=lambda r: -r["mean_abs_score_change_m"])


def cross_scores(model: MatchedModel, xs: dict) -> dict:
    """Every study's solution scored on every study's objective: {objective: {solution: m}}.

    A solution found for a stricter objective that beats a looser objective's own solution
    on the looser objective shows that the looser search stopped short of its optimum.
    """
    X = np.array([xs[j] for j in xs])
    return {i: dict(zip(xs, map(float, study_evaluator(model, i).evaluate_batch(X)),
                        strict=True)) for i in xs}


def convergence_checks(cross: dict) -> list[str]:
    lines = []
    for i, row in cross.items():
        better = {j: v for j, v in row.items() if j != i and v > row[i] + 1e-9}
        if better:
            j = max(better, key=better.get)
            gap_mm = 1e3 * (better[j] - row[i])
            lines.append(f"Opt {i} stopped short of its optimum: Opt {j}'s solution scores "
                         f"{better[j]:.3f} m on Opt {i}'s objective, {gap_mm:.1f} mm above "
                         f"Opt {i}'s own {row[i]:.3f} m")
    return lines


def _best_run(summary: dict) -> str:
    """The best run's name, with its gain over the main run when it is another."""
    best = summary.get("best_run", "main")
    runs = summary.get("runs", {})
    if best == "main" or "main" not in runs or best not in runs:
        return best
    gain_mm = 1e3 * (runs[best]["objective_m"] - runs["main"]["objective_m"])
    return f"{best} ({gain_mm:+.1f} mm over main)"


def _figure4(xs: dict, path: Path, takeoffs: dict | None = None) -> Path:
    """Knee activations of Opt 1, 3 and 4; ``takeoffs`` {opt number: contact time s}."""
    from highjump.figures.activations import knee_activation_figure, save

    takeoffs = takeoffs or {}
    fig = knee_activation_figure({f"Opt {k}": xs[k] for k in (1, 3, 4)},
                                 {f"Opt {k}": takeoffs.get(k) for k in (1, 3, 4)},
                                 title="Figure 4: knee extensor and flexor activations "
                                       "of optimisations 1, 3 and 4")
    return save(fig, path, dpi=110)


def _contact_time_s(results: Path, kind: int) -> float | None:
    """An optimisation's contact time from its summary, to mark takeoff in the figures."""
    s = json.loads((results / "studies" / f"opt{kind}" / "summary.json").read_text())
    return s.get("contact_time_s")


def figure_markdown(results: Path) -> list[str]:
    """The report's figure section; copies the match's comparison.png beside the figures."""
    results = Path(results)
    figs = results / "figures"
    lines = ["## Figures", "",
             "![Figure 3](figures/figure3_opt4_activations.png)", "",
             "![Figure 4](figures/figure4_knee_activations.png)", ""]
    comparison = results / "match" / "comparison.png"
    if comparison.exists():
        figs.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(comparison, figs / "match_comparison.png")
        lines += ["The matching simulation's trunk and joint angles (lines) against the "
                  "recording's (dots) over the contact phase:", "",
                  "![Match against the recording](figures/match_comparison.png)", ""]
    lines += [*[f"![Opt {k}](figures/opt{k}_takeoff.png)" for k in (1, 2, 3, 4)],
              "", "![Match](figures/match_takeoff.png)", ""]
    return lines


def _amount(v: float) -> str:
    """One decimal, or two significant figures for a hair's breadth (0.00043)."""
    return f"{v:.1f}" if abs(v) >= 0.05 else f"{v:.2g}"


def _by_how_much(row: dict, h_rec: float) -> str:
    """How far a table row lies beyond each constraint it breaks."""
    parts = []
    for col in row["violations"]:
        if col == "angular_momentum_kg_m2_s":
            pct = 100 * abs(row[col] - h_rec) / abs(h_rec) - AM_TOLERANCE_PCT
            parts.append(f"angular momentum {_amount(pct)} % outside +-{AM_TOLERANCE_PCT:g} %")
        else:
            joint = "knee" if col.startswith("knee") else "ankle"
            parts.append(f"{col.removesuffix('_deg').replace('_', ' ')} "
                         f"{_amount(row[col] - LIMITS_DEG[joint])} deg beyond "
                         f"{LIMITS_DEG[joint]:g}")
    return ", ".join(parts)


def pattern_checks(t2: list[dict], t3: list[dict], h_rec: float) -> list[tuple[str, bool, str]]:
    rows = {r["row"]: r for r in t2}
    h = [rows[f"Opt {k}"]["peak_height_m"] for k in (1, 2, 3, 4)]
    checks = [("peak height Opt 1 > Opt 2 > Opt 3 > Opt 4", h[0] > h[1] > h[2] > h[3],
               " > ".join(f"{v:.3f}" for v in h) + " m (paper 2.37 > 2.21 > 2.14 > 1.99)")]
    am1 = rows["Opt 1"]["angular_momentum_kg_m2_s"]
    checks.append(("Opt 1 angular momentum well above the recording's", am1 > 1.5 * h_rec,
                   f"{am1:.1f} vs {h_rec:.1f} kg m^2/s (paper 55.0 vs 23.4)"))
    o2 = rows["Opt 2"]
    broke = any(c in o2["violations"] for c in ("knee_flight_deg", "ankle_flight_deg"))
    checks.append(("Opt 2 breaks the anatomical limits in flight", broke,
                   f"knee {o2['knee_flight_deg']:.0f}, ankle {o2['ankle_flight_deg']:.0f} deg "
                   f"(paper 427, 777)"))
    p3 = [r for r in t3 if r["row"].startswith("Opt 3 ") and not r["row"].endswith("none")]
    p4 = [r for r in t3 if r["row"].startswith("Opt 4 ") and not r["row"].endswith("none")]
    n3 = sum(bool(r["violations"]) for r in p3)
    n4 = sum(bool(r["violations"]) for r in p4)
    worst4 = [f"{r['row'].removeprefix('Opt 4 ')}: {_by_how_much(r, h_rec)}" for r in p4
              if r["violations"]]
    checks.append(("Opt 3's +-5 ms perturbations break constraints, Opt 4's do not",
                   n3 > 0 and n4 == 0,
                   f"{n3} of 4 Opt 3 perturbations and {n4} of 4 Opt 4 perturbations violate "
                   f"(paper 4 and 0)" + (f"; Opt 4 {'; '.join(worst4)}" if worst4 else "")))
    m = rows["Match"]["peak_height_m"]
    checks.append(("Opt 4 close to the match", abs(h[3] - m) <= 0.05,
                   f"{h[3]:.2f} vs {m:.2f} m (paper 1.99 vs 1.99)"))
    return checks


def write_report(results="results") -> Path:
    from highjump.figures.activations import plot_activation_profiles
    from highjump.figures.rotation import plot_rotation_sources
    from highjump.figures.takeoff import plot_takeoff

    results = Path(results)
    tables = write_tables(results)
    force_limit = tables["force_limit_bw"]  # the studies' (highjump.studies.tables)
    model = MatchedModel(results / "match" / "summary.json", force_limit_bw=force_limit)
    xs = {k: _study_x(results, k) for k in (1, 2, 3, 4)}
    figs = results / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    takeoffs = {k: _contact_time_s(results, k) for k in (1, 2, 3, 4)}
    plot_activation_profiles(xs[4], figs / "figure3_opt4_activations.png",
                             title="Figure 3: activation profiles of the robust optimisation",
                             takeoff_time=takeoffs[4])
    _figure4(xs, figs / "figure4_knee_activations.png", takeoffs)
    sim = model.simulator
    budgets, rotations = [], {}
    for label, x, name in [("Match", model.match_parameters, "match"),
                           *[(f"Opt {k}", xs[k], f"opt{k}") for k in (1, 2, 3, 4)]]:
        run = sim.run(x)
        plot_takeoff(sim, run, figs / f"{name}_takeoff.png")
        budgets.append(budget_row(label, energy_budget(sim, x, run.histories)))
        rotations[label] = rotation_sources(sim, x, run.histories)
    write_energy_table(budgets, results / "tables" / "energy_budget.csv")
    rotation_rows = [rotation_row(k, v) for k, v in rotations.items()]
    write_rotation_table(rotation_rows, results / "tables" / "rotation_sources.csv")
    plot_rotation_sources(rotations, figs / "rotation_sources.png")
    sens = sensitivity(model, xs[3])
    with open(results / "tables" / "sensitivity.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(sens[0]))
        w.writeheader()
        w.writerows(sens)
    cross = cross_scores(model, xs)
    short = convergence_checks(cross)
    h_rec = tables["recorded_angular_momentum_kg_m2_s"]
    checks = pattern_checks(tables["table2"], tables["table3"], h_rec)
    studies = {k: json.loads((results / "studies" / f"opt{k}" / "summary.json").read_text())
               for k in (1, 2, 3, 4)}
    match = json.loads((results / "match" / "summary.json").read_text())
    lines = [
        "# highjump study report", "",
        "Recording: **SYNTHETIC** (made by the project's reference model; see "
        "highjump/data/recordings). Athlete: synthetic elite male (estimates).", "",
        f"Matching simulation: difference score {match['score_pct']:.1f} % (paper 7.8 %), "
        f"peak height {match['peak_height_m']:.3f} m vs recorded "
        f"{match['recorded_peak_height_m']:.3f} m; {match['evaluations']} simulations.", "",
        *([f"**Force limit (not in the paper):** every optimisation also loses "
           f"{FORCE_PENALTY_M_PER_BW} m per body weight that the peak vertical ground force "
           f"exceeds {force_limit:g} body weights (the scores below include it).", ""]
          if force_limit is not None else []),
        markdown(tables["table2"], "Table 2. The matching simulation and the four "
                 "optimisations"),
        markdown(tables["table3"], "Table 3. Effect of +-5 ms onset perturbations on "
                 "optimisations 3 and 4"),
        "## Plausibility audit", "",
        "Each row re-run and audited (`highjump audit`: ground force, loading, foot travel, "
        "mass-centre drop, torques against their maxima, energy budget; ranges and sources in "
        "highjump/data/audit_ranges.toml). Implausible rows:", "",
        *([f"- **{r['row']}**: {', '.join(r['implausible'])}"
           for r in tables["table2"] + tables["table3"] if r.get("implausible")]
          or ["- none"]),
        "", *energy_markdown(budgets),
        *rotation_markdown(rotation_rows, rotations),
        *rotation_cost_markdown(results),
        "## The paper's pattern", "",
        *[f"- {'yes' if ok else '**no**'}: {name}: {detail}" for name, ok, detail in checks],
        "", "## Optimisation runs", "",
        "| | optimiser | budget | simulations | minutes | repeat spread of peak height [m] "
        "| best run |",
        "|---|---|---|---|---|---|---|",
        *[f"| Opt {k} | {s.get('optimiser', 'anneal')} | {s['budget']} | {s['simulations']} | "
          f"{s['minutes']:.1f} | "
          f"{s['repeat_spread_peak_height_m']:.3f} | {_best_run(s)} |"
          for k, s in studies.items()],
        "", "(A run `restart_from_optJ` is `highjump optimise N --restart`: from Opt J's "
        "solution, which scored higher on this objective than the study's own; "
        "`restart_from_<strategy>_<start>` the same from a run of another search, "
        "`--restart-from FILE` (e.g. full-budget repeats); `finish_rk4` a hybrid study's "
        "best point annealed once more with RK4 (`--rk4-finish`); none of them repeats.)",
        "", "## Each solution on each objective [m]", "",
        "Rows: the objective; columns: the solution. The diagonal is each study's own "
        "result; an entry above it means that study's search stopped short.", "",
        "| objective | " + " | ".join(f"Opt {j} solution" for j in cross) + " |",
        "|---|" + "---|" * len(cross),
        *[f"| Opt {i} | " + " | ".join(f"**{v:.3f}**" if j == i else f"{v:.3f}"
                                       for j, v in row.items()) + " |"
          for i, row in cross.items()],
        "", *([f"- {line}" for line in short] or ["- every study's own solution is the best "
                                                  "of the four on its objective"]),
        "", "## Onset sensitivity (from Opt 3, +-5 ms per generator)", "",
        "| generator | mean abs score change [m] | mean abs peak height change [m] | "
        "mean abs angular momentum change [kg m^2/s] |", "|---|---|---|---|",
        *[f"| {r['generator']} | {r['mean_abs_score_change_m']:.3f} | "
          f"{r['mean_abs_peak_height_change_m']:.3f} | "
          f"{r['mean_abs_angular_momentum_change_kg_m2_s']:.2f} |" for r in sens],
        "", "The paper found the knee and hip extensors most sensitive; here the top two are "
        f"{sens[0]['generator']} and {sens[1]['generator']}.", "",
        *figure_markdown(results),
    ]
    path = results / "report.md"
    path.write_text("\n".join(lines))
    return path


if __name__ == "__main__":
    print(write_report())
