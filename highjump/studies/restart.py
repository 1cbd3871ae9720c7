"""`highjump optimise N --restart`: one more run of optimisation N, from another study's
solution that scores higher on N's own objective (issue 8, item 7).

The paper chains its optimisations (Opt 1 from the match, each next from the previous
solution), and a solution of a stricter optimisation is a legal point of a looser one: when
it scores higher there, the looser search stopped short (the report's convergence check). A
restart from it anneals at a low starting temperature (a finish: `T0` of a few mm, as
bench.repeats' cmaes+anneal), and the annealer keeps the best point it evaluates, its start
included, so optimisation N can only improve. The run is kept beside the study's three as
``restart_from_optJ``; it is not a repeat (the spread stays that of the independent starts).

`--restart-from FILE` adds the solutions of another search on the same problem (a study
summary, or a bench.repeats summary with its runs' solutions): Opt 4's full-budget repeats
ended 4-9 cm above the study's own short-budget result, and a restart from the best of them
is kept as ``restart_from_<strategy>_<start>``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from highjump.optimise import optimiser_named
from highjump.optimise.checkpoint import refuse_to_overwrite
from highjump.studies.objectives import MatchedModel, study_evaluator
from highjump.studies.run import (
    FINISH_T0_M,
    RESULTS,
    anneal_from,
    best_fields,
    problem_tag,
    read_summary,
    study_dir,
    study_solution,
    write_study,
)

KINDS = (1, 2, 3, 4)


def _match_path(value: str, beside: Path) -> Path:
    """A summary's match path: as given, or relative to the summary's own folder (shipped
    results name it `match_summary.json`)."""
    path = Path(value)
    return path if path.is_absolute() or path.exists() else beside.parent / path


def same_match(a: Path, b: Path) -> bool:
    """One match: the same file, or match summaries of the same recording with the same
    parameters, stiffness factors and effects (a copy in another results folder)."""
    if a.resolve() == b.resolve():
        return True
    try:
        ma, mb = json.loads(a.read_text()), json.loads(b.read_text())
    except (OSError, ValueError):
        return False
    keys = ("recording_sha256", "parameters", "stiffness_factors", "effects")
    return "parameters" in ma and all(ma.get(k) == mb.get(k) for k in keys)


def _same_problem(summary: dict, match: str, force_limit, where: Path, own: Path) -> bool:
    return (force_limit == summary.get("force_limit_bw")
            and same_match(_match_path(match, where), _match_path(summary["match_summary"], own)))


def other_solutions(kind: int, summary: dict, results=RESULTS) -> dict[int, np.ndarray]:
    """The other studies' solutions in `results` made on the same match and force limit."""
    own = study_dir(kind, results) / "summary.json"
    out = {}
    for j in KINDS:
        path = study_dir(j, results) / "summary.json"
        if j == kind or not path.exists():
            continue
        other = read_summary(path)
        if _same_problem(summary, other.get("match_summary", ""), other.get("force_limit_bw"),
                         path, own):
            out[j] = study_solution(other, str(path))
    return out


def file_solutions(kind: int, summary: dict, files, results=RESULTS) -> dict[str, np.ndarray]:
    """Solutions of optimisation `kind` in other files, on the same match and force limit:
    a study summary (key "<its folder>_best") or a bench.repeats summary (one per stored run,
    key "<strategy>_<start>"). A file of another optimisation or problem, or one whose key
    another file already gave, is refused by name."""
    own = study_dir(kind, results) / "summary.json"
    out, given_by = {}, {}
    for file in map(Path, files):
        other = read_summary(file)
        repeats = "strategies" in other  # bench.repeats
        found_kind = other.get("kind") if repeats else other.get("optimisation")
        if found_kind != kind:
            raise ValueError(f"{file}: holds optimisation {found_kind}'s solutions, not {kind}'s")
        if repeats:
            match = other.get("match", "")
            runs = {f"{strategy}_{start}": x for strategy, s in other["strategies"].items()
                    for start, x in s.get("solutions", {}).items()}
            if not runs:
                raise ValueError(f"{file}: no run's solution under 'strategies.<name>."
                                 f"solutions' (bench.repeats stores them since session 12)")
        else:
            match = other.get("match_summary", "")
            runs = {f"{file.resolve().parent.name}_best": other.get("parameters", {})}
        if not _match_path(match, file).exists():
            raise ValueError(f"{file}: its match {match!r} is not found (as given, from the "
                             f"working folder, or beside the file)")
        if not _same_problem(summary, match, other.get("force_limit_bw"), file, own):
            raise ValueError(f"{file}: made on another match or force limit than {own}")
        for name, parameters in runs.items():
            if name in out:
                raise ValueError(f"{file}: its run {name!r} has the name of one in "
                                 f"{given_by[name]}; restart from one file at a time")
            out[name] = study_solution({"parameters": parameters}, f"{file} ({name})")
            given_by[name] = file
    return out


def source_label(source) -> str:
    return f"Opt {source}'s solution" if source in KINDS else f"the run {source}"


def restart_study(kind: int, results=RESULTS, budget: str = "quick", seed: int = 0,
                  workers: int = 2, t0_m: float = FINISH_T0_M, evaluations: int | None = None,
                  resume: bool = False, fresh: bool = False, progress: bool = True,
                  restart_from=()) -> dict:
    """Restart optimisation `kind` from the best other solution on its objective, if one
    scores higher than its own; returns {"restarted": bool, "scores_m": ..., "summary": ...}.
    Candidates: the other studies in `results` (keys 1-4) and the runs in `restart_from`
    files (keys named by file_solutions)."""
    out = study_dir(kind, results)
    path = out / "summary.json"
    summary = read_summary(path)
    own = study_solution(summary, str(path))
    match = str(_match_path(summary["match_summary"], path))
    model = MatchedModel(match, force_limit_bw=summary.get("force_limit_bw"))
    others = {**other_solutions(kind, summary, results),
              **file_solutions(kind, summary, restart_from, results)}
    evaluator = study_evaluator(model, kind, workers)
    try:
        values = evaluator.evaluate_batch(np.array([own, *others.values()]))
        scores = {kind: float(values[0]), **dict(zip(others, map(float, values[1:]),
                                                     strict=True))}
        better = {j: v for j, v in scores.items() if j != kind and v > scores[kind] + 1e-9}
        if not better:
            return {"restarted": False, "scores_m": scores, "summary": summary}
        source = max(better, key=better.get)
        name = f"restart_from_opt{source}" if source in KINDS else f"restart_from_{source}"
    finally:
        evaluator.close()
    run_seed = seed + (10 * source if source in KINDS else 100 + list(others).index(source))
    checkpoint = out / f"{name}{optimiser_named('anneal').checkpoint_suffix}"
    refuse_to_overwrite([checkpoint], resume, fresh)
    run = anneal_from(model, kind, others[source], budget=budget, seed=run_seed, t0_m=t0_m,
                      evaluations=evaluations, checkpoint=checkpoint, resume=resume,
                      progress=progress, workers=workers,
                      tag=f"opt{kind}:{name}:{problem_tag(match, model)}")
    run.update(start_objective_m=better[source], t0_m=t0_m, budget=budget,
               start=source_label(source), seed=run_seed)
    summary["runs"][name] = {k: v for k, v in run.items() if k != "x"}
    for total in ("evaluations", "simulations", "minutes"):
        summary[total] = summary.get(total, 0) + run[total]
    if run["objective_m"] > summary["objective_m"]:
        summary.update(best_fields(model, {name: run}, name))
        write_study(out, summary, source=f"highjump.studies.restart: anneal from "
                                         f"{source_label(source)}, T0 {t0_m} m, budget "
                                         f"{budget}, seed {run_seed}")
    else:  # the study's best stands; its activations file stays as it was
        path.write_text(json.dumps(summary, indent=1))
    return {"restarted": True, "source": source, "scores_m": scores, "run": run,
            "summary": summary}
