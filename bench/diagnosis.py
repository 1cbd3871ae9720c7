"""What the gap diagnosis costs: one comparison of a simulation with the recording, and the
annealing on the compared channels (`--anneal-fit`) per second, on one core.

A comparison samples the simulation at the recording's frames (flight on to the last one),
smooths it as the recording was smoothed and computes the compared channels, so the
diagnosis's fits pay it on every evaluation on top of the simulation. `processing_ms` times
it with the simulation reused (unchanged controls: a stored run), `anneal_fit_per_s` the
annealer's evaluations in a fit from the match (new simulations, most of them sharing a
start with a stored one). `python -m bench.diagnosis` prints them; `make bench` has them as
its `diagnosis` section.
"""

from __future__ import annotations

import argparse
import json
import time

from bench.timing import median_time


def measure(subject, repeats: int, evaluations: int = 1000) -> dict:
    from highjump.diagnosis.anneal_fit import anneal_fit
    from highjump.diagnosis.comparison import Comparison
    from highjump.match.objective import read_recording

    matched = subject.matched(reuse=True)
    sim = matched.simulator
    controls = sim.feasible_controls(matched.match_parameters)
    comp = Comparison.build(sim, controls, read_recording(matched.recording),
                            matched.processed, draws=10, seed=0)
    comp.residual(sim, controls)  # compile, and the run stored
    per = median_time(lambda: [comp.residual(sim, controls) for _ in range(10)], repeats) / 10
    start = time.perf_counter()
    fit = anneal_fit(comp, sim, controls, matched.factors, evaluations, seed=0)
    elapsed = time.perf_counter() - start
    return {"processing_ms": 1e3 * per, "anneal_fit_evaluations": fit.evaluations,
            "anneal_fit_per_s": fit.evaluations / elapsed,
            "anneal_fit_rms_floor": [fit.rms_before_floor, fit.rms_after_floor]}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m bench.diagnosis", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--match", help="the match summary (default: the shipped quick match)")
    parser.add_argument("--repeats", type=int, default=5, help="repeats (median)")
    parser.add_argument("--evaluations", type=int, default=1000,
                        help="evaluations of the timed annealing fit")
    args = parser.parse_args(argv)
    from bench.subject import load_subject

    print(json.dumps(measure(load_subject(args.match), args.repeats, args.evaluations),
                     indent=1))


if __name__ == "__main__":
    main()
