"""`python -m bench.fit_landscape CASE_FOLDER`: what stands between a diagnosis's fit and the truth.

On a no-effect SYNTHETIC case of `highjump gap-validate --rematch` (its folder holds
recording/ with truth.toml and match_<trial>/), for one trial compared on video and plate with
the inputs refitted (the end-to-end configuration):

1. the truth: the reference activations and the track's factors at the processed inputs, then
   polished from there (highjump.diagnosis.polish, the inputs refitted): the basin a fit
   should reach;
2. the match annealed on the compared channels (highjump.diagnosis.anneal_fit), as the
   end-to-end validation does; the same anneal on the video alone; and an anneal started
   near the truth (its activations moved by MOVE of each range, uniformly at random);
3. the misfit along the straight line from each fit to the polished truth, split into its
   video and plate rows (the plate's first 30 ms, the landing, apart from the rest) with
   the contact time: a barrier between the two is a separate local minimum, and the split
   says which rows make it.

Misfits are rms in noise floors over the compared rows (the annealed objective on video and
plate adds the inputs' prior: "objective_video_and_plate"). Writes
OUT/fit_landscape_<trial>_<evaluations>.json and prints the table.
"""

from __future__ import annotations

import argparse
import json
import time
import tomllib
from pathlib import Path

import numpy as np

from highjump.diagnosis import input_nuisance
from highjump.diagnosis.anneal_fit import ComparisonMisfit, anneal_fit
from highjump.diagnosis.comparison import Comparison
from highjump.diagnosis.polish import polish
from highjump.diagnosis.run import trial_plate
from highjump.match.objective import read_recording
from highjump.physics.activation import LOWER_BOUNDS, UPPER_BOUNDS, load_activations
from highjump.recording.synthesize import DATA
from highjump.recording.withheld import TRUTH_FILE
from highjump.runtime.model import CONTACT_FACTOR_SLOTS
from highjump.studies.objectives import MatchedModel

N_CONTROLS = len(LOWER_BOUNDS)
N_INPUTS = input_nuisance.N_PARAMETERS


def truth_of(folder: Path, trial: str) -> tuple[np.ndarray, tuple]:
    """The reference activations and the track's stiffness factors of a no-effect case."""
    path = folder / "recording" / TRUTH_FILE
    truth = tomllib.loads(path.read_text())
    if truth.get("effects"):
        raise SystemExit(f"{path}: its truth has effects ({sorted(truth['effects'])}); "
                         "the null model's fit can reach the truth only in a no-effect case")
    if trial not in truth.get("trials", {}):
        raise SystemExit(f"{path}: no trial {trial!r} (it has {sorted(truth.get('trials', {}))})")
    track = truth.get("track") or {}
    factors = tuple(float(track.get(k, 1.0)) for k in CONTACT_FACTOR_SLOTS)
    # truth.toml names the file from the checkout's root; the package has it in DATA
    name = Path(truth.get("activations", {}).get(trial, f"reference_activations_{trial}.toml"))
    return load_activations(DATA / name.name), factors


LANDING_S = 0.03  # the plate's first 30 ms: heel strike and forefoot landing


class Split:
    """The comparison's misfit of a parameter vector, all rows and video / plate apart (the
    plate's landing window and the rest apart too), with the simulation's contact time."""

    def __init__(self, misfit: ComparisonMisfit):
        self.comp, self.misfit = misfit.comparison, misfit
        landing = self.comp.plate.t - self.comp.plate.touchdown_s < LANDING_S
        self.landing = np.concatenate([landing, landing])  # x rows, then y rows

    def __call__(self, theta) -> dict:
        theta = np.asarray(theta, dtype=float)
        s = self.misfit.simulator(theta)  # theta's factors and inputs (the last one kept)
        controls = s.feasible_controls(theta[:N_CONTROLS])
        r = self.comp.residual(s, controls)
        if r is None:
            return dict.fromkeys(("all", "video", "plate", "plate_landing",
                                  "plate_after_landing", "contact_time_s"))
        n = self.comp.n_video
        plate = r[n:]
        return {"all": _rms(r), "video": _rms(r[:n]), "plate": _rms(plate),
                "plate_landing": _rms(plate[self.landing]),
                "plate_after_landing": _rms(plate[~self.landing]),
                "contact_time_s": float(s.run(controls).contact_time_s)}


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(v**2)))


def _theta(fit) -> np.ndarray:
    """A fit (Annealed, Polished) as one vector: activations, factors, input offsets (zero
    where the inputs were not refitted)."""
    offsets = np.zeros(N_INPUTS) if fit.input_offsets is None else fit.input_offsets
    return np.concatenate([fit.controls, fit.factors, offsets])


def landscape(folder: Path, trial: str, evaluations: int, move: float = 0.05,
              points: int = 11) -> dict:
    model = MatchedModel(folder / f"match_{trial}" / "summary.json")
    sim, processed = model.simulator, model.processed
    recorded = read_recording(model.recording)
    controls = sim.feasible_controls(model.match_parameters)

    def comparison(plate):
        return Comparison.build(sim, controls, recorded, processed, draws=40, seed=0,
                                plate=plate, inputs=True)

    comp, video = comparison(trial_plate(model)), comparison(None)
    objective = ComparisonMisfit(comp, sim, N_CONTROLS, True)
    split = Split(objective)
    truth, factors = truth_of(folder, trial)
    start = np.concatenate([sim.feasible_controls(truth), factors, np.zeros(N_INPUTS)])
    out = {"case": str(folder), "trial": trial, "evaluations": evaluations,
           "truth_at_processed_inputs": split(start)}
    t = time.time()
    polished = _theta(polish(comp, sim, truth, factors, 100, inputs=True))
    out["truth_polished"] = {**split(polished), "seconds": time.time() - t}
    rng = np.random.default_rng(1)
    near = np.clip(truth + move * (UPPER_BOUNDS - LOWER_BOUNDS) * rng.uniform(-1, 1, len(truth)),
                   LOWER_BOUNDS, UPPER_BOUNDS)
    fits = {}
    runs = (("annealed on video and plate", comp, controls, model.factors),
            ("annealed on video only", video, controls, model.factors),
            (f"annealed from the truth moved {move:.0%}", comp, near, factors))
    for name, fitted_on, start_controls, start_factors in runs:
        t = time.time()
        fit = _theta(anneal_fit(fitted_on, sim, start_controls, start_factors, evaluations,
                                True, 0))
        fits[name] = {**split(fit), "objective_video_and_plate": objective(fit),
                      "seconds": time.time() - t,
                      "line_to_truth_polished": [
                          {"s": float(s), **split(fit + s * (polished - fit))}
                          for s in np.linspace(0.0, 1.0, points)]}
    out["match"] = split(np.concatenate([controls, model.factors, np.zeros(N_INPUTS)]))
    out["fits"] = fits
    return out


def _cells(v: dict) -> str:
    return " / ".join("-" if v[k] is None else f"{v[k]:.2f}" for k in ("all", "video", "plate"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.fit_landscape", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case_folder", type=Path,
                    help="a no-effect case's folder of a gap-validate --rematch run "
                         "(recording/, match_<trial>/)")
    ap.add_argument("--trial", default="main", help="which trial (main, fast, slow)")
    ap.add_argument("--evaluations", type=int, default=40000,
                    help="each anneal's budget (the end-to-end validation's: 40,000)")
    ap.add_argument("--out", type=Path, default=Path("results/bench/fit_landscape"),
                    help="folder for fit_landscape_<trial>_<evaluations>.json")
    ap.add_argument("--move", type=float, default=0.05,
                    help="how far from the truth the third anneal starts (share of each "
                         "activation's range)")
    args = ap.parse_args(argv)
    result = landscape(args.case_folder, args.trial, args.evaluations, args.move)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"fit_landscape_{args.trial}_{args.evaluations}.json"
    path.write_text(json.dumps(result, indent=1, allow_nan=False))
    print(f"{args.case_folder} {args.trial}: misfit rms [noise floors] all / video / plate")
    for key in ("match", "truth_at_processed_inputs", "truth_polished"):
        print(f"  {key:38s} {_cells(result[key])}")
    for name, fit in result["fits"].items():
        print(f"  {name:38s} {_cells(fit)}  ({fit['seconds']:.0f} s)")
        line = fit["line_to_truth_polished"]
        print("    line to the polished truth: " + "  ".join(_cells(p) for p in line))
        print("    its plate, landing / after, and contact [ms]: " + "  ".join(
            "-" if p["contact_time_s"] is None else
            f"{p['plate_landing']:.1f} / {p['plate_after_landing']:.1f} "
            f"{1000 * p['contact_time_s']:.1f}" for p in line))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
