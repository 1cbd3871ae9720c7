"""The four optimisations: the paper's penalty arithmetic, the robust score, a short run."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from highjump.match.run import DEFAULT_RECORDING, start_point
from highjump.optimise import SerialEvaluator
from highjump.physics.activation import (
    ACTIVATION_PARAMETER_NAMES,
    load_activations,
    parameter_index,
)
from highjump.studies.objectives import (
    PERTURBATIONS,
    MatchedModel,
    RobustEvaluator,
    penalties_m,
    perturbed,
    study_evaluator,
)


def test_angular_momentum_penalty_is_the_papers():
    # 10 % free, then 0.05 m per 1 %: the paper's Opt 1 (55.0 vs 23.4) is 125 % outside
    am, lim = penalties_m(2, 55.0, 23.4, 255.0, 246.0)
    assert am == pytest.approx(0.05 * (100 * 31.6 / 23.4 - 10), rel=1e-12)
    assert lim == 0.0  # Opt 2 has no joint-limit penalty
    assert penalties_m(2, 24.9, 23.4, 0, 0) == (0.0, 0.0)  # Opt 2 inside +-10 %
    assert penalties_m(1, 55.0, 23.4, 255.0, 246.0) == (0.0, 0.0)


def test_joint_limit_penalty_is_the_papers():
    # 0.01 m per degree beyond 180 (knee) and 160 (ankle); Opt 2's flight values
    am, lim = penalties_m(3, 24.9, 23.4, 427.0, 777.0)
    assert am == 0.0
    assert lim == pytest.approx(0.01 * ((427 - 180) + (777 - 160)), rel=1e-12)
    assert penalties_m(3, 25.2, 23.4, 179.0, 149.0) == (0.0, 0.0)  # Opt 3 inside


def test_perturbations_move_the_whole_timing_of_the_knee_and_hip():
    """Both generators of the joint: onset and fall start by the same 5 ms, nothing else."""
    x = start_point()[:55]
    shifted = perturbed(x)
    assert [label for label, _ in PERTURBATIONS] == ["knee +5", "knee -5", "hip +5", "hip -5"]
    for p, (joint, d) in zip(shifted, (("knee", 0.005), ("knee", -0.005), ("hip", 0.005),
                                       ("hip", -0.005)), strict=True):
        moved = [parameter_index(f"{joint}_{side}.{key}") for side in ("extensor", "flexor")
                 for key in ("onset_s", "fall_start_s")]
        diff = p - x
        np.testing.assert_allclose(diff[moved], d, atol=1e-15)
        assert np.count_nonzero(diff) == 4  # ramp times, levels and other joints kept


def test_robust_score_is_the_mean_of_the_four_perturbed():
    seen = []

    def f(x):
        seen.append(x.copy())
        return float(x[parameter_index("knee_extensor.onset_s")]
                     + 10 * x[parameter_index("hip_extensor.onset_s")])

    x = start_point()[:55]
    value = RobustEvaluator(SerialEvaluator(f)).evaluate_batch(x[None, :])[0]
    assert len(seen) == 4
    assert value == pytest.approx(np.mean([f(p) for p in perturbed(x)]), rel=1e-12)


@pytest.fixture()
def match_summary(tmp_path):
    x = start_point()
    path = tmp_path / "match" / "summary.json"
    path.parent.mkdir()
    path.write_text(json.dumps({
        "recording": str(DEFAULT_RECORDING),
        "stiffness_factors": {"heel": 1.0, "toe": 1.0, "horizontal": 1.0},
        "parameters": dict(zip([*ACTIVATION_PARAMETER_NAMES, "a", "b", "c"], x.tolist(),
                               strict=True))}))
    return path


def test_short_study_improves_on_its_start_and_reports(match_summary, tmp_path):
    from highjump.studies.run import run_study

    model = MatchedModel(match_summary)
    start = model.outcome(model.match_parameters, 1).score_m
    s = run_study(1, match_summary=match_summary, results=tmp_path, workers=1,
                  progress=False, evaluations=300)
    assert s["objective_m"] >= start
    assert s["evaluations"] == 900 and set(s["runs"]) == {"main", "repeat_a", "repeat_b"}
    assert s["repeat_spread_peak_height_m"] >= 0.0
    assert (tmp_path / "studies" / "opt1" / "activations.toml").exists()


def _points(model, n_random=5):
    """The match, its four perturbations and random points (some fail: a flagged status)."""
    from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS

    x = model.match_parameters
    rng = np.random.default_rng(7)
    return np.vstack([x, *perturbed(x), rng.uniform(LOWER_BOUNDS, UPPER_BOUNDS, (n_random, 55))])


@pytest.mark.parametrize("threads", [1, 2])
def test_threaded_takeoffs_are_bit_identical_to_serial_runs(match_summary, threads):
    model = MatchedModel(match_summary)
    X = _points(model)
    serial = [model.outcome(x, 3) for x in X]
    threaded = model.outcomes(X, 3, threads)
    for a, b in zip(serial, threaded, strict=True):
        if a.ok:
            assert a == b  # every field, to the last bit
        else:
            assert (b.ok, b.status, b.contact_time_s) == (False, a.status, a.contact_time_s)


def test_threaded_robust_score_equals_the_serial_one(match_summary):
    from highjump.studies.objectives import StudyScore, study_evaluator

    model = MatchedModel(match_summary)
    X = _points(model, n_random=1)[[0, -1]]
    reference = RobustEvaluator(SerialEvaluator(StudyScore(model, 3))).evaluate_batch(X)
    threaded = study_evaluator(model, 4, threads=2)
    assert threaded.workers == 1  # the annealer sends one point; its four fill the threads
    assert np.array_equal(threaded.evaluate_batch(X), reference)


def test_study_annealing_is_the_same_on_one_thread_and_on_two(match_summary):
    from highjump.optimise import BUDGETS, anneal
    from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS
    from highjump.studies.objectives import ThreadedStudyEvaluator

    model = MatchedModel(match_summary)
    settings = BUDGETS["quick"].settings(55, 0.02, maxevl=240)
    runs = []
    for threads in (1, 2):
        ev = ThreadedStudyEvaluator(model, 2, threads=threads)
        assert ev.workers == threads  # speculative batch: one point per thread
        runs.append(anneal(ev, model.match_parameters, LOWER_BOUNDS, UPPER_BOUNDS, settings,
                           seed=3, progress=False))
    one, two = runs
    assert one.x.tolist() == two.x.tolist() and one.f == two.f and one.nfev == two.nfev == 240
    assert two.n_wasted > 0  # the two-thread run did speculate


def _paper_rows():
    """The paper's Tables 2 and 3 as our table rows (its values and stars as 'ours')."""
    import tomllib

    from highjump.studies.tables import COLUMNS, PAPER

    paper = tomllib.loads(PAPER.read_text())

    def row(label, entry):
        return {"row": label, **dict(zip(COLUMNS, entry["values"], strict=True)),
                "violations": list(entry["violations"])}

    t2 = [row("Match", paper["table2"]["match"]),
          *[row(f"Opt {k}", paper["table2"][f"opt{k}"]) for k in (1, 2, 3, 4)]]
    t3 = [row(f"Opt {k} {label}", entry) for k in (3, 4)
          for label, entry in paper["table3"][f"opt{k}"].items()]
    return t2, t3


def test_the_papers_own_tables_pass_every_pattern_check():
    from highjump.studies.report import pattern_checks

    t2, t3 = _paper_rows()
    checks = pattern_checks(t2, t3, 23.4)
    assert len(checks) == 5
    assert all(ok for _, ok, _ in checks), [c for c in checks if not c[1]]


def test_pattern_check_says_by_how_much_a_robust_perturbation_violates():
    from highjump.studies.report import pattern_checks

    t2, t3 = _paper_rows()
    hip = next(r for r in t3 if r["row"] == "Opt 4 hip -5")
    hip["knee_flight_deg"], hip["violations"] = 180.5, ["knee_flight_deg"]
    name, ok, detail = pattern_checks(t2, t3, 23.4)[3]
    assert not ok and "1 of 4 Opt 4" in detail
    assert "hip -5: knee flight 0.5 deg beyond 180" in detail


def test_a_stricter_solution_beating_a_looser_objective_is_flagged():
    from highjump.studies.report import convergence_checks

    cross = {1: {1: 2.325, 2: 2.329, 3: 2.2}, 2: {1: 2.31, 2: 2.329, 3: 2.2},
             3: {1: -6.3, 2: -6.9, 3: 2.2}}
    lines = convergence_checks(cross)
    assert len(lines) == 1 and lines[0].startswith("Opt 1 stopped short")
    assert "4.0 mm above Opt 1's own 2.325 m" in lines[0]


def test_short_cmaes_study_improves_on_its_start_and_resumes(match_summary, tmp_path):
    from highjump.studies.run import run_study

    model = MatchedModel(match_summary)
    start = model.outcome(model.match_parameters, 1).score_m
    kw = dict(match_summary=match_summary, results=tmp_path, workers=2, progress=False,
              evaluations=150, optimiser="cmaes")
    s = run_study(1, **kw)
    assert s["optimiser"] == "cmaes" and s["objective_m"] >= start
    assert all(r["evaluations"] <= 150 + 16 for r in s["runs"].values())
    again = run_study(1, resume=True, **kw)  # finished checkpoints: the same answer at once
    assert again["objective_m"] == s["objective_m"] and again["parameters"] == s["parameters"]
    with pytest.raises(ValueError, match="optimiser"):
        run_study(1, optimiser="nelder-mead", **{k: v for k, v in kw.items()
                                                 if k != "optimiser"})


def test_compiled_code_stays_inside_its_arrays(match_summary, tmp_path):
    """Numba does not check indices: recompile everything with NUMBA_BOUNDSCHECK=1 (a fresh
    cache) and run serial and threaded takeoffs, so an out-of-bounds write fails here."""
    import os
    import subprocess
    import sys

    script = tmp_path / "probe.py"
    script.write_text(
        "import sys\n"
        "import numpy as np\n"
        "from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS\n"
        "from highjump.studies.objectives import MatchedModel, perturbed\n"
        "m = MatchedModel(sys.argv[1])\n"
        "x = m.match_parameters\n"
        "rng = np.random.default_rng(1)\n"
        "X = np.vstack([x, perturbed(x)[0], rng.uniform(LOWER_BOUNDS, UPPER_BOUNDS, (2, 55))])\n"
        "threaded = m.outcomes(X, 3, 2)\n"
        "serial = [m.outcome(r, 3) for r in X]\n"
        "print(sum(a.ok for a in serial), [a.score_m for a in threaded] == "
        "[a.score_m for a in serial])\n")
    env = {**os.environ, "NUMBA_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    done = subprocess.run([sys.executable, str(script), str(match_summary)], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    n_ok, same = done.stdout.split()
    assert int(n_ok) >= 2 and same == "True"


def test_a_match_summary_from_another_machine_finds_the_shipped_recording(tmp_path):
    from highjump.match.run import DEFAULT_RECORDING, file_sha256

    kept = json.loads(open("docs/results/quick/match_summary.json").read())
    assert kept["recording_sha256"] == file_sha256(DEFAULT_RECORDING)
    kept["recording"] = "/elsewhere/highjump/data/recordings/trial_main.csv"
    moved = tmp_path / "summary.json"
    moved.write_text(json.dumps(kept))
    assert MatchedModel(moved).recording == str(DEFAULT_RECORDING)
    del kept["recording_sha256"]
    moved.write_text(json.dumps(kept))
    with pytest.raises(ValueError, match="key 'recording'.*does not exist"):
        MatchedModel(moved)


def test_energy_table_rows_add_up():
    from highjump.checks.energy import EnergyBudget
    from highjump.studies.energy_table import budget_row, energy_markdown

    gens = {"knee_extensor": 300.0, "knee_flexor": -50.0}
    b = EnergyBudget(generator_work_j=gens, prescribed_work_j={"elbow": 5.0, "free_knee": -2.0},
                     contact_work_j={"toe": -100.0, "heel": -40.0}, wobbling_damper_work_j=-20.0,
                     effect_torque_work_j=0.0, cc_damping_dissipation_j={"knee_extensor": 6.0},
                     kinetic_energy_change_j=-400.0, potential_energy_change_j=493.0,
                     wobbling_spring_energy_change_j=0.0, total_work_j=93.0,
                     energy_change_j=93.0, residual_j=0.0, relative_residual=0.0,
                     quadrature="rk4")
    row = budget_row("Opt 1", b)
    assert row["generators_j"] == 250.0 and row["positive_generator_work_j"] == 300.0
    assert row["contact_j"] == -140.0 and row["prescribed_joints_j"] == 3.0
    assert row["cc_damping_share_pct"] == pytest.approx(2.0, rel=1e-12)
    assert row["knee_flexor_work_j"] == -50.0
    text = "\n".join(energy_markdown([row]))
    assert "| ground (toe + heel) [J] | -140 |" in text


def test_restart_from_a_stricter_solution_that_beats_the_looser_study(match_summary, tmp_path):
    """Opt 1 stopped short (another study's solution scores higher on Opt 1's objective): the
    restart starts from that solution, can only improve on it, and becomes the study's best;
    solutions made with another force limit are not candidates; once restarted, nothing is
    left to restart."""
    from highjump.optimise import BUDGETS, run_optimiser
    from highjump.optimise.annealing import Annealer
    from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS
    from highjump.studies.restart import restart_study
    from highjump.studies.run import run_study, study_dir

    s1 = run_study(1, match_summary=match_summary, results=tmp_path, workers=1,
                   progress=False, evaluations=40)
    model = MatchedModel(match_summary)
    x1 = np.array([s1["parameters"][n] for n in ACTIVATION_PARAMETER_NAMES])
    longer = run_optimiser(Annealer.for_budget(x1, LOWER_BOUNDS, UPPER_BOUNDS,
                                               BUDGETS["quick"], seed=5, objective_scale=0.02,
                                               maxevl=400),
                           study_evaluator(model, 1, 1), progress=False)
    assert longer.f > s1["objective_m"] + 1e-6  # the short study stopped short
    fake = {**s1, "optimisation": 2, "parameters": dict(zip(ACTIVATION_PARAMETER_NAMES,
                                                            longer.x.tolist(), strict=True))}
    study_dir(2, tmp_path).mkdir(parents=True)
    (study_dir(2, tmp_path) / "summary.json").write_text(json.dumps(fake))
    limited = {**fake, "optimisation": 3, "force_limit_bw": 7.9}  # another problem: ignored
    study_dir(3, tmp_path).mkdir(parents=True)
    (study_dir(3, tmp_path) / "summary.json").write_text(json.dumps(limited))

    r = restart_study(1, results=tmp_path, budget="quick", workers=1, evaluations=150,
                      progress=False)
    assert r["restarted"] and r["source"] == 2 and set(r["scores_m"]) == {1, 2}
    assert r["scores_m"][2] == pytest.approx(longer.f, abs=1e-12)
    s = json.loads((study_dir(1, tmp_path) / "summary.json").read_text())
    assert s["best_run"] == "restart_from_opt2" and s["objective_m"] >= longer.f
    assert s["runs"]["restart_from_opt2"]["start_objective_m"] == pytest.approx(longer.f)
    assert s["evaluations"] == s1["evaluations"] + r["run"]["evaluations"]
    x = np.array([s["parameters"][n] for n in ACTIVATION_PARAMETER_NAMES])
    assert model.outcome(x, 1).score_m == pytest.approx(s["objective_m"], abs=1e-12)
    saved = load_activations(study_dir(1, tmp_path) / "activations.toml")
    assert np.array_equal(saved, x)
    again = restart_study(1, results=tmp_path, budget="quick", workers=1, evaluations=150,
                          progress=False)
    assert not again["restarted"]


def test_restart_from_a_repeats_file_on_a_copy_of_the_match(match_summary, tmp_path):
    """--restart-from: a bench.repeats summary's run that beats the study is restarted from
    (kept as restart_from_<strategy>_<start>) even when its match is a copy in another folder;
    a file of another optimisation, another force limit or another match is refused by name."""
    from highjump.optimise import BUDGETS, run_optimiser
    from highjump.optimise.annealing import Annealer
    from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS
    from highjump.studies.restart import restart_study, same_match
    from highjump.studies.run import run_study, study_dir

    s1 = run_study(1, match_summary=match_summary, results=tmp_path, workers=1,
                   progress=False, evaluations=40)
    x1 = np.array([s1["parameters"][n] for n in ACTIVATION_PARAMETER_NAMES])
    longer = run_optimiser(Annealer.for_budget(x1, LOWER_BOUNDS, UPPER_BOUNDS,
                                               BUDGETS["quick"], seed=7, objective_scale=0.02,
                                               maxevl=400),
                           study_evaluator(MatchedModel(match_summary), 1, 1), progress=False)
    assert longer.f > s1["objective_m"] + 1e-6
    copy = tmp_path / "elsewhere" / "match_summary.json"
    copy.parent.mkdir()
    copy.write_text(match_summary.read_text())
    other = json.loads(match_summary.read_text())
    other["stiffness_factors"]["toe"] = 1.1
    (tmp_path / "other_match.json").write_text(json.dumps(other))
    assert same_match(copy, match_summary)
    assert not same_match(tmp_path / "other_match.json", match_summary)

    def repeats_file(name, **changes):
        d = {"kind": 1, "match": str(copy), "budget": "quick", "force_limit_bw": None,
             "strategies": {"anneal": {"starts": ["repeat_a"], "solutions": {
                 "repeat_a": dict(zip(ACTIVATION_PARAMETER_NAMES, longer.x.tolist(),
                                      strict=True))}}}, **changes}
        path = tmp_path / "elsewhere" / name
        path.write_text(json.dumps(d))
        return path

    for bad, said in ((repeats_file("k2.json", kind=2), "optimisation 2"),
                      (repeats_file("fl.json", force_limit_bw=7.9), "another match or force"),
                      (repeats_file("m.json", match=str(tmp_path / "other_match.json")),
                       "another match or force")):
        with pytest.raises(ValueError, match=said) as err:
            restart_study(1, results=tmp_path, budget="quick", workers=1, evaluations=50,
                          progress=False, restart_from=[bad])
        assert str(bad) in str(err.value)

    with pytest.raises(ValueError, match="one file at a time"):  # two files, one run name
        restart_study(1, results=tmp_path, budget="quick", workers=1, evaluations=50,
                      progress=False, restart_from=[repeats_file("a.json"),
                                                    repeats_file("b.json")])
    with pytest.raises(ValueError, match="no run's solution"):
        restart_study(1, results=tmp_path, budget="quick", workers=1, evaluations=50,
                      progress=False, restart_from=[repeats_file(
                          "none.json", strategies={"anneal": {"starts": []}})])
    # the study names its match relative to its own folder, as shipped results do
    own = study_dir(1, tmp_path) / "summary.json"
    doc = json.loads(own.read_text())
    doc["match_summary"] = os.path.relpath(match_summary, own.parent)
    assert not Path(doc["match_summary"]).exists()  # not from the working folder
    own.write_text(json.dumps(doc))
    r = restart_study(1, results=tmp_path, budget="quick", workers=1, evaluations=150,
                      progress=False, restart_from=[repeats_file("ok.json")])
    assert r["restarted"] and r["source"] == "anneal_repeat_a"
    assert r["scores_m"]["anneal_repeat_a"] == pytest.approx(longer.f, abs=1e-12)
    s = json.loads((study_dir(1, tmp_path) / "summary.json").read_text())
    assert s["best_run"] == "restart_from_anneal_repeat_a" and s["objective_m"] >= longer.f
    assert s["runs"]["restart_from_anneal_repeat_a"]["start"] == "the run anneal_repeat_a"


def test_restart_without_a_study_names_the_missing_summary(tmp_path, capsys):
    from highjump.cli import main

    assert main(["optimise", "2", "--restart", "--results", str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "opt2" in err and "summary.json" in err and "highjump optimise" in err


def test_a_restart_refuses_to_run_side_by_side(tmp_path, capsys):
    from highjump.cli import main

    assert main(["optimise", "1", "--restart", "--side-by-side", "2", "--results",
                 str(tmp_path)]) == 2
    assert "a restart is one run" in capsys.readouterr().err


def test_report_names_a_restart_as_the_best_run_with_its_gain():
    from highjump.studies.report import _best_run

    runs = {"main": {"objective_m": 1.7922}, "restart_from_opt3": {"objective_m": 1.8068}}
    assert _best_run({"best_run": "restart_from_opt3", "runs": runs}) == \
        "restart_from_opt3 (+14.6 mm over main)"
    assert _best_run({"best_run": "main", "runs": runs}) == "main"


def test_runs_side_by_side_on_dask_give_the_serial_study(match_summary, tmp_path):
    """The three runs as tasks on a two-worker LocalCluster, one core each: the same
    summary as the serial study on two threads (an annealing run does not depend on its batch
    size), each run's record kept as it finishes; a rerun with --resume reruns nothing."""
    from highjump.distribute import dask_client
    from highjump.studies.run import run_study

    kw = {"match_summary": match_summary, "progress": False, "evaluations": 60}
    serial = run_study(1, results=tmp_path / "serial", workers=2, **kw)
    with dask_client(workers=2) as client:
        side = run_study(1, results=tmp_path / "side", client=client, **kw)
        runs = tmp_path / "side" / "studies" / "opt1" / "runs"
        assert sorted(p.name for p in runs.glob("*.json")) == [
            "main.json", "repeat_a.json", "repeat_b.json"]
        stamp = {p.name: p.stat().st_mtime_ns for p in runs.glob("*.json")}
        again = run_study(1, results=tmp_path / "side", client=client, resume=True, **kw)
        assert {p.name: p.stat().st_mtime_ns for p in runs.glob("*.json")} == stamp
    for s in (side, again):
        assert {k: v for k, v in s.items() if k != "minutes"} == \
            {k: v for k, v in serial.items() if k != "minutes"} | {
                "runs": {n: {**r, "minutes": s["runs"][n]["minutes"]}
                         for n, r in serial["runs"].items()}}
