"""The benchmark suite's own arithmetic (its timings are measured, not tested)."""

import ast

import pytest

from bench.flops import _Counter, count_generated


def test_operation_counter_counts_each_flop_once():
    tree = ast.parse("def f(a, b, c):\n    return math.sqrt(a * b + c - -a / b**3)\n")
    counter = _Counter()
    counter.visit(tree)
    # a*b, +, -, unary -, /, b**3 = two multiplications
    assert counter.flops == 7
    assert counter.calls == {"sqrt": 1}


def test_generated_solve_is_counted_with_its_square_roots():
    counts = count_generated()
    # one square root per unknown in the Cholesky factorisation
    from highjump.generated import full

    assert counts["solve_mass_matrix"]["calls"] == {"sqrt": len(full.COORDINATES)}
    assert counts["mass_matrix_forcing"]["flops"] > 1000


def test_repeats_sweep_runs_each_strategy_from_each_start_and_resumes(tmp_path, capsys):
    """bench.repeats on a tiny budget: three starts per strategy, each run kept as a file,
    a second call runs nothing and reports the same heights."""
    import json

    from bench import repeats

    argv = ["--match", "docs/results/quick/match_summary.json", "--kind", "1",
            "--budget", "quick", "--evaluations", "12", "--cma-evaluations", "6",
            "--out", str(tmp_path), "--no-progress"]
    repeats.main(argv)
    first = json.loads((tmp_path / "opt1" / "summary.json").read_text())
    for strategy in repeats.STRATEGIES:
        row = first["strategies"][strategy]
        assert row["starts"] == ["main", "repeat_a", "repeat_b"]
        assert row["spread_m"] == max(row["peak_heights_m"]) - min(row["peak_heights_m"])
    assert first["strategies"]["anneal"]["evaluations"] == [12, 12, 12]
    repeats.main(argv)
    assert "6 of 6 already done" in capsys.readouterr().err
    again = json.loads((tmp_path / "opt1" / "summary.json").read_text())
    assert again["strategies"] == first["strategies"]


def test_input_errors_truth_fits_once_given_the_true_inputs(tmp_path):
    """bench.input_errors on the main trial of a no-effect case: the reference activations
    and track fit their recording worse with the processed inputs than with the true
    touchdown, worse again than with the true histories too, and at the recording's own step
    the video is at its noise floor (measured 36.4 > 11.0 > 3.97 > 1.20; video 0.75)."""
    import tomllib

    from bench import input_errors as ie
    from highjump.recording.synthesize import PROVENANCE
    from highjump.recording.withheld import synthesize_withheld

    case = ie.CASES[4]
    synthesize_withheld(case["magnitudes"], case["seed"], tmp_path, trials=["main"],
                        track=case["track"])
    rows = ie.trial_errors(tmp_path, "main", case, tomllib.loads(PROVENANCE.read_text()),
                           draws=8)
    rms = [rows[r]["all"] for r in ie.ROWS]
    assert rms[0] > 2 * rms[1] > 2 * rms[2] and rms[3] < rms[2]
    assert rows[ie.ROWS[3]]["video"] < 1.2


@pytest.mark.multiprocess
def test_annealing_layout_pairs_one_worker_against_two(monkeypatch):
    """bench.annealing.layout: each pair must end at the same point (the annealer's
    speculative batches do not change the run), and the figures are positive rates."""
    from bench import annealing
    from bench.subject import load_subject

    monkeypatch.setattr(annealing, "MATCH_EVALUATIONS", 60)
    monkeypatch.setattr(annealing, "LAYOUT_EVALUATIONS", {1: 60, 4: 20})
    out = annealing.layout(load_subject(), repeats=1)
    for name in ("match", "opt1", "opt4"):
        one = out[f"{name}_annealing_one_worker_per_s"]
        two = out[f"{name}_annealing_two_workers_per_s"]
        assert one > 0 and two > 0
        assert out[f"{name}_annealing_two_over_one"] == two / one
