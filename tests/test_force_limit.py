"""The studies' optional force limit: peak ground forces on every result, the penalty's
arithmetic, and the limit carried from the run into its summary and report."""

import json
from pathlib import Path

import numpy as np
import pytest

from highjump.body.athlete import load_athlete
from highjump.physics.activation import ACTIVATION_PARAMETER_NAMES
from highjump.runtime.batch import BatchSimulator
from highjump.studies.objectives import (
    FORCE_PENALTY_M_PER_BW,
    MatchedModel,
    force_penalty_m,
)

QUICK = Path(__file__).resolve().parents[1] / "docs" / "results" / "quick"


def _x(name):
    params = json.loads((QUICK / f"{name}_summary.json").read_text())["parameters"]
    return np.array([params[n] for n in ACTIVATION_PARAMETER_NAMES])


@pytest.fixture(scope="module")
def model():
    return MatchedModel(QUICK / "match_summary.json", force_limit_bw=8.0)


def test_peak_forces_are_the_largest_total_ground_forces_of_the_contact(model):
    sim = model.simulator
    x = _x("opt1")
    run = sim.run(x)
    aux = run.histories["aux"]
    assert run.peak_vertical_force_n == np.max(aux[:, 1] + aux[:, 3])
    assert run.peak_horizontal_force_n == np.max(np.abs(aux[:, 0] + aux[:, 2]))
    batch = BatchSimulator(sim, threads=2).run_many(np.array([x, _x("match")]))
    assert batch[0].peak_vertical_force_n == run.peak_vertical_force_n
    assert batch[0].peak_horizontal_force_n == run.peak_horizontal_force_n
    assert batch[1].peak_vertical_force_n == sim.run(_x("match")).peak_vertical_force_n


def test_force_penalty_is_0_05_m_per_body_weight_above_the_limit():
    assert force_penalty_m(10.0, 8.0) == pytest.approx(0.10, rel=1e-12)
    assert force_penalty_m(7.9, 8.0) == 0.0
    assert force_penalty_m(30.0, None) == 0.0  # no limit: the paper's objectives


def test_the_force_limited_score_is_the_height_less_the_penalty(model):
    """The shipped quick Opt 1 slaps at about 15 body weights: scored with the limit it loses
    0.05 m per body weight above 8; body weight from the athlete file's own mass."""
    x = _x("opt1")
    run = model.simulator.run(x, keep_histories=False)
    weight = load_athlete().total_mass_kg * model.simulator.model.gravity
    peak_bw = run.peak_vertical_force_n / weight
    assert peak_bw > 12.0
    for kind in (1, 2, 3):
        plain = MatchedModel(QUICK / "match_summary.json").outcome(x, kind)
        limited = model.outcome(x, kind)
        assert limited.peak_vertical_force_bw == pytest.approx(peak_bw, rel=1e-12)
        assert limited.force_penalty_m == pytest.approx(
            FORCE_PENALTY_M_PER_BW * (peak_bw - 8.0), rel=1e-9)
        assert limited.score_m == pytest.approx(plain.score_m - limited.force_penalty_m,
                                                abs=1e-12)
        assert plain.force_penalty_m == 0.0


@pytest.mark.parametrize("bad", [0.0, -3.0, float("nan")])
def test_a_force_limit_that_is_not_positive_is_refused(bad):
    with pytest.raises(ValueError, match="force limit"):
        MatchedModel(QUICK / "match_summary.json", force_limit_bw=bad)


def test_studies_run_with_different_force_limits_are_refused(tmp_path):
    from highjump.studies.tables import study_force_limit

    for kind, limit in zip((1, 2, 3, 4), (8.0, 8.0, None, 8.0), strict=True):
        folder = tmp_path / "studies" / f"opt{kind}"
        folder.mkdir(parents=True)
        (folder / "summary.json").write_text(json.dumps({"force_limit_bw": limit}))
    with pytest.raises(ValueError, match="different force limits"):
        study_force_limit(tmp_path)
    (tmp_path / "studies" / "opt3" / "summary.json").write_text('{"force_limit_bw": 8.0}')
    assert study_force_limit(tmp_path) == 8.0


def test_a_short_force_limited_study_records_its_limit(tmp_path):
    from highjump.studies.run import run_study

    s = run_study(1, match_summary=QUICK / "match_summary.json", results=tmp_path, workers=1,
                  progress=False, evaluations=150, force_limit_bw=8.0)
    assert s["force_limit_bw"] == 8.0
    nominal = s["runs"][s["best_run"]]["nominal"]
    assert nominal["score_m"] == pytest.approx(
        nominal["peak_height_m"] - nominal["force_penalty_m"], abs=1e-12)
    saved = json.loads((tmp_path / "studies" / "opt1" / "summary.json").read_text())
    assert saved["force_limit_bw"] == 8.0


def test_the_shipped_force_limited_optima_stay_inside_the_vertical_range():
    """docs/results/quick_force_limited re-simulated: each optimum's stored height, and its
    vertical peak inside the audit's 8 BW (the limit held what it was set to hold)."""
    folder = QUICK.parent / "quick_force_limited"
    model = MatchedModel(folder / "match_summary.json", force_limit_bw=7.9)
    for kind in (1, 2, 3, 4):
        doc = json.loads((folder / f"opt{kind}_summary.json").read_text())
        assert doc["force_limit_bw"] == 7.9
        x = np.array([doc["parameters"][n] for n in ACTIVATION_PARAMETER_NAMES])
        out = model.outcome(x, min(kind, 3))
        # (the contact ends at the liftoff since session 20: the heights moved by <= 26 um;
        # session 22's contact inside a step, the anchor a stage sees and the landing step
        # split: by -0.56 / -0.43 / +0.26 / -0.07 mm, the 0.4 ms step's error on these slaps)
        assert out.peak_height_m == pytest.approx(doc["peak_height_m"], abs=1e-3)
        assert out.peak_vertical_force_bw <= 8.0
