"""`make match`: anneal a simulation to a recorded trial and write results/match/."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import time
from pathlib import Path

import numpy as np

from highjump.match.objective import (
    LOWER,
    PARAMETER_NAMES,
    STIFFNESS_NAMES,
    UPPER,
    MatchObjective,
    simulated_angles_deg,
)
from highjump.match.score import COMPONENTS, HEIGHT_TOLERANCE_M, SCORED_JOINTS
from highjump.optimise import BUDGETS, PoolEvaluator, SerialEvaluator, ThreadedEvaluator, anneal
from highjump.optimise.checkpoint import refuse_to_overwrite
from highjump.physics.activation import STARTING_GUESS_PATH, load_activations, save_activations

DEFAULT_RECORDING = (Path(__file__).resolve().parent.parent / "data" / "recordings"
                     / "trial_main.csv")
# Initial temperature in objective units (% of score): a 1 % worse trial is first accepted
# with probability exp(-1/T0) = 0.6.
T0 = 2.0


def start_point(activations_path=None) -> np.ndarray:
    acts = load_activations(activations_path or STARTING_GUESS_PATH)
    return np.concatenate([acts, np.ones(len(STIFFNESS_NAMES))])


def run_match(recording=DEFAULT_RECORDING, out_dir="results/match", budget="quick", seed=0,
              workers=1, resume=False, start=None, progress=True, athlete=None,
              fresh=False, effects=None, evaluations=None, force_plate=None,
              integrator="rk4", threads=1) -> dict:
    """Anneal the match; refuses to start over on an unfinished checkpoint unless `fresh`.
    `effects` (an EffectSet) are added to the paper's model; the summary names them, so the
    matched model of the studies and the diagnosis is rebuilt with them. `evaluations` caps
    the budget's schedule (tests of the pipeline). `force_plate`: the trial's force plate
    CSV; its ground force joins the score (highjump.match.score). `workers` > 1 evaluates
    the annealer's speculative trials on a pool of processes: the same result, but with the
    reuse of stored starts one process is faster (README, Speed) and leaves a core free.
    `threads` > 1 evaluates them on as many copies of the objective on Python threads (the
    simulator's kernel releases the GIL), each copy keeping its stored starts: the same
    result with RK4 (tested; the hybrid's stored starts are exact only for changes lasting
    half a step, highjump.runtime.prefix_cache, so there it may differ).
    `integrator` "hybrid": the annealer's simulations step by the hybrid scheme
    (highjump.runtime.integrator); the outputs are written from an RK4 simulation of its
    result (the hybrid's objective, score and penalties, kept as
    `annealed_objective_pct_hybrid`)."""
    out = Path(out_dir)
    refuse_to_overwrite([out / "checkpoint.json"], resume, fresh)
    out.mkdir(parents=True, exist_ok=True)
    objective = MatchObjective(recording, athlete, effects=effects, force_plate=force_plate,
                               integrator=integrator)
    objective.build()  # a bad recording or athlete file fails here, with its message
    x0 = start_point(start)
    settings = BUDGETS[budget].settings(
        len(x0), T0, **({} if evaluations is None else {"maxevl": int(evaluations)}))
    if threads < 1 or workers < 1:
        raise ValueError(f"workers={workers}, threads={threads}: expected at least 1 each")
    if workers > 1 and threads > 1:
        raise ValueError(f"workers={workers} and threads={threads}: choose processes or "
                         "threads, not both")
    if threads > 1:
        evaluator = ThreadedEvaluator([objective] + [objective.copy() for _ in
                                                     range(threads - 1)])
    elif workers > 1:
        evaluator = PoolEvaluator(objective, workers=workers)
    else:
        evaluator = SerialEvaluator(objective)
    checkpoint = out / "checkpoint.json"
    began = time.perf_counter()
    try:
        result = anneal(evaluator, x0, LOWER, UPPER, settings, seed=seed,
                        checkpoint=checkpoint, resume=checkpoint if resume else None,
                        progress=progress,
                        tag=f"match:{Path(recording).name}" + "".join(
                            f"+{n}" for n in objective.effects.names)
                        + ("" if integrator == "rk4" else f":{integrator}"),
                        show_best=lambda f: f"score {-f:.2f} %")
    finally:
        close = getattr(evaluator, "close", None)
        if close:
            close()
    elapsed = time.perf_counter() - began
    extra = {"integrator": integrator}
    if integrator != "rk4":
        extra["annealed_objective_pct_hybrid"] = -float(result.f)  # score and penalties
        objective = MatchObjective(recording, athlete, effects=effects, force_plate=force_plate)
    return write_outputs(objective, result.x, out, {**extra,
        "budget": budget, "seed": seed, "evaluations": result.nfev,
        "wasted_speculative_evaluations": result.n_wasted, "termination": result.termination,
        "minutes": elapsed / 60.0, "workers": workers, "threads": threads})


def file_sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def locate_recording(summary_path, recorded_path: str, sha256: str | None) -> str:
    """The recording a match summary names: its path, or, when that path is not on this
    machine, the shipped recording of the same name and content (sha256)."""
    if Path(recorded_path).exists():
        return recorded_path
    shipped = DEFAULT_RECORDING.parent / Path(recorded_path).name
    if sha256 and shipped.exists() and file_sha256(shipped) == sha256:
        return str(shipped)
    raise ValueError(f"{summary_path}: key 'recording': {recorded_path} does not exist"
                     + ("" if sha256 else " (and the summary has no recording_sha256 to find "
                        "a copy by)") + "; rerun `make match` or fix the path")


def height_finding(simulated_m: float, recorded_m: float) -> str:
    """Plain words when the match misses the recorded height beyond the penalty's tolerance:
    with strength not calibrated to the height, that is a finding about the model."""
    if simulated_m is None or not math.isfinite(simulated_m):
        return "the matching simulation failed"
    miss = simulated_m - recorded_m
    if abs(miss) <= HEIGHT_TOLERANCE_M:
        return ""
    side = "short of" if miss < 0 else "above"
    return (f"the matching simulation is {abs(miss):.3f} m {side} the recorded peak height: "
            "this athlete model (its strength is not calibrated to the height) cannot match "
            "the recording; a sim-to-real gap, not something to tune away")


def write_outputs(objective: MatchObjective, x: np.ndarray, out: Path, run_info: dict) -> dict:
    # the levels the simulation used (touchdown torque bound), so the files say what ran
    x = np.concatenate([objective.simulator.feasible_controls(x[:55]), x[55:]])
    ev = objective.evaluate(x, keep_histories=True)
    res, diff, pen = ev["result"], ev["difference"], ev["penalties"]
    sim, processed, target = objective.build()
    save_activations(out / "activations.toml", x[:55],
                     note="matching simulation (highjump.match)",
                     source=f"simulated annealing to {objective.recording_path}")
    summary = {
        "recording": objective.recording_path,
        "recording_sha256": file_sha256(objective.recording_path),
        "synthetic_recording": bool(processed.synthetic),
        "score_pct": None if diff is None else diff.score_pct,
        "components": None if diff is None else diff.components(),
        "force_plate": objective.force_plate,
        "penalties_pct": pen,
        "paper": {"score_pct": 7.8, "components": dict(zip(COMPONENTS,
                                                          (8.5, 13.8, 1.3, 6.2, 0.4),
                                                          strict=True)),
                  "peak_height_m": 1.99, "recorded_peak_height_m": 2.01},
        "peak_height_m": res.peak_height_m,
        "recorded_peak_height_m": target.peak_height_m,
        "height_finding": height_finding(res.peak_height_m, target.peak_height_m),
        "contact_time_s": res.contact_time_s,
        "recorded_contact_time_s": target.contact_time_s,
        "angular_momentum_kg_m2_s": res.angular_momentum_kg_m2_s,
        "recorded_angular_momentum_kg_m2_s": target.angular_momentum_kg_m2_s,
        "stiffness_factors": dict(zip(STIFFNESS_NAMES, map(float, x[55:]), strict=True)),
        "parameters": dict(zip(PARAMETER_NAMES, map(float, x), strict=True)),
        "status": res.status,
        "effects": objective.effects.as_dict(),
        **run_info,
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    if res.ok:
        _write_histories(out / "histories.csv", res, target)
        _plot(out / "comparison.png", res, target, summary, objective.plate_view)
    return summary


def _write_histories(path: Path, res, target) -> None:
    hist = res.histories
    sim = simulated_angles_deg(hist["state"])
    names = ("trunk", *SCORED_JOINTS)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s"] + [f"simulated_{n}_deg" for n in names]
                   + [f"recorded_{n}_deg" for n in names])
        rec = {"trunk": target.trunk_deg, **target.joints_deg}
        for k, t in enumerate(target.time_s):
            w.writerow([f"{t:.6f}"] + [f"{np.interp(t, hist['time_s'], sim[n]):.4f}"
                                       for n in names] + [f"{rec[n][k]:.4f}" for n in names])


def _plot(path: Path, res, target, summary: dict, plate=None) -> None:
    """The scored angles against the recording; with a force plate (`plate`: the objective's
    PlateComparison and recorded series) a third row of ground force against the plate's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hist = res.histories
    sim = simulated_angles_deg(hist["state"])
    rec = {"trunk": target.trunk_deg, **target.joints_deg}
    names = ("trunk", *SCORED_JOINTS)
    rows = 2 if plate is None else 3
    fig, axes = plt.subplots(rows, 3, figsize=(12, 3.25 * rows))
    for ax, name in zip(axes[:2].ravel(), names, strict=True):
        ax.plot(hist["time_s"], sim[name], label="simulation")
        ax.plot(target.time_s, rec[name], "o", ms=3, label="recording")
        ax.set_title(name.replace("_", " "))
        ax.set_ylabel("angle (deg)")
    for ax in axes[1]:
        ax.set_xlabel("time from touchdown (s)")
    if plate is not None:
        on, recorded = plate
        simulated = on.series(res)
        n = len(on.t)
        t = on.t - on.t[0]
        for k, axis in enumerate(("horizontal", "vertical")):
            ax = axes[2, k]
            ax.plot(t, recorded[k * n:(k + 1) * n], "k--", label="plate (low-passed)")
            if simulated is not None:
                ax.plot(t, simulated[k * n:(k + 1) * n], label="simulation (alike)")
            ax.set_title(f"{axis} ground force")
            ax.set_ylabel("force (body weights)")
            ax.set_xlabel("time from the plate's touchdown (s)")
        axes[2, 0].legend(fontsize=8)
        comp = summary["components"]
        axes[2, 2].axis("off")
        axes[2, 2].text(0.0, 0.5, "\n".join(f"{k}: {v:.2f}" for k, v in comp.items()),
                        fontsize=8, va="center")
    axes[0, 0].legend(fontsize=8)
    label = "SYNTHETIC recording" if summary["synthetic_recording"] else "recording"
    fig.suptitle(f"Matching simulation vs {label}: score {summary['score_pct']:.1f} % "
                 f"(paper 7.8 %), peak height {summary['peak_height_m']:.3f} m vs "
                 f"{summary['recorded_peak_height_m']:.3f} m", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
