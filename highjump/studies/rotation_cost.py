"""`highjump rotation-cost`: what takeoff rotation costs in peak height (issue 8).

The paper's unconstrained Opt 1 took off with 55 kg m^2/s, twice the recording's 23.4, and
holding it to the recording's +-10 % cost 0.16 m (2.37 -> 2.21 m). Ours takes off with less
rotation than the recording. This measures why: for each target angular momentum, the Opt 2
objective with its band (+-10 % of the recording's angular momentum, 0.05 m per % beyond)
centred on the target instead of on the recording, and the studies' force limit, annealed
from the best known solution on that objective (the four studies' and the targets already
done: a continuation along the curve) at the studies' starting temperature (each target is a
new problem; the same budget for every target, the recording's included). The curve of peak height
against takeoff angular momentum says whether rotation buys height in this model, and the
rotation sources (highjump.checks.rotation) of each point say how it is made.

Each target is written to rotation_cost.json as it finishes; a rerun skips the done ones (and
refuses a file made with another budget, temperature or force limit unless fresh).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np

from highjump.checks.rotation import rotation_sources
from highjump.optimise import BUDGETS, optimiser_named, run_optimiser
from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS
from highjump.studies.objectives import MatchedModel, study_evaluator
from highjump.studies.restart import KINDS
from highjump.studies.run import RESULTS, T0_M, read_summary, study_dir, study_solution

# The paper's Opt 1 and Opt 2 (Table 2): (angular momentum kg m^2/s, peak height m).
PAPER_POINTS = {"Opt 1": (55.0, 2.37), "Opt 2": (23.4, 2.21)}
PAPER_RECORDED_AM = 23.4
DEFAULT_FACTORS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.4)  # x the recording's angular momentum


def _studies(results: Path) -> tuple[float | None, dict, dict]:
    """(their force limit, {"Opt k": (angular momentum, peak height)}, {kind: solution}) of
    the studies in `results`; refused when their force limits differ."""
    summaries = {}
    for k in KINDS:
        path = study_dir(k, results) / "summary.json"
        if path.exists():
            summaries[k] = (read_summary(path), path)
    if not summaries:
        raise ValueError(f"{results}: no study summary under studies/opt1-4; run "
                         f"`highjump optimise` first")
    limits = {k: s.get("force_limit_bw") for k, (s, _) in summaries.items()}
    if len(set(limits.values())) > 1:
        raise ValueError(f"{results}: the studies were run with different force limits "
                         f"{limits}; rerun them with one")
    points = {f"Opt {k}": (s.get("angular_momentum_kg_m2_s"), s.get("peak_height_m"))
              for k, (s, _) in summaries.items()}
    solutions = {k: study_solution(s, str(p)) for k, (s, p) in summaries.items()}
    return next(iter(limits.values())), points, solutions


def rotation_cost(results=RESULTS, factors=DEFAULT_FACTORS, budget: str = "quick",
                  evaluations: int | None = None, seed: int = 0, workers: int = 2,
                  progress: bool = True, t0_m: float = T0_M, fresh: bool = False) -> dict:
    """The sweep; returns {"points": [...], ...} as written to
    results/studies/rotation_cost/rotation_cost.json. The match is the results folder's
    (results/match/summary.json, as the report's); factor 1 (the recording's rotation, the
    curve's reference) is always included."""
    results = Path(results)
    if not any(abs(f - 1.0) < 1e-12 for f in factors):  # the curve's reference
        factors = (1.0, *factors)
    force_limit, study_points, solutions = _studies(results)
    out = results / "studies" / "rotation_cost"
    out.mkdir(parents=True, exist_ok=True)
    path = out / "rotation_cost.json"
    match_path = results / "match" / "summary.json"
    recorded = MatchedModel(match_path).recorded_angular_momentum
    problem = {"match_summary": str(match_path), "force_limit_bw": force_limit,
               "budget": budget, "t0_m": t0_m}
    done = {"points": []}
    if path.exists() and not fresh:
        done = json.loads(path.read_text())
        # the match is the results folder's own; the schedule and the limit must agree
        other = {k: done.get(k) for k in ("force_limit_bw", "budget", "t0_m")
                 if done.get(k) != problem[k]}
        old_am = done.get("recorded_angular_momentum_kg_m2_s")
        if old_am is None or abs(old_am - recorded) > 1e-9:  # the match was redone
            other["recorded_angular_momentum_kg_m2_s"] = old_am
        if other:
            raise ValueError(f"{path}: made with {other}, not {problem}; rerun with --fresh "
                             f"to start the sweep again")
    doc = {**problem, "recorded_angular_momentum_kg_m2_s": recorded,
           "paper_points": PAPER_POINTS, "study_points": study_points,
           "points": done["points"],
           "source": "highjump.studies.rotation_cost: Opt 2's band centred on each target, "
                     "annealed from the best known solution on it"}
    starts = {f"Opt {k}": x for k, x in solutions.items()}
    starts.update({f"target {p['target_kg_m2_s']:.1f}": np.array(p["x"]) for p in doc["points"]})
    annealer = optimiser_named("anneal")
    for i, factor in enumerate(factors):
        target = float(factor * recorded)
        if any(abs(p["target_kg_m2_s"] - target) < 1e-9 for p in doc["points"]):
            continue
        model = MatchedModel(match_path, force_limit_bw=doc["force_limit_bw"],
                             am_target_kg_m2_s=target)
        evaluator = study_evaluator(model, 2, workers)
        try:
            names = list(starts)
            values = evaluator.evaluate_batch(np.array([starts[n] for n in names]))
            best = names[int(np.argmax(values))]
            opt = annealer.cls.for_budget(np.clip(starts[best], LOWER_BOUNDS, UPPER_BOUNDS),
                                          LOWER_BOUNDS, UPPER_BOUNDS, BUDGETS[budget],
                                          seed=seed + i, objective_scale=t0_m,
                                          maxevl=evaluations)
            began = time.perf_counter()
            res = run_optimiser(opt, evaluator, progress=progress,
                                tag=f"rotation-cost:{target:.3f}")
        finally:
            evaluator.close()
        sim = model.simulator
        run = sim.run(res.x)  # with histories: the score and the rotation sources
        o = model.score(run, 2)
        src = rotation_sources(sim, res.x, run.histories)
        doc["points"].append({
            "target_kg_m2_s": target, "target_factor": float(factor), "start": best,
            "start_objective_m": float(np.max(values)), "objective_m": float(res.f),
            "peak_height_m": o.peak_height_m, "angular_momentum_kg_m2_s":
            o.angular_momentum_kg_m2_s, "am_penalty_m": o.am_penalty_m,
            "peak_vertical_force_bw": o.peak_vertical_force_bw,
            "force_penalty_m": o.force_penalty_m, "contact_time_s": o.contact_time_s,
            "knee_flight_deg": o.knee_flight_deg, "ankle_flight_deg": o.ankle_flight_deg,
            "evaluations": res.nfev, "minutes": (time.perf_counter() - began) / 60.0,
            "rotation_sources": src.as_dict(), "x": np.asarray(res.x).tolist()})
        starts[f"target {target:.1f}"] = np.asarray(res.x)
        path.write_text(json.dumps(doc, indent=1))
    doc["points"].sort(key=lambda p: p["target_kg_m2_s"])
    path.write_text(json.dumps(doc, indent=1))
    write_rotation_cost_csv(doc, out / "rotation_cost.csv")
    plot_rotation_cost(doc, out / "rotation_cost.png")
    return doc


CSV_COLUMNS = ("target_kg_m2_s", "angular_momentum_kg_m2_s", "peak_height_m", "objective_m",
               "am_penalty_m", "peak_vertical_force_bw", "contact_time_s", "knee_flight_deg",
               "ankle_flight_deg", "start", "evaluations")


def write_rotation_cost_csv(doc: dict, path: Path) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*CSV_COLUMNS, "vertical_force_rotation_kg_m2_s",
                    "horizontal_force_rotation_kg_m2_s"])
        for p in doc["points"]:
            r = p["rotation_sources"]
            w.writerow([p[c] for c in CSV_COLUMNS] + [r["vertical_kg_m2_s"],
                                                      r["horizontal_kg_m2_s"]])
    return path


def height_at_recorded_rotation(doc: dict) -> float:
    """The sweep's peak height at the target nearest the recording's angular momentum."""
    rec = doc["recorded_angular_momentum_kg_m2_s"]
    return min(doc["points"], key=lambda p: abs(p["target_kg_m2_s"] - rec))["peak_height_m"]


def plot_rotation_cost(doc: dict, path: Path) -> Path:
    """Peak height against takeoff angular momentum, relative to the optimum at the
    recording's rotation, beside the paper's Opt 1 and Opt 2 on the same relative scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from highjump.figures.activations import save

    pts = doc["points"]
    rec = doc["recorded_angular_momentum_kg_m2_s"]
    base = height_at_recorded_rotation(doc)
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    am = [p["angular_momentum_kg_m2_s"] / rec for p in pts]
    ax.plot(am, [1e2 * (p["peak_height_m"] - base) for p in pts], "o-", color="tab:blue",
            label="this model (SYNTHETIC athlete), best height at each rotation")
    for name, (l_, h) in doc.get("study_points", {}).items():
        if l_ is not None and h is not None and name in ("Opt 1", "Opt 2"):
            ax.plot(l_ / rec, 1e2 * (h - base), "D", color="0.35", ms=6)
            ax.annotate(f"our {name}", (l_ / rec, 1e2 * (h - base)), fontsize=8,
                        textcoords="offset points", xytext=(6, 4))
    p1, p2 = PAPER_POINTS["Opt 1"], PAPER_POINTS["Opt 2"]
    ax.plot([p2[0] / PAPER_RECORDED_AM, p1[0] / PAPER_RECORDED_AM],
            [0.0, 1e2 * (p1[1] - p2[1])], "s--", color="tab:red",
            label="the paper: Opt 2 (band on the recording) and Opt 1 (free)")
    ax.axvspan(0.9, 1.1, color="0.85", lw=0, label="Opt 2's band: recording +-10 %")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("takeoff angular momentum / the recording's")
    ax.set_ylabel("peak height - at the recording's rotation [cm]")
    ax.set_title("What takeoff rotation costs", fontsize=11)
    ax.legend(fontsize=8, frameon=False, loc="best")
    fig.tight_layout()
    return save(fig, path)
