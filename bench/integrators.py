"""The step schemes side by side (highjump.runtime.integrator): RK4 at the default step against
the hybrid (RK4 through contact events, RKC2 over 2 ms where the contact is quiet).

- accuracy: each scheme's peak height against RK4 at 0.05 ms on the shipped standard match and
  Opt 1-4 (the optimised takeoffs, slap included) and on the subject's perturbed controls, and
  the contact time against RK4 at the same step;
- cost: right-hand sides per takeoff (4 per RK4 step, stages + 1 per RKC2 step, an undone
  coarse attempt as much);
- speed, runs of the two schemes alternating and each ratio taken pair by pair: whole
  takeoffs per second on one core and on two Numba threads (no reuse of stored starts), and
  Opt 1 / Opt 4 annealing inside a study (with reuse, as a study runs it; bench.annealing).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench import annealing
from bench.throughput import batch_rate, perturbed_controls, serial_rate

STANDARD = Path(__file__).resolve().parent.parent / "docs" / "results" / "standard"
FINE_STEP_S = 5e-5
SCHEMES = ("rk4", "hybrid")


def rhs_per_takeoff(result, scheme=None) -> int:
    """Right-hand sides of a run, from its histories: 4 an RK4 step, stages + 1 a coarse step
    of `scheme` (default the hybrid's; each holds coarse - 1 interpolated rows), tried and
    undone ones included (at most stages + 1 each), less one for each step whose first stage
    was computed already (the step after a coarse step, the RK4 step after an undone one).
    The integration's, the RK4 steps of the 2 ms that confirm the takeoff included; the
    liftoff search after it (takeoff_outputs: 4 per Newton sub-step, at most 8, 2 more) costs
    either scheme the same."""
    from highjump.runtime.integrator import SCHEMES
    from highjump.runtime.simulation import confirmation_steps

    scheme = scheme or SCHEMES["hybrid"]
    rows = len(result.histories["time_s"]) - 1
    inside = int(np.sum(result.histories.get("interpolated", np.zeros(0))))
    coarse = inside // (scheme.coarse - 1)
    undone = int(np.sum(result.histories.get("coarse_undone", np.zeros(0))))
    dt = float(result.histories["time_s"][1])
    return (4 * (rows - scheme.coarse * coarse + confirmation_steps(dt))
            + scheme.stages * (coarse + undone))


def accuracy(subject) -> dict:
    from highjump.physics.activation import load_activations
    from highjump.studies.objectives import MatchedModel

    cases = []
    if (STANDARD / "match_summary.json").exists():
        model = MatchedModel(STANDARD / "match_summary.json")
        cases += [("standard " + n, model, model.match_parameters if n == "match"
                   else load_activations(STANDARD / f"{n}_activations.toml"))
                  for n in ("match", "opt1", "opt2", "opt3", "opt4")]
    model = subject.matched()
    cases += [(f"subject perturbed {k}", model, x)
              for k, x in enumerate(perturbed_controls(subject.controls, 8))]
    rows = []
    for label, model, x in cases:
        sim = model.simulator
        fine = subject_simulator(sim, FINE_STEP_S, "rk4").run(x, keep_histories=False)
        row = {"case": label}
        for scheme in SCHEMES:
            r = subject_simulator(sim, sim.step_s, scheme).run(x)
            row[f"{scheme}_peak_height_error_mm"] = 1e3 * (r.peak_height_m - fine.peak_height_m)
            row[f"{scheme}_contact_time_ms"] = 1e3 * r.contact_time_s
            row[f"{scheme}_rhs_per_takeoff"] = rhs_per_takeoff(r)
        rows.append(row)
    out = {"accuracy": rows}
    for scheme in SCHEMES:
        err = np.abs([r[f"{scheme}_peak_height_error_mm"] for r in rows])
        out[f"{scheme}_max_peak_height_error_mm"] = float(np.max(err))
        out[f"{scheme}_median_peak_height_error_mm"] = float(np.median(err))
        out[f"{scheme}_median_rhs_per_takeoff"] = float(np.median(
            [r[f"{scheme}_rhs_per_takeoff"] for r in rows]))
    return out


def subject_simulator(sim, step_s, scheme):
    """A simulator of `sim`'s model and touchdown at `step_s` with `scheme`, no reuse."""
    from highjump.runtime.simulation import Simulator

    return Simulator(sim.model, sim.touchdown, step_s=step_s, athlete=sim.athlete, reuse=False,
                     integrator=scheme)


def speed(subject, repeats: int) -> dict:
    X = perturbed_controls(subject.controls, 64)
    figures = {k: {s: [] for s in SCHEMES} for k in ("serial", "two_threads", "opt1", "opt4")}
    for _ in range(max(1, min(repeats, 5))):
        for scheme in SCHEMES:
            sim = subject.simulator(integrator=scheme)
            figures["serial"][scheme].append(serial_rate(sim, X[:32], 1))
            figures["two_threads"][scheme].append(batch_rate(sim, X, 2, 1))
    for _ in range(max(1, min(repeats, 3))):
        for scheme in SCHEMES:
            for kind in (1, 4):
                rate, _, _ = annealing._run(subject, kind, annealing.EVALUATIONS[kind], True,
                                            integrator=scheme)
                figures[f"opt{kind}"][scheme].append(rate)
    out = {}
    for key, by in figures.items():
        rk4, hybrid = np.array(by["rk4"]), np.array(by["hybrid"])
        out[f"{key}_rk4_per_s"] = float(np.median(rk4))
        out[f"{key}_hybrid_per_s"] = float(np.median(hybrid))
        out[f"{key}_hybrid_over_rk4"] = float(np.median(hybrid / rk4))
    return out


def measure(subject, repeats: int) -> dict:
    return {**accuracy(subject), **speed(subject, repeats)}
