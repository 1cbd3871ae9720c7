"""`make bench` (python -m bench): the benchmark suite, side by side in one run.

Sections (each a module of bench/): kernels (us per right-hand side and its parts, the
generated sparse solve against the dense Cholesky and LAPACK), throughput (takeoffs per
second on one core and both, by batch size, by step with the peak-height error each step
costs, the studies' objectives), integrators (RK4 against the hybrid step scheme: accuracy,
right-hand sides, takeoffs and annealing evaluations per second, paired), startup (derive,
first Numba compile, cached start), flops (the generated code's operation count against the
machine's measured limits), alternatives (the same model through SymPy lambdify + scipy
solve_ivp, and the rigid chain in MuJoCo, each at its own 1 mm accuracy) and diagnosis (a
comparison with the recording, and the gap diagnosis's annealing fit per second). Every
figure is the median of repeats in this run. Writes <out>/bench.json and <out>/bench.md (the
table the README shows).
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import json
import platform
from pathlib import Path

SECTIONS = ("kernels", "throughput", "integrators", "startup", "flops", "alternatives",
            "diagnosis")


def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    import numba

    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "numba": numba.__version__, "numba_threads": numba.config.NUMBA_NUM_THREADS}


def alternatives(subject, repeats) -> dict:
    """The helpers' routes, each optional: a route whose module or library is missing is
    reported as skipped with the reason, not as a failure."""
    out = {}
    for name in ("lambdify_route", "mujoco_route"):
        try:
            module = importlib.import_module(f"bench.alternatives.{name}")
        except ImportError as exc:
            out[name] = {"skipped": str(exc)}
            continue
        out[name] = module.run(subject.simulator(), subject.controls, repeats)
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog="python -m bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=7, help="repeats per figure (median)")
    parser.add_argument("--match", help="time the matched model of this match summary "
                        "(default: the shipped docs/results/quick match)")
    parser.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS))
    parser.add_argument("--out", default="results/bench", help="folder for bench.json, bench.md")
    args = parser.parse_args(argv)

    from bench import flops, kernels, report, startup, throughput
    from bench.subject import load_subject

    subject = load_subject(args.match)
    sim = subject.simulator()
    figures = {"date": datetime.datetime.now().isoformat(timespec="minutes"),
               "machine": machine(), "subject": subject.label, "step_s": sim.step_s,
               "command": "make bench"}
    if "kernels" in args.sections or "flops" in args.sections:
        figures["kernels"] = kernels.measure(sim, subject.controls, args.repeats)
    if "throughput" in args.sections:
        figures["throughput"] = throughput.measure(subject, args.repeats)
    if "integrators" in args.sections:
        from bench import integrators

        figures["integrators"] = integrators.measure(subject, args.repeats)
    if "startup" in args.sections:
        figures["startup"] = startup.measure()
    if "flops" in args.sections:
        figures["flops"] = flops.measure(figures["kernels"]["rhs_us"])
    if "alternatives" in args.sections:
        figures["alternatives"] = alternatives(subject, max(3, args.repeats // 2))
    if "diagnosis" in args.sections:
        from bench import diagnosis

        figures["diagnosis"] = diagnosis.measure(subject, args.repeats)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(figures, indent=1))
    table = report.markdown(figures)
    (out / "bench.md").write_text(table)
    print(table)
    print(f"wrote {out / 'bench.json'} and {out / 'bench.md'}")


if __name__ == "__main__":
    main()
