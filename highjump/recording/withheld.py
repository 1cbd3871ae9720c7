"""`highjump synthesize`: SYNTHETIC recordings with named effects added, the truth withheld.

For the gap diagnosis and its validation: the paper's model (the athlete file, its contact
stiffnesses, no track factors) plus the effects given as NAME=MAGNITUDE (0..1 across each
effect's realistic range; none = the model plus digitising noise only), driven by the shipped
reference activations of each trial from its touchdown. Written: trial_<name>.csv (and .c3d)
and its force plate trial_<name>_force.csv for every trial of provenance.toml, labelled
SYNTHETIC, and truth.toml with the effects, magnitudes and seed: the answer, which no matching
or diagnosis code reads (tested).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import tomli_w

from highjump.effects import EffectSet
from highjump.physics.activation import load_activations
from highjump.recording.force_plate import write_force_plate
from highjump.recording.synthesize import DATA, PROVENANCE, force_plate_of, recording_of
from highjump.runtime.scenario import Scenario

TRUTH_FILE = "truth.toml"
PLATE_STREAM = 7  # the force plates' noise: seed [seed, PLATE_STREAM]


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
    plate_rng = np.random.default_rng([seed, PLATE_STREAM])  # the landmarks' draws unchanged
    rec = provenance["recording"]
    names = list(trials or provenance["trials"])
    written = {}
    for name in names:
        sim, activations = _reference(provenance, name, effects, track)
        # the description names no effect: the recording must not give the answer away
        recording = recording_of(sim, name, rec, activations, rng,
                                 "SYNTHETIC high-jump takeoff of the synthetic elite male "
                                 "(highjump: the paper's model plus withheld effects, seed "
                                 f"{seed})")
        write_csv(recording, out / f"trial_{name}.csv")
        _write_plate(provenance, sim, recording, activations, plate_rng, seed, out)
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


def synthesize_plates(magnitudes: dict[str, float], seed: int, out_dir, trials=None,
                      track=None) -> list[Path]:
    """The force plates of recordings `synthesize_withheld` wrote earlier into out_dir
    (trial_<name>_force.csv, the same as it writes now: the plates' noise has its own
    stream), for recordings made before it wrote plates."""
    from highjump.recording.csv_format import read_csv

    provenance = tomllib.loads(PROVENANCE.read_text())
    effects = EffectSet.from_magnitudes(magnitudes)
    out = Path(out_dir)
    plate_rng = np.random.default_rng([seed, PLATE_STREAM])
    written = []
    for name in list(trials or provenance["trials"]):
        sim, activations = _reference(provenance, name, effects, track)
        recording = read_csv(out / f"trial_{name}.csv")
        written.append(_write_plate(provenance, sim, recording, activations, plate_rng, seed,
                                    out))
    return written


def _reference(provenance: dict, name: str, effects: EffectSet, track):
    """The reference simulator of one trial with the effects, and its activations."""
    trial = provenance["trials"][name]
    sim = Scenario(touchdown=(DATA / trial["touchdown"]).resolve(),
                   step_s=provenance["recording"]["step_s"], effects=effects,
                   contact_factors=dict(track or {})).simulator()
    return sim, load_activations(DATA / f"reference_activations_{name}.toml")


def _write_plate(provenance, sim, recording, activations, rng, seed: int, out: Path) -> Path:
    plate = force_plate_of(sim, recording, activations, provenance["force_plate"], rng,
                           "SYNTHETIC force plate (highjump: the paper's model plus withheld "
                           f"effects, seed {seed})")
    return write_force_plate(plate, out / f"trial_{recording.name}_force.csv")
