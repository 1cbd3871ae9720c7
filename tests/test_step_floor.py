"""The simulation's step error in the floor (Comparison.add_step_floor): the video channels
are converged at the default step, the force plate's impact is not, and the floor only grows."""

import numpy as np
import pytest

from highjump.diagnosis.comparison import Comparison
from highjump.diagnosis.run import trial_plate
from highjump.match.objective import read_recording
from highjump.studies.objectives import MatchedModel

MATCH = "docs/results/quick/match_summary.json"


@pytest.fixture(scope="module")
def pair():
    m = MatchedModel(MATCH)
    sim = m.simulator
    x = sim.feasible_controls(m.match_parameters)
    args = (sim, x, read_recording(m.recording), m.processed)
    plain = Comparison.build(*args, draws=8, plate=trial_plate(m))
    stepped = Comparison.build(*args, draws=8, plate=trial_plate(m), step_floor=True)
    return plain, stepped


def test_video_is_converged_at_the_step(pair):
    _, b = pair
    assert b.step_error[:b.n_video].max() < 0.1  # measured 0.03 floors


def test_the_plates_impact_is_not(pair):
    """The largest step error of each plate axis is at the impact (first 15 % of contact),
    the vertical one several floors (measured 21); elsewhere it is under a floor (median 0.2).
    The horizontal impact is converged to about a floor since session 22 (1.2; was 11): a
    step's stages see the anchor a sliding point has dragged."""
    _, b = pair
    e, k = b.step_error[b.n_video:], len(b.plate.t)
    for axis in range(2):
        s = e[axis * k:(axis + 1) * k]
        assert np.argmax(s) < 0.15 * k and np.median(s) < 1.0
    assert e[k:].max() > 3.0 and e[:k].max() < 3.0


def test_the_floor_only_grows_by_the_step_error(pair):
    a, b = pair
    ratio = b.plate.floor / a.plate.floor
    np.testing.assert_allclose(ratio, np.sqrt(1.0 + b.step_error[b.n_video:] ** 2),
                               rtol=1e-9)
    for c in a.floor:
        assert np.all(b.floor[c] >= a.floor[c] * (1.0 - 1e-12))
