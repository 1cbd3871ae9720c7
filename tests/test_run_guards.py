"""A newcomer's run is never lost or silent: an unfinished checkpoint is not overwritten
without --fresh, and progress reaches a log file as plain lines."""

import json
import subprocess
import sys

import pytest

from highjump.optimise.checkpoint import (
    UnfinishedCheckpoint,
    checkpoint_progress,
    refuse_to_overwrite,
    write_checkpoint,
)
from highjump.optimise.progress import ProgressBar


def _checkpoint(path, termination):
    write_checkpoint(path, {"problem": "test"}, {"nfev": 1234, "termination": termination})


def test_unfinished_checkpoint_is_refused_unless_resume_or_fresh(tmp_path):
    ck = tmp_path / "checkpoint.json"
    refuse_to_overwrite([ck], resume=False, fresh=False)  # nothing there: fine
    _checkpoint(ck, None)
    assert checkpoint_progress(ck)["evaluations"] == 1234
    with pytest.raises(UnfinishedCheckpoint, match=r"1234 evaluations.*--resume.*--fresh"):
        refuse_to_overwrite([ck], resume=False, fresh=False)
    refuse_to_overwrite([ck], resume=True, fresh=False)
    refuse_to_overwrite([ck], resume=False, fresh=True)
    _checkpoint(ck, "maxevl")  # a finished run may be overwritten by a new one
    refuse_to_overwrite([ck], resume=False, fresh=False)
    ck.write_text("{not json")
    with pytest.raises(UnfinishedCheckpoint, match="unreadable"):
        refuse_to_overwrite([ck], resume=False, fresh=False)


@pytest.mark.parametrize("command", [["match", "--out", "{dir}"],
                                     ["optimise", "1", "--results", "{dir}"]])
def test_cli_refuses_to_overwrite_an_unfinished_run(tmp_path, command):
    folder = tmp_path if command[0] == "match" else tmp_path / "studies" / "opt1"
    name = "checkpoint.json" if command[0] == "match" else "main.checkpoint.json"
    folder.mkdir(parents=True, exist_ok=True)
    _checkpoint(folder / name, None)
    before = (folder / name).read_bytes()
    args = [a.format(dir=tmp_path) for a in command]
    run = subprocess.run([sys.executable, "-m", "highjump.cli", *args], capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 2
    assert "unfinished run (1234 evaluations" in run.stderr and "--fresh" in run.stderr
    assert "Traceback" not in run.stderr
    assert (folder / name).read_bytes() == before


def test_progress_lines_when_stderr_is_not_a_terminal(monkeypatch, capsys):
    monkeypatch.setenv("HIGHJUMP_PROGRESS_S", "0")
    bar = ProgressBar(100, 0, True, "anneal")
    for done in (10, 50):
        bar.update(done, best="1.62")
    bar.close()
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines[0].startswith("anneal: 10/100 evaluations (10 %)") and "best 1.62" in lines[0]
    assert "left" in lines[0] and lines[-1].startswith("anneal: 50/100") and "in all" in lines[-1]


def test_no_progress_means_no_lines(capsys):
    bar = ProgressBar(100, 0, False, "anneal")
    bar.update(50)
    bar.close()
    assert capsys.readouterr().err == ""


def test_checkpoint_written_is_json(tmp_path):
    _checkpoint(tmp_path / "c.json", None)
    assert json.loads((tmp_path / "c.json").read_text())["state"]["nfev"] == 1234


def test_every_option_of_every_command_has_help():
    import argparse

    from highjump.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    missing = [(name, a.dest) for name, p in sub.choices.items() for a in p._actions
               if not isinstance(a, argparse._HelpAction) and not a.help]
    assert missing == []


@pytest.mark.parametrize("extra", [["--rk4-finish", "1000"],
                                   ["--integrator", "hybrid", "--rk4-finish", "-5"],
                                   ["--restart", "--integrator", "hybrid", "--rk4-finish", "9"]])
def test_an_rk4_finish_is_refused_where_it_means_nothing(tmp_path, capsys, extra):
    from highjump.cli import main

    code = main(["optimise", "2", "--results", str(tmp_path), "--no-progress", *extra])
    err = capsys.readouterr().err
    assert code == 2 and "--rk4-finish" in err and "Traceback" not in err
    assert not any(tmp_path.iterdir())  # nothing started, nothing written


def test_the_rk4_finish_lasts_four_whole_temperature_stages_of_every_budget(tmp_path):
    from highjump.studies.run import finish_evaluations_default, run_study

    # ns * nt * 55 trials a stage (nt = max(100, 5 * 55) at paper), plus the start point
    assert finish_evaluations_default("quick") == 4 * 5 * 5 * 55 + 1 == 5_501
    assert finish_evaluations_default("standard") == 4 * 10 * 10 * 55 + 1 == 22_001
    assert finish_evaluations_default("paper") == 4 * 20 * 275 * 55 + 1 == 1_210_001
    with pytest.raises(ValueError, match="RK4 finish"):  # from Python as from the CLI
        run_study(1, results=tmp_path, integrator="rk4", finish_evaluations=100)
    assert not any(tmp_path.iterdir())
