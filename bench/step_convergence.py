"""`make convergence`: the step-size study behind the default integration step.

Runs a takeoff (the starting guess, or a match's matched model) at halving steps and prints
a Markdown table of peak height, contact time, takeoff angular momentum and cost against the
finest step.
"""

from __future__ import annotations

import argparse
import time

from highjump.api import load_simulator
from highjump.physics.activation import STARTING_GUESS_PATH, load_activations

STEPS_S = (1e-3, 5e-4, 4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.step_convergence",
                                     description=__doc__)
    parser.add_argument("--activations", help="activation file (default: starting guess)")
    parser.add_argument("--match", help="a match's summary.json: run the matched model (its "
                        "recording's touchdown and splines, its stiffnesses and activations)")
    args = parser.parse_args(argv)
    controls = load_activations(args.activations or STARTING_GUESS_PATH)
    if args.match:
        from highjump.studies.objectives import MatchedModel

        controls = MatchedModel(args.match).match_parameters
    rows = []
    for step in STEPS_S:
        if args.match:
            sim = MatchedModel(args.match, step_s=step).simulator
        else:
            sim = load_simulator(step_s=step)
        sim.cache = None  # time whole runs, not a stored one
        result = sim.run(controls, keep_histories=False)
        start = time.perf_counter()
        sim.run(controls, keep_histories=False)
        rows.append((step, result, time.perf_counter() - start))
    ref = rows[-1][1]
    print("| step (ms) | status | peak height (m) | difference from finest (mm) | "
          "contact time (s) | angular momentum (kg m^2/s) | one simulation (ms) |")
    print("|---|---|---|---|---|---|---|")
    for step, r, cost in rows:
        diff = (r.peak_height_m - ref.peak_height_m) * 1e3 if r.ok else float("nan")
        print(f"| {step * 1e3:g} | {r.status if r.ok else 'failed: ' + r.status} | "
              f"{r.peak_height_m:.5f} | {diff:+.3f} | {r.contact_time_s:.4f} | "
              f"{r.angular_momentum_kg_m2_s:.3f} | {cost * 1e3:.2f} |")


if __name__ == "__main__":
    main()
