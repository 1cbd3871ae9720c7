"""The shipped SYNTHETIC recordings: labelled, reproducible, and faithful to Table 1."""

import tomllib

import numpy as np
import pytest

from highjump.body.landmarks import LANDMARK_NAMES
from highjump.recording import read_c3d, read_csv
from highjump.recording import synthesize as syn
from highjump.recording.processing import process
from highjump.recording.touchdown_estimate import flight_touchdown_conditions
from highjump.recording.trial import Recording

TRIALS = ("main", "fast", "slow")


@pytest.fixture(scope="module")
def provenance():
    return tomllib.loads(syn.PROVENANCE.read_text())


@pytest.mark.parametrize("trial", TRIALS)
def test_shipped_trials_are_synthetic_in_both_formats(trial):
    csv_path = syn.DATA / f"trial_{trial}.csv"
    assert csv_path.read_text().startswith("# SYNTHETIC RECORDING")
    a = read_csv(csv_path)
    b = read_c3d(syn.DATA / f"trial_{trial}.c3d")
    assert a.synthetic and b.synthetic
    assert a.landmark_names == b.landmark_names == LANDMARK_NAMES
    assert (a.touchdown_frame, a.takeoff_frame) == (b.touchdown_frame, b.takeoff_frame)
    np.testing.assert_allclose(b.xy_m, a.xy_m, rtol=2**-23, atol=1e-9)
    # the elite range; the slow trial of the public-strength reference athlete takes 0.219 s
    # (provenance.toml), longer than an elite contact: a finding, not something to tune away
    assert 0.15 <= a.contact_time_s <= (0.20 if trial != "slow" else 0.225)


def test_regeneration_reproduces_the_shipped_recording(provenance, tmp_path):
    from highjump.physics.activation import load_activations
    from highjump.recording.csv_format import write_csv

    rng = np.random.default_rng(provenance["recording"]["seed"])
    rec = syn.make_trial("main", provenance,
                         load_activations(syn.DATA / "reference_activations_main.toml"), rng)
    write_csv(rec, tmp_path / "trial_main.csv")
    new = (tmp_path / "trial_main.csv").read_text().splitlines()
    shipped = (syn.DATA / "trial_main.csv").read_text().splitlines()
    # the header and column names to the byte; the numbers to 0.5 mm: the generated sparse
    # solve of session 5 changed the operation order (differences from the 12th digit on),
    # and session 22's contact inside a step (the anchor a stage sees, the landing step
    # split) moved the reference model's landmarks by up to 0.2 mm, the 0.4 ms step's
    # error, against 3 mm of digitising noise; the shipped matches name the recording by
    # its sha256, so it is not rewritten
    assert [line for line in new if not line[:1].isdigit() and not line.startswith("-")] == \
        [line for line in shipped if not line[:1].isdigit() and not line.startswith("-")]
    rows = [(np.array(a.split(","), float), np.array(b.split(","), float))
            for a, b in zip(new, shipped, strict=True) if a[:1].isdigit() or a[:1] == "-"]
    assert rows
    for a, b in rows:
        np.testing.assert_allclose(a, b, rtol=0.0, atol=5e-4)


def test_touchdown_conditions_reproduce_table1_within_the_noise(provenance):
    """Each Table 1 entry comes back from the noisy main trial within the spread that the
    stated digitising noise causes: measured by re-noising the noiseless landmarks."""
    from highjump.physics.activation import load_activations
    from highjump.runtime.touchdown import TABLE1_PATH

    table1 = tomllib.loads(TABLE1_PATH.read_text())["touchdown"]
    shipped = read_csv(syn.DATA / "trial_main.csv")
    sim = syn.reference_simulator(provenance, TABLE1_PATH)
    acts = load_activations(syn.DATA / "reference_activations_main.toml")
    result = sim.run(acts)
    rec = provenance["recording"]
    times, clean, td, to = syn.sample_landmarks(sim, result, acts, rec["rate_hz"],
                                                rec["frames_before_touchdown"],
                                                rec["frames_after_takeoff"])
    sigma = rec["digitising_noise_sigma_m"]
    rng = np.random.default_rng(99)
    draws = []
    for _ in range(30):
        noisy = Recording(name="mc", landmark_names=LANDMARK_NAMES, time_s=times - times[0],
                          xy_m=clean + rng.normal(0.0, sigma, clean.shape),
                          rate_hz=rec["rate_hz"], touchdown_frame=td, takeoff_frame=to,
                          synthetic=True, digitising_noise_sigma_m=sigma)
        draws.append(flight_touchdown_conditions(process(noisy, sim.athlete)))
    extracted = flight_touchdown_conditions(process(shipped, sim.athlete))
    for key, value in table1.items():
        if key == "source":
            continue
        spread = np.std([d[key] for d in draws])
        bias = np.mean([d[key] for d in draws]) - value
        assert abs(extracted[key] - value) <= abs(bias) + 4 * spread + 1e-9, (
            f"{key}: extracted {extracted[key]:.3f}, Table 1 {value}, noise sd {spread:.3f}")
        # noiseless landmarks give Table 1 exactly (the estimator has no bias of its own)
    exact = flight_touchdown_conditions(process(
        Recording(name="clean", landmark_names=LANDMARK_NAMES, time_s=times - times[0],
                  xy_m=clean, rate_hz=rec["rate_hz"], touchdown_frame=td, takeoff_frame=to,
                  synthetic=True, digitising_noise_sigma_m=None), sim.athlete))
    for key, value in table1.items():
        if key != "source":
            assert exact[key] == pytest.approx(value, abs=0.05), key
