"""`highjump synthesize`: SYNTHETIC recordings with named effects added, the truth withheld.

For the gap diagnosis and its validation: the paper's model (the athlete file, its contact
stiffnesses, no track factors) plus the effects given as NAME=MAGNITUDE (0..1 across each
effect's realistic range; none = the model plus digitising noise only), driven by the shipped
reference activations of each trial from its touchdown. Written: trial_<name>.csv (and .c3d)
for every trial of provenance.toml, labelled SYNTHETIC, and truth.toml with the effects,
magnitudes and seed: the answer, which no matching or diagnosis code reads (tested).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import tomli_w

from highjump.effects import EffectSet
from highjump.physics.activation import load_activations
from highjump.recording.synthesize import DATA, PROVENANCE, recording_of
from highjump.runtime.scenario import Scenario

TRUTH_FILE = "truth.toml"


def synthesize_withheld(magnitudes: dict[str, float], seed: int, out_dir, c3d: bool = False,
                        trials=None, track=None) -> dict:
    """Write the recordings and truth.toml; returns the truth (what was written). `track`:
    foot-ground stiffness factors of the track (highjump.runtime.model CONTACT_FACTOR_SLOTS
    names; None: the athlete file's stiffnesses, all factors 1)."""
    from highjump.recording.c3d_write import write_c3d
    from highjump.recording.csv_format import write_csv

    provenance = tomllib.loads(PROVENANCE.read_text())
    effects = EffectSet.from_magnitudes(magnitudes)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    rec = provenance["recording"]
    names = list(trials or provenance["trials"])
    written = {}
    for name in names:
        trial = provenance["trials"][name]
        sim = Scenario(touchdown=(DATA / trial["touchdown"]).resolve(), step_s=rec["step_s"],
                       effects=effects, contact_factors=dict(track or {})).simulator()
        activations = load_activations(DATA / f"reference_activations_{name}.toml")
        # the description names no effect: the recording must not give the answer away
        recording = recording_of(sim, name, rec, activations, rng,
                                 "SYNTHETIC high-jump takeoff of the synthetic elite male "
                                 "(highjump: the paper's model plus withheld effects, seed "
                                 f"{seed})")
        write_csv(recording, out / f"trial_{name}.csv")
        if c3d:
            write_c3d(recording, out / f"trial_{name}.c3d")
        written[name] = {"frames": len(recording.time_s),
                         "contact_frames": recording.takeoff_frame - recording.touchdown_frame}
    truth = {
        "note": "WITHHELD TRUTH of SYNTHETIC recordings: no matching or diagnosis code reads "
                "this file",
        "seed": seed,
        "magnitudes": dict(magnitudes),
        "effects": effects.as_dict(),
        "model": "the paper's model (athlete file, its contact stiffnesses"
                 + (" times the track's factors" if track else "") + ") plus the effects",
        "track": dict(track or {}),
        "activations": {n: f"highjump/data/recordings/reference_activations_{n}.toml"
                        for n in names},
        "trials": written,
    }
    (out / TRUTH_FILE).write_text(tomli_w.dumps(truth))
    return truth
