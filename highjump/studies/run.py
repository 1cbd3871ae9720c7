"""`make optimise-N`: the paper's optimisation N, with two independent repeats.

Opt 1 starts from the match, each next one from the previous solution (as the paper). The
two repeats start elsewhere (the match, or the starting guess for Opt 1) and sweep the
parameters in another order (reversed; a seeded permutation), and their spread is reported.
Each run checkpoints to its own file, so `--resume` continues an interrupted study.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from highjump.optimise import BUDGETS, optimiser_named, run_optimiser
from highjump.optimise.checkpoint import refuse_to_overwrite
from highjump.physics.activation import (
    ACTIVATION_PARAMETER_NAMES,
    LOWER_BOUNDS,
    STARTING_GUESS_PATH,
    UPPER_BOUNDS,
    load_activations,
    save_activations,
)
from highjump.studies.objectives import MatchedModel, perturbed, study_evaluator

RESULTS = Path("results")
# Initial temperature in metres of objective: a trial 1 cm worse is first accepted with
# probability exp(-0.01 / T0) = 0.6.
T0_M = 0.02
# The RK4 finish of a hybrid study (`finish_with_rk4`): a trial 1 mm worse is first accepted
# with probability exp(-1 / 2) = 0.6; four temperature stages of the budget's schedule (at
# `standard` 22,001 evaluations). Session 20's standard Opt 3 gained 5.5 of its finish's
# 7.5 mm in the first two stages (11,001 evaluations; converged after 104,501).
FINISH_T0_M = 0.002
FINISH_STAGES = 4
DESCRIPTIONS = {1: "no constraints", 2: "angular momentum constraint",
                3: "angular momentum and anatomical constraints",
                4: "as Opt 3, robust to +-5 ms knee and hip extensor onset shifts"}


def study_dir(kind: int, results=RESULTS) -> Path:
    return Path(results) / "studies" / f"opt{kind}"


def evaluate_point(model: MatchedModel, kind: int, x: np.ndarray) -> dict:
    """The nominal outcome and, for Opt 4, the perturbed ones."""
    nominal = model.outcome(x, min(kind, 3))
    out = {"nominal": asdict(nominal)}
    if kind == 4:
        outs = [model.outcome(p, 3) for p in perturbed(x)]
        out["perturbed_mean_score_m"] = float(np.mean([o.score_m for o in outs]))
    return out


def read_summary(path: Path) -> dict:
    """A summary file (a study's, or bench.repeats'), or an error naming it."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise ValueError(f"{path}: not a readable study summary ({err!r}); run "
                         f"`highjump optimise` first") from err


def study_solution(summary: dict, where="the study summary") -> np.ndarray:
    """A study summary's solution: its 55 activation parameters in the generators' order."""
    try:
        return np.array([summary["parameters"][n] for n in ACTIVATION_PARAMETER_NAMES])
    except KeyError as err:
        raise ValueError(f"{where}: key 'parameters' lacks {err.args[0]!r}") from None


def _start_points(kind: int, model: MatchedModel, results) -> list[tuple[str, np.ndarray]]:
    match_x = model.match_parameters
    if kind == 1:
        main = match_x
        other = load_activations(STARTING_GUESS_PATH)
    else:
        path = study_dir(kind - 1, results) / "summary.json"
        main = study_solution(json.loads(path.read_text()), str(path))
        other = match_x
    return [("main", main), ("repeat_a", other), ("repeat_b", main)]


RUN_NAMES = ("main", "repeat_a", "repeat_b")


def run_study(kind: int, match_summary="results/match/summary.json", budget="quick", seed=0,
              workers=2, resume=False, results=RESULTS, progress=True,
              repeat_evaluations: int | None = None, evaluations: int | None = None,
              optimiser: str = "anneal", fresh: bool = False,
              force_limit_bw: float | None = None, client=None,
              integrator: str = "rk4", finish_evaluations: int | None = None) -> dict:
    """Optimisation `kind` and its two repeats with the registered `optimiser`
    (highjump.optimise.registry: "anneal" the paper's, "cmaes", ...) built for `budget`; the
    repeats differ by start, seed and parameter order (for an optimiser that uses one).
    `force_limit_bw`: also penalise a peak vertical ground force above that many body weights
    (highjump.studies.objectives; not in the paper). `client` (a Dask client): the three runs
    go to its workers as independent tasks, each on one core (highjump.distribute; the
    results are the same: an annealing run does not depend on its batch size).
    `integrator` "hybrid": the optimisers' simulations step by the hybrid scheme
    (highjump.runtime.integrator); every run's point is then scored again with RK4, the
    summary's heights and objectives are RK4's and the best run is chosen by them (the
    hybrid's objective kept beside, `objective_hybrid_m`); then the best point is annealed
    once more with RK4 (`finish_with_rk4`, `finish_evaluations` of them: default
    FINISH_STAGES temperature stages, 0 for none), because a constrained optimum found by the
    hybrid can sit on a constraint's edge by the hybrid's error."""
    if finish_evaluations is not None and (integrator == "rk4" or finish_evaluations < 0):
        raise ValueError("an RK4 finish: expected a number of evaluations >= 0 for a study "
                         f"with the hybrid integrator, got {finish_evaluations} with "
                         f"{integrator} (an RK4 study needs no RK4 finish)")
    chosen = optimiser_named(optimiser)
    out = study_dir(kind, results)
    checkpoints = {name: out / f"{name}{chosen.checkpoint_suffix}" for name in RUN_NAMES}
    finish = integrator != "rk4" and finish_evaluations != 0
    finish_checkpoint = out / f"{FINISH_RUN}{optimiser_named('anneal').checkpoint_suffix}"
    refuse_to_overwrite([*checkpoints.values(), *([finish_checkpoint] if finish else [])],
                        resume, fresh)
    out.mkdir(parents=True, exist_ok=True)
    model = MatchedModel(match_summary, force_limit_bw=force_limit_bw, integrator=integrator)
    _ = model.simulator  # a bad match summary or recording fails here, with its message
    n = len(ACTIVATION_PARAMETER_NAMES)
    orders = {"main": None, "repeat_a": list(range(n))[::-1],
              "repeat_b": np.random.default_rng(1000 + kind).permutation(n).tolist()}
    problem = problem_tag(match_summary, model)
    specs = []
    for k, (name, x0) in enumerate(_start_points(kind, model, results)):
        ck = checkpoints[name]
        specs.append({
            "kind": kind, "name": name, "optimiser": optimiser, "budget": budget,
            "x0": np.clip(x0, LOWER_BOUNDS, UPPER_BOUNDS).tolist(), "order": orders[name],
            "seed": seed + k,
            "maxevl": repeat_evaluations if name != "main" and repeat_evaluations
            else evaluations,
            "checkpoint": str(ck.resolve()), "tag": f"opt{kind}:{name}:{problem}"})
    began = time.perf_counter()
    if client is None:
        evaluator = study_evaluator(model, kind, workers)
        try:
            runs = {spec["name"]: run_one(spec, model, evaluator, progress, resume)
                    for spec in specs}
        finally:
            evaluator.close()
    else:
        runs = _runs_on(client, specs, model, out, resume, progress)
    if integrator != "rk4":
        model = MatchedModel(match_summary, force_limit_bw=force_limit_bw)
        rescore_with_rk4(model, kind, runs)
    # the repeats' spread, before a finish adds a run that is not independent
    heights = [runs[name]["nominal"]["peak_height_m"] for name in RUN_NAMES]
    if finish:
        runs[FINISH_RUN] = finish_with_rk4(model, kind, runs, budget, seed, finish_checkpoint,
                                           finish_evaluations, resume, progress, workers,
                                           problem_tag(match_summary, model))
    best = max(runs, key=lambda r: runs[r]["objective_m"])
    summary = {
        "optimisation": kind, "description": DESCRIPTIONS[kind], "budget": budget,
        "optimiser": optimiser, "force_limit_bw": force_limit_bw, "integrator": integrator,
        "seed": seed, "match_summary": str(match_summary),
        **best_fields(model, runs, best),
        "repeat_spread_peak_height_m": float(max(heights) - min(heights)),
        "evaluations": sum(r["evaluations"] for r in runs.values()),
        "simulations": sum(r["simulations"] for r in runs.values()),
        "minutes": (time.perf_counter() - began) / 60.0,
        "runs": {k: {kk: vv for kk, vv in v.items() if kk != "x"} for k, v in runs.items()},
    }
    write_study(out, summary, source=f"highjump.studies, {optimiser}, budget {budget}, "
                                     f"seed {seed}")
    return summary


FINISH_RUN = "finish_rk4"


def finish_evaluations_default(budget: str) -> int:
    """FINISH_STAGES whole temperature stages of `budget` (the start point is the first
    evaluation)."""
    per_stage = BUDGETS[budget].evaluations_per_temperature(len(ACTIVATION_PARAMETER_NAMES))
    return FINISH_STAGES * per_stage + 1


def finish_with_rk4(model: MatchedModel, kind: int, runs: dict, budget: str, seed: int,
                    checkpoint: Path, evaluations: int | None, resume: bool, progress: bool,
                    workers: int, tag: str) -> dict:
    """The RK4 finish of a hybrid study: annealing with RK4 (`model`) from the best of the
    rescored `runs`, at FINISH_T0_M, for `evaluations` (None: FINISH_STAGES temperature
    stages of the budget). The annealer keeps the best point it evaluates, its start
    included, so the finish never scores below the run it starts from."""
    start = max(runs, key=lambda r: runs[r]["objective_m"])
    limit = evaluations or finish_evaluations_default(budget)
    run = anneal_from(model, kind, np.array(runs[start]["x"]), budget=budget,
                      seed=seed + 50, t0_m=FINISH_T0_M, evaluations=limit,
                      checkpoint=checkpoint, resume=resume, progress=progress,
                      workers=workers, tag=f"opt{kind}:{FINISH_RUN}:{tag}")
    run.update(start=start, start_objective_m=runs[start]["objective_m"], t0_m=FINISH_T0_M,
               integrator="rk4", seed=seed + 50, budget=budget)
    return run


def anneal_from(model: MatchedModel, kind: int, x0: np.ndarray, *, budget: str, seed: int,
                t0_m: float, evaluations: int | None, checkpoint: Path, resume: bool,
                progress: bool, workers: int, tag: str) -> dict:
    """One annealing run of optimisation `kind` on `model` from `x0` at starting temperature
    `t0_m` (a finish or a restart), checkpointed; its run record."""
    annealer = optimiser_named("anneal")
    opt = annealer.cls.for_budget(np.clip(x0, LOWER_BOUNDS, UPPER_BOUNDS), LOWER_BOUNDS,
                                  UPPER_BOUNDS, BUDGETS[budget], seed=seed,
                                  objective_scale=t0_m, maxevl=evaluations)
    evaluator = study_evaluator(model, kind, workers)
    began = time.perf_counter()
    try:
        res = run_optimiser(opt, evaluator, checkpoint=checkpoint,
                            resume=checkpoint if resume and checkpoint.exists() else None,
                            progress=progress, tag=tag)
    finally:
        evaluator.close()
    return run_record(model, kind, res, time.perf_counter() - began)


HYBRID_TOLERANCE_M = 1e-3  # a run whose point the step schemes score further apart is named


def rescore_with_rk4(model: MatchedModel, kind: int, runs: dict) -> None:
    """Each run's point scored again by `model` (RK4), in place: its objective and outcomes
    become RK4's, the optimiser's own kept as `objective_hybrid_m`. A run whose two scores
    differ by more than HYBRID_TOLERANCE_M is named on stderr: the optimiser has found a
    place where the step schemes disagree (and the summary's `hybrid_disagreement_m` says
    by how much)."""
    for name, r in runs.items():
        r["objective_hybrid_m"] = r["objective_m"]
        r.update(evaluate_point(model, kind, np.array(r["x"])))
        r["objective_m"] = (r["perturbed_mean_score_m"] if kind == 4
                            else r["nominal"]["score_m"])
        r["hybrid_disagreement_m"] = r["objective_hybrid_m"] - r["objective_m"]
        if abs(r["hybrid_disagreement_m"]) > HYBRID_TOLERANCE_M:
            print(f"highjump: warning: opt{kind} {name}: the hybrid step scheme scored its "
                  f"point {r['hybrid_disagreement_m']:+.4f} m from RK4 (the RK4 score is "
                  f"kept; an RK4 finish, --rk4-finish, starts from the best RK4 score)",
                  file=sys.stderr)


def run_one(spec: dict, model: MatchedModel, evaluator=None, progress: bool = False,
            resume: bool = False) -> dict:
    """One run of a study from its spec (JSON-able: the start, order, seed and limits), on
    `evaluator` or, without one, on a one-thread evaluator of its own (a sweep's task);
    `resume`: from its checkpoint if there is one."""
    chosen = optimiser_named(spec["optimiser"])
    order = None if spec["order"] is None else np.array(spec["order"])
    opt = chosen.cls.for_budget(np.array(spec["x0"]), LOWER_BOUNDS, UPPER_BOUNDS,
                                BUDGETS[spec["budget"]], seed=spec["seed"],
                                objective_scale=T0_M, maxevl=spec["maxevl"],
                                parameter_order=order)
    own = evaluator is None
    evaluator = study_evaluator(model, spec["kind"], 1) if own else evaluator
    began = time.perf_counter()
    try:
        ck = Path(spec["checkpoint"])
        res = run_optimiser(opt, evaluator, checkpoint=ck,
                            resume=ck if resume and ck.exists() else None, progress=progress,
                            tag=spec["tag"])
    finally:
        if own:
            evaluator.close()
    return run_record(model, spec["kind"], res, time.perf_counter() - began)


def _runs_on(client, specs, model, out: Path, resume: bool, progress: bool) -> dict:
    """The runs as tasks of a sweep (each record kept in <out>/runs/ as it finishes; with
    `resume` the records of finished runs are kept, otherwise every run starts over)."""
    from highjump.distribute import SweepFailed, Task, run_sweep

    runs_dir = out / "runs"
    if not resume:
        for name in RUN_NAMES:
            (runs_dir / f"{name}.json").unlink(missing_ok=True)
    tasks = [Task(spec["name"], run_one, {"spec": spec}) for spec in specs]
    # a run that raises is not retried (it would start over); a lost worker's run is rerun
    # by the scheduler, from its checkpoint when resuming
    swept = run_sweep(tasks, runs_dir, client=client, shared={"model": model, "resume": resume},
                      desc=f"opt{specs[0]['kind']} runs", progress=progress, retries=0)
    if not swept.ok:
        raise SweepFailed(f"runs {sorted(swept.failed)} failed; their errors are in "
                          f"{runs_dir}/<run>.failed.json (a rerun with --resume continues "
                          f"from the checkpoints)")
    return dict(zip((s["name"] for s in specs), swept.results, strict=True))


def problem_tag(match_summary, model: MatchedModel) -> str:
    """What a study's checkpoints belong to: the match, the step, the force limit and the
    step scheme, so a rerun match or another limit refuses stale checkpoints."""
    scheme = model.simulator.scheme.name
    return hashlib.sha256(Path(match_summary).read_bytes()
                          + repr(model.simulator.step_s).encode()
                          + repr(model.force_limit_bw).encode()
                          + (b"" if scheme == "rk4" else scheme.encode())).hexdigest()[:16]


def run_record(model: MatchedModel, kind: int, res, seconds: float) -> dict:
    """One run of a study as its summary keeps it (the point `x` is dropped on writing)."""
    return {"objective_m": res.f, "evaluations": res.nfev,
            "simulations": res.nfev * (4 if kind == 4 else 1),
            "termination": res.termination, "minutes": seconds / 60.0,
            "x": np.asarray(res.x).tolist(), **evaluate_point(model, kind, res.x)}


def best_fields(model: MatchedModel, runs: dict, best: str) -> dict:
    """The summary's top-level fields of run `best`."""
    # the levels the simulation used (touchdown torque bound), so the files say what ran
    x_best = model.simulator.feasible_controls(np.array(runs[best]["x"]))
    return {"best_run": best, "objective_m": runs[best]["objective_m"],
            **runs[best]["nominal"],
            "parameters": dict(zip(ACTIVATION_PARAMETER_NAMES, map(float, x_best),
                                   strict=True))}


def write_study(out: Path, summary: dict, source: str) -> None:
    """summary.json and the best solution's activations.toml."""
    kind = summary["optimisation"]
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    save_activations(out / "activations.toml", study_solution(summary),
                     note=f"optimisation {kind} ({DESCRIPTIONS[kind]})", source=source)
