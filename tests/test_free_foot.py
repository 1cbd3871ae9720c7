"""The free (swing) foot: its interim history, its generated heights, and a run that stops when
it reaches the ground (the model has no contact for it)."""

import math
import tomllib

import numpy as np
import pytest

from highjump.body.landmarks import LANDMARK_NAMES, landmark_positions
from highjump.checks.audit import history_metrics
from highjump.generated import full as eom
from highjump.physics.activation import load_activations
from highjump.physics.prescribed import interim_motion
from highjump.recording.csv_format import read_csv
from highjump.runtime.dynamics import NQ
from highjump.runtime.scenario import Scenario
from highjump.runtime.simulation import FREE_FOOT_DOWN, STATUS
from highjump.runtime.touchdown import (
    TABLE1_PATH,
    TouchdownFileError,
    load_touchdown,
    touchdown_from_tables,
)

RECORDINGS = TABLE1_PATH.parent.parent / "recordings"
MATCH = TABLE1_PATH.parent.parent.parent.parent / "docs/results/quick/match_activations.toml"


def test_two_stage_history_meets_its_boundary_conditions():
    """Table 1's angle and rate at 0; rest at the target at t1 and at the final angle at t2
    (zero rate and acceleration); held after."""
    rad = math.radians
    m = interim_motion({"elbow": (rad(92), rad(-1320)), "free_knee": (rad(68), rad(1271))},
                       {"elbow": (rad(70), 0.06), "free_knee": (rad(65), 0.08, rad(90), 0.17)})
    knee = slice(3, 6)
    np.testing.assert_allclose(m.at(0.0)[knee], [rad(68), rad(1271), 0.0], atol=1e-12)
    np.testing.assert_allclose(m.at(0.08)[knee], [rad(65), 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(m.at(0.17)[knee], [rad(90), 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(m.at(0.3)[knee], [rad(90), 0.0, 0.0], atol=1e-12)
    # rest to rest is symmetric: half way in time is half way in angle
    assert m.at(0.125)[3] == pytest.approx(rad(77.5), abs=1e-12)
    np.testing.assert_allclose(m.at(0.06)[:3], [rad(70), 0.0, 0.0], atol=1e-9)


def _tables(**interim):
    data = tomllib.loads(TABLE1_PATH.read_text())
    data["interim_prescribed"].update(interim)
    return data


def test_final_stage_is_read_and_checked():
    td = touchdown_from_tables(_tables(), "table1")
    assert td["interim_prescribed"]["free_knee"] == pytest.approx(
        (math.radians(65.0), 0.08, math.radians(90.0), 0.17))
    assert len(td["interim_prescribed"]["elbow"]) == 2
    bad = _tables()
    del bad["interim_prescribed"]["free_knee_final_time_s"]
    with pytest.raises(TouchdownFileError, match="free_knee_final_deg.*free_knee_final_time_s"):
        touchdown_from_tables(bad, "bad.toml")
    with pytest.raises(TouchdownFileError, match="bad.toml.*expected a time after"):
        touchdown_from_tables(_tables(free_knee_final_time_s=0.05), "bad.toml")
    with pytest.raises(TouchdownFileError, match="free_knee_final_deg.*a number"):
        touchdown_from_tables(_tables(free_knee_final_deg="ninety"), "bad.toml")


@pytest.fixture(scope="module")
def match_run():
    sim = Scenario().simulator()
    return sim, sim.run(load_activations(MATCH))


def test_generated_heights_are_the_free_foot_landmarks(match_run):
    sim, result = match_run
    h = result.histories
    contact_forward = sim.athlete.contact.heel_contact_forward_m
    for k in (0, 100, 200, len(h["time_s"]) - 1):
        q, u = h["state"][k, :NQ], h["state"][k, NQ:2 * NQ]
        r = sim.model.prescribed.at(h["time_s"][k])
        out = np.zeros(2)
        eom.free_foot_heights(q, u, r, sim.model.p, out)
        lm = landmark_positions(sim.athlete, q, u, r, sim.model.p)
        phi = np.zeros(len(eom.SEGMENT_ANGLES))
        eom.segment_angles(q, u, r, sim.model.p, phi)
        # forward on the free foot is the free shank's direction turned 90 deg anticlockwise
        forward_y = math.cos(phi[eom.SEGMENT_ANGLES.index("phi_free_shank")])
        assert out[0] == pytest.approx(lm[LANDMARK_NAMES.index("free_toe"), 1], abs=1e-12)
        # the landmark is the heel's posterior edge, the generated point the contact point
        assert out[1] == pytest.approx(
            lm[LANDMARK_NAMES.index("free_heel"), 1] + contact_forward * forward_y, abs=1e-12)


def test_the_shipped_history_keeps_the_free_foot_up(match_run):
    sim, result = match_run
    from highjump.api import history_columns

    assert result.ok
    clearance = history_metrics(history_columns(sim, result), 800.0)["free_foot_clearance_m"]
    assert 0.04 < clearance < 0.2


def test_a_free_foot_through_the_ground_stops_the_run():
    """The sessions 1-8 history (free knee to 100 deg by 80 ms, held) swings the free foot
    into the ground: the run stops at the first step that puts it there, flagged."""
    td = load_touchdown(TABLE1_PATH)
    td["interim_prescribed"]["free_knee"] = (math.radians(100.0), 0.08)
    sim = Scenario(touchdown=td).simulator()
    result = sim.run(load_activations(MATCH))
    assert not result.ok and result.status == STATUS[FREE_FOOT_DOWN]
    h = result.histories
    heights = []
    for k in (-2, -1):
        out = np.zeros(2)
        eom.free_foot_heights(h["state"][k, :NQ], h["state"][k, NQ:2 * NQ],
                              sim.model.prescribed.at(h["time_s"][k]), sim.model.p, out)
        heights.append(out.min())
    assert heights[0] >= 0.0 > heights[1]
    assert 0.02 < result.contact_time_s < 0.1


@pytest.mark.parametrize("trial", ["main", "fast", "slow"])
def test_shipped_recordings_keep_the_free_foot_above_the_ground(trial):
    rec = read_csv(RECORDINGS / f"trial_{trial}.csv")
    for name in ("free_toe", "free_heel"):
        y = rec.xy_m[:, rec.landmark_names.index(name), 1]
        assert np.nanmin(y) > 0.01, name  # 3 mm digitising noise: 10 mm is > 3 sigma
