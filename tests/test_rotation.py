"""Where the takeoff rotation comes from (highjump.checks.rotation): the ground forces'
moments about the mass centre must account for the whole change of angular momentum (gravity
has none), and agree with the same integral taken from the exported histories."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from highjump.api import history_columns, load_simulator
from highjump.checks.rotation import TERMS, rotation_sentence, rotation_sources
from highjump.physics.activation import STARTING_GUESS_PATH, load_activations
from highjump.studies.rotation_table import rotation_markdown, rotation_row


@pytest.fixture(scope="module")
def takeoff():
    sim = load_simulator()
    x = load_activations(STARTING_GUESS_PATH)
    run = sim.run(x)
    assert run.ok
    return sim, x, run


def test_ground_moments_account_for_the_change_of_angular_momentum(takeoff):
    sim, x, run = takeoff
    s = rotation_sources(sim, x, run.histories)
    change = s.takeoff_kg_m2_s - s.touchdown_kg_m2_s
    scale = sum(abs(v) for v in s.sources_kg_m2_s.values())
    assert scale > 20.0 and abs(change) > 1.0  # a real takeoff, not a null case
    assert abs(s.residual_kg_m2_s) < 1e-4 * scale  # the angular-momentum theorem, to RK4 order
    # the histories end up to a step after the liftoff the result is taken at: the same
    # angular momentum but for the full step's error across the force's end (1e-4)
    assert s.takeoff_kg_m2_s == pytest.approx(run.angular_momentum_kg_m2_s, abs=5e-4)
    assert s.vertical_kg_m2_s < 0.0 < s.horizontal_kg_m2_s  # foot ahead, braking below
    assert s.cumulative_kg_m2_s.shape == (len(s.time_s), len(TERMS))
    assert np.allclose(s.cumulative_kg_m2_s[-1], list(s.sources_kg_m2_s.values()),
                       rtol=0.05, atol=0.5)


def test_sources_agree_with_the_exported_histories(takeoff):
    """The same moments from the simulate JSON's columns (toe, heel, mass centre, forces),
    trapezoid on the stored steps: within a few percent (the spikes between samples)."""
    sim, x, run = takeoff
    s = rotation_sources(sim, x, run.histories)
    cols = {k: np.asarray(v) for k, v in history_columns(sim, run).items()}
    t = cols["time_s"]

    def integral(f):
        return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))

    for p in ("toe", "heel"):
        rx, ry = cols[f"{p}_x_m"] - cols["com_x_m"], cols[f"{p}_y_m"] - cols["com_y_m"]
        assert integral(-rx * cols[f"{p}_fy_n"]) == pytest.approx(
            s.sources_kg_m2_s[f"{p}_vertical"], rel=0.05, abs=0.5)
        assert integral(ry * cols[f"{p}_fx_n"]) == pytest.approx(
            s.sources_kg_m2_s[f"{p}_horizontal"], rel=0.05, abs=0.5)


def test_report_section_and_sentence(takeoff):
    sim, x, run = takeoff
    s = rotation_sources(sim, x, run.histories)
    rows = [rotation_row("Match", s), rotation_row("Opt 1", s)]
    text = "\n".join(rotation_markdown(rows, {"Match": s, "Opt 1": s}))
    assert f"| at takeoff | {s.takeoff_kg_m2_s:.1f} | {s.takeoff_kg_m2_s:.1f} |" in text
    assert "by 0.0 more" in rotation_sentence(s, s)
    more = replace(s, sources_kg_m2_s={**s.sources_kg_m2_s,
                                       "toe_vertical": s.sources_kg_m2_s["toe_vertical"] - 5.0,
                                       "heel_horizontal": s.sources_kg_m2_s["heel_horizontal"]
                                       + 2.0})
    text = rotation_sentence(s, more)
    assert "turns it backward by 5.0 more" in text and "force forward by 2.0 more" in text
