"""What rotation costs (highjump.studies.rotation_cost): Opt 2's band moved to a target, the
sweep's bookkeeping and its resume."""

from __future__ import annotations

import json

import numpy as np
import pytest

from highjump.match.run import DEFAULT_RECORDING, start_point
from highjump.physics.activation import ACTIVATION_PARAMETER_NAMES
from highjump.studies.objectives import MatchedModel, penalties_m


@pytest.fixture()
def study(tmp_path):
    """A results folder with a match and a 30-evaluation Opt 1."""
    from highjump.studies.run import run_study

    path = tmp_path / "match" / "summary.json"
    path.parent.mkdir()
    path.write_text(json.dumps({
        "recording": str(DEFAULT_RECORDING),
        "stiffness_factors": {"heel": 1.0, "toe": 1.0, "horizontal": 1.0},
        "parameters": dict(zip([*ACTIVATION_PARAMETER_NAMES, "a", "b", "c"],
                               start_point().tolist(), strict=True))}))
    run_study(1, match_summary=path, results=tmp_path, workers=1, progress=False,
              evaluations=30)
    return tmp_path, path


def test_band_centred_on_a_target_keeps_opt2s_width_and_slope():
    rec = 20.0  # band +-2 kg m^2/s wide, 0.05 m per 0.2 kg m^2/s beyond
    assert penalties_m(2, 41.0, rec, 0, 0, am_target=40.0)[0] == 0.0
    assert penalties_m(2, 43.0, rec, 0, 0, am_target=40.0)[0] == pytest.approx(0.25)
    assert penalties_m(2, 23.0, rec, 0, 0, am_target=None)[0] == pytest.approx(0.25)
    assert penalties_m(1, 43.0, rec, 0, 0, am_target=40.0)[0] == 0.0  # Opt 1: no band


def test_target_at_the_recording_is_opt2(study):
    _, match = study
    x = np.array(start_point()[:55])
    plain = MatchedModel(match)
    moved = MatchedModel(match, am_target_kg_m2_s=plain.recorded_angular_momentum)
    assert moved.outcome(x, 2).score_m == plain.outcome(x, 2).score_m


def test_sweep_writes_each_target_and_skips_done_ones(study):
    from highjump.studies.rotation_cost import rotation_cost

    results, match = study
    doc = rotation_cost(results, factors=(1.0, 2.0), evaluations=40, workers=1,
                        progress=False)
    rec = MatchedModel(match).recorded_angular_momentum
    assert [p["target_kg_m2_s"] for p in doc["points"]] == pytest.approx([rec, 2 * rec])
    high = doc["points"][1]
    model = MatchedModel(match, am_target_kg_m2_s=2 * rec)
    o = model.outcome(np.array(high["x"]), 2)
    assert o.score_m == pytest.approx(high["objective_m"], abs=1e-12)
    assert high["objective_m"] >= high["start_objective_m"]  # the annealer keeps its start
    src = high["rotation_sources"]
    # (from the histories, which end up to a step after the liftoff: test_rotation)
    assert src["takeoff_kg_m2_s"] == pytest.approx(o.angular_momentum_kg_m2_s, abs=5e-4)
    out = results / "studies" / "rotation_cost"
    assert (out / "rotation_cost.png").stat().st_size > 10_000
    assert (out / "rotation_cost.csv").read_text().count("\n") == 3
    again = rotation_cost(results, factors=(1.0, 2.0), evaluations=40, workers=1,
                          progress=False)
    assert again["points"] == json.loads((out / "rotation_cost.json").read_text())["points"]
    assert [p["x"] for p in again["points"]] == [p["x"] for p in doc["points"]]
    with pytest.raises(ValueError, match="--fresh") as err:  # another schedule: refused
        rotation_cost(results, factors=(1.0,), budget="standard", evaluations=40, workers=1,
                      progress=False)
    assert "rotation_cost.json" in str(err.value) and "'budget': 'quick'" in str(err.value)
    from highjump.studies.rotation_table import rotation_cost_markdown

    text = "\n".join(rotation_cost_markdown(results))
    assert f"| {2 * rec:.1f} | {o.angular_momentum_kg_m2_s:.1f} | {o.peak_height_m:.3f} |" in text
    assert (results / "figures" / "rotation_cost.png").exists()
