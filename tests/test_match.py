"""The matching simulation: the objective's pieces and the issue's goal on the main trial."""

import json

import numpy as np
import pytest

from highjump.match.objective import LOWER, PARAMETER_NAMES, UPPER, MatchObjective
from highjump.match.run import DEFAULT_RECORDING, run_match, start_point
from highjump.physics.activation import load_activations
from highjump.recording import synthesize as syn


def test_parameter_layout():
    assert len(PARAMETER_NAMES) == 58 and PARAMETER_NAMES[-3:] == (
        "heel_vertical_stiffness_factor", "toe_vertical_stiffness_factor",
        "horizontal_stiffness_factor")
    np.testing.assert_array_equal(LOWER[-3:], 0.5)  # +-50 % of the initial estimates
    np.testing.assert_array_equal(UPPER[-3:], 1.5)
    x0 = start_point()
    assert np.all((LOWER <= x0) & (x0 <= UPPER))


def test_stiffness_factors_scale_the_contact_model():
    obj = MatchObjective(DEFAULT_RECORDING)
    x = start_point()
    x[55:] = (0.7, 1.2, 0.5)
    obj.evaluate(x)
    base = obj.simulator.model.contact_base
    np.testing.assert_allclose(obj.simulator.model.contact[[0, 1, 3]],
                               base[[0, 1, 3]] * (0.7, 1.2, 0.5), rtol=1e-15)
    np.testing.assert_array_equal(obj.simulator.model.contact[[2, 4, 5]], base[[2, 4, 5]])


def test_a_failed_simulation_scores_low_without_raising():
    obj = MatchObjective(DEFAULT_RECORDING)
    x = start_point()
    x[0] = np.nan
    out = obj.evaluate(x)
    assert not out["result"].ok and out["objective"] == -1000.0


def test_objective_pickles_without_its_simulator():
    import pickle

    obj = MatchObjective(DEFAULT_RECORDING)
    value = obj(start_point())
    clone = pickle.loads(pickle.dumps(obj))
    assert clone._built is None and clone(start_point()) == value


def test_quick_match_reaches_the_papers_quality(tmp_path):
    """Issue goal: RMS score <= 7.8 % and peak height within 0.03 m of the recording's."""
    summary = run_match(out_dir=tmp_path, budget="quick", seed=0, progress=False)
    assert summary["score_pct"] <= 7.8
    assert abs(summary["peak_height_m"] - summary["recorded_peak_height_m"]) <= 0.03
    assert summary["synthetic_recording"] is True
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert saved["evaluations"] == summary["evaluations"] > 0
    for name in ("activations.toml", "histories.csv", "comparison.png"):
        assert (tmp_path / name).stat().st_size > 0
    # the saved parameters reproduce the reported score
    obj = MatchObjective(DEFAULT_RECORDING)
    x = np.array([saved["parameters"][n] for n in PARAMETER_NAMES])
    assert obj.evaluate(x)["difference"].score_pct == pytest.approx(summary["score_pct"],
                                                                    rel=1e-12)
    np.testing.assert_array_equal(load_activations(tmp_path / "activations.toml"), x[:55])


def test_truth_is_withheld_from_matching():
    """No matching code reads the provenance file or the reference activations."""
    import pathlib

    import highjump.match as match_pkg

    for path in pathlib.Path(match_pkg.__file__).parent.glob("*.py"):
        text = path.read_text()
        assert "provenance" not in text and "reference_activations" not in text, path
    assert syn.PROVENANCE.exists()


def test_a_match_with_an_effect_is_rebuilt_with_it(tmp_path):
    """`highjump match --effect`: the summary names the effect, the matched model of the
    studies re-simulates with it (its stored height, not the paper's model's), and the
    diagnosis, which tests candidates against the paper's model, refuses it."""
    from highjump.diagnosis.run import _linearise
    from highjump.effects import EffectSet
    from highjump.match.run import write_outputs
    from highjump.studies.objectives import MatchedModel

    effects = EffectSet.from_magnitudes({"activation_dynamics": 1.0})
    summary = write_outputs(MatchObjective(DEFAULT_RECORDING, effects=effects), start_point(),
                            tmp_path, {"budget": "none"})
    assert summary["effects"] == effects.as_dict()
    model = MatchedModel(tmp_path / "summary.json")
    assert model.effects.names == ("activation_dynamics",)
    x = model.match_parameters
    assert model.simulator.run(x).peak_height_m == pytest.approx(summary["peak_height_m"],
                                                                 abs=1e-9)
    plain = MatchedModel(tmp_path / "summary.json", effects=EffectSet())
    assert abs(plain.simulator.run(x).peak_height_m - summary["peak_height_m"]) > 1e-3
    with pytest.raises(ValueError, match="has effects added"):
        _linearise(model, 2, 0)


@pytest.mark.multiprocess
def test_match_on_a_pool_of_two_equals_one_process(tmp_path):
    """The default changed from two processes to one: the annealer's speculative batches
    make both the same run, to the last bit."""
    kw = dict(budget="standard", seed=3, progress=False, evaluations=300)
    one = run_match(out_dir=tmp_path / "one", workers=1, **kw)
    two = run_match(out_dir=tmp_path / "two", workers=2, **kw)
    assert one["evaluations"] == two["evaluations"] == 300
    assert one["score_pct"] == two["score_pct"]
    assert one["parameters"] == two["parameters"]
    assert two["wasted_speculative_evaluations"] > 0
    assert one["wasted_speculative_evaluations"] == 0


def test_match_on_two_threads_equals_one(tmp_path):
    """Two copies of the objective on two threads (the simulator's kernel without the GIL),
    each with its own stored starts: the same run as one thread, to the last bit."""
    kw = dict(budget="standard", seed=3, progress=False, evaluations=300)
    one = run_match(out_dir=tmp_path / "one", **kw)
    two = run_match(out_dir=tmp_path / "two", threads=2, **kw)
    assert one["score_pct"] == two["score_pct"]
    assert one["parameters"] == two["parameters"]
    assert two["wasted_speculative_evaluations"] > 0 and two["threads"] == 2
    with pytest.raises(ValueError, match="processes or threads"):
        run_match(out_dir=tmp_path / "both", workers=2, threads=2, **kw)
