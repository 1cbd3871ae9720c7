"""`highjump synthesize`: SYNTHETIC recordings with effects added and the answer withheld."""

import pathlib
import subprocess
import sys
import tomllib

import numpy as np
import pytest

import highjump
from highjump.recording import read_csv
from highjump.recording.withheld import TRUTH_FILE, synthesize_withheld


@pytest.fixture(scope="module")
def two_folders(tmp_path_factory):
    base = tmp_path_factory.mktemp("withheld")
    plain = synthesize_withheld({}, 7, base / "none", trials=["main"])
    coupled = synthesize_withheld({"biarticular_coupling": 1.0}, 7, base / "coupled",
                                  trials=["main"])
    return base, plain, coupled


def test_truth_file_holds_the_answer_and_the_recording_does_not(two_folders):
    base, _, coupled = two_folders
    truth = tomllib.loads((base / "coupled" / TRUTH_FILE).read_text())
    assert truth["magnitudes"] == {"biarticular_coupling": 1.0}
    assert truth["effects"]["biarticular_coupling"]["hamstrings_knee_per_hip"] == 0.35
    text = (base / "coupled" / "trial_main.csv").read_text()
    assert text.startswith("# SYNTHETIC") and "biarticular" not in text
    assert read_csv(base / "coupled" / "trial_main.csv").synthetic


def test_same_seed_same_noise_and_the_effect_shows(two_folders):
    base, plain, coupled = two_folders
    a = read_csv(base / "none" / "trial_main.csv")
    b = read_csv(base / "coupled" / "trial_main.csv")
    # before touchdown both jumps are the same flight with the same noise
    np.testing.assert_array_equal(a.xy_m[:a.touchdown_frame], b.xy_m[:b.touchdown_frame])
    # in contact the coupled athlete moves differently (by more than the 3 mm noise)
    n = min(a.takeoff_frame, b.takeoff_frame)
    gap = np.abs(a.xy_m[a.touchdown_frame:n] - b.xy_m[b.touchdown_frame:n]).max()
    assert gap > 0.01, gap


def test_no_matching_or_diagnosis_code_reads_the_truth():
    root = pathlib.Path(highjump.__file__).parent
    for package in ("match", "studies", "optimise", "diagnosis"):
        for path in (root / package).glob("*.py") if (root / package).exists() else []:
            text = path.read_text()
            assert TRUTH_FILE not in text and "withheld import" not in text, path


def test_cli_names_a_bad_effect_without_a_traceback(tmp_path):
    run = subprocess.run([sys.executable, "-m", "highjump.cli", "synthesize", "--effect",
                          "nope=0.5", "--seed", "1", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 2 and "unknown effect 'nope'" in run.stderr
    assert "Traceback" not in run.stderr


def test_a_softer_track_changes_the_contact_and_is_in_the_truth(two_folders, tmp_path):
    """The shipped recordings' track (stiffness factors 0.69 / 0.99 / 0.63) as an option: the
    same noise, landmarks moved in contact (by at most 2.7 mm: the track is nearly invisible
    in the kinematics, less than the 3 mm digitising noise)."""
    base, _, _ = two_folders
    track = {"heel_vertical_stiffness_factor": 0.69, "toe_vertical_stiffness_factor": 0.99,
             "horizontal_stiffness_factor": 0.63}
    truth = synthesize_withheld({}, 7, tmp_path, trials=["main"], track=track)
    assert truth["track"] == track
    assert tomllib.loads((tmp_path / TRUTH_FILE).read_text())["track"] == track
    a = read_csv(base / "none" / "trial_main.csv")
    b = read_csv(tmp_path / "trial_main.csv")
    np.testing.assert_array_equal(a.xy_m[:a.touchdown_frame], b.xy_m[:b.touchdown_frame])
    n = min(a.takeoff_frame, b.takeoff_frame)
    assert 0.001 < np.abs(a.xy_m[a.touchdown_frame:n] - b.xy_m[b.touchdown_frame:n]).max()
