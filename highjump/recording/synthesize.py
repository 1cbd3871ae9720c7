"""`make recording`: the SYNTHETIC recorded performances, from the reference model.

The reference model is this project's model with effects the paper's model lacks (passive
joint limits, activation dynamics) and a track whose foot-ground stiffnesses differ from the
athlete file's laboratory estimates, all read from data/recordings/provenance.toml, which no
matching or diagnosis code reads. For each trial its activations are tuned (CMA-ES, fixed
seed) so that the jump reaches the trial's targets; the landmarks are then sampled at the
video rate, a few frames are added either side of contact, and digitising noise is added.
Every file written says it is synthetic.
"""

from __future__ import annotations

import argparse
import math
import tomllib
from pathlib import Path

import numpy as np

from highjump.body.landmarks import LANDMARK_NAMES, landmark_positions
from highjump.effects import EffectSet
from highjump.generated import full as eom
from highjump.optimise import cmaes
from highjump.physics.activation import (
    LOWER_BOUNDS,
    STARTING_GUESS_PATH,
    UPPER_BOUNDS,
    load_activations,
    save_activations,
)
from highjump.recording.trial import Recording
from highjump.runtime.dynamics import NQ
from highjump.runtime.scenario import Scenario

DATA = Path(__file__).resolve().parent.parent / "data" / "recordings"
PROVENANCE = DATA / "provenance.toml"


def reference_simulator(provenance: dict, touchdown_path: Path):
    """The higher-fidelity reference model for one trial's touchdown conditions."""
    track = {k: v for k, v in provenance["track"].items() if k != "source"}
    return Scenario(touchdown=touchdown_path, step_s=provenance["recording"]["step_s"],
                    effects=EffectSet.from_dict(provenance["effects"],
                                                f"{PROVENANCE} [effects]"),
                    contact_factors=track).simulator()


def tuning_score(result, trial: dict) -> float:
    """Negative weighted miss of the trial's targets (0 = all met)."""
    if not result.ok:  # below any takeoff's score: a poor jump is still better than none
        return -1e12
    miss_h = (result.peak_height_m - trial["target_peak_height_m"]) / 0.01  # per cm
    target_am = trial["target_angular_momentum_kg_m2_s"]
    miss_am = (result.angular_momentum_kg_m2_s - target_am) / (0.02 * abs(target_am))
    miss_t = (result.contact_time_s - trial["target_contact_time_s"]) / 0.005
    # the reference athlete does not hyperextend: keep the knee below 180 deg at takeoff
    knee = max(0.0, result.knee_takeoff_deg - 178.0)
    return -(miss_h**2 + miss_am**2 + miss_t**2 + knee**2)


def tune_activations(sim, trial: dict, start: np.ndarray, evaluations: int) -> np.ndarray:
    def objective(x):
        return tuning_score(sim.run(x, keep_histories=False), trial)

    res = cmaes(objective, start, LOWER_BOUNDS, UPPER_BOUNDS, sigma0=0.15,
                seed=int(trial["tuning_seed"]), maxevl=evaluations, progress=True)
    # CMA-ES samples around its start without evaluating it: keep the start if it was better
    return res.x if res.f >= objective(start) else start


def flight_after_takeoff(sim, result, controls, duration_s: float):
    """Integrate the model on in flight from its takeoff state (states every step)."""
    from highjump.runtime.integrator import rk4_steps

    y = result.histories["state"][-1].copy()
    t0 = result.histories["time_s"][-1]
    n = int(round(duration_s / sim.step_s))
    states = np.zeros((n + 1, len(y)))
    aux = np.zeros(sim.hist_aux.shape[1])
    rk4_steps(t0, y, sim.step_s, sim.model.packed(), controls, sim.work.arrays(),
              sim.stages.arrays(), aux, states)
    return t0 + np.arange(n + 1) * sim.step_s, states


def _ballistic_before_touchdown(sim, y0, tau):
    """Flight before touchdown: joint coordinates (prescribed ones included) at their
    touchdown rates, the body placed so that its mass centre is on the free-fall parabola
    through the touchdown state."""
    g = sim.model.gravity
    q = y0[:NQ] + y0[NQ:2 * NQ] * tau
    u = y0[NQ:2 * NQ].copy()
    r = sim.model.prescribed.at(0.0)  # prescribed joints too: angle, rate, acceleration
    r[0::3] += r[1::3] * tau
    r[2::3] = 0.0
    now, start = np.zeros(len(eom.BODY_OUTPUTS)), np.zeros(len(eom.BODY_OUTPUTS))
    eom.body_outputs(y0[:NQ], u, sim.model.prescribed.at(0.0), sim.model.p, start)
    eom.body_outputs(q, u, r, sim.model.p, now)
    q[0] += start[0] + start[2] * tau - now[0]
    q[1] += start[1] + start[3] * tau - 0.5 * g * tau**2 - now[1]
    return q, u, r


def sample_landmarks(sim, result, controls, rate_hz: float, before: int, after: int):
    """Landmarks at video frames from `before` frames ahead of touchdown to `after` frames
    past the first frame after toe-off: contact from the simulation, the flight after it by
    integrating on, the flight before it on the free-fall parabola (see above)."""
    dt_frame = 1.0 / rate_hz
    takeoff_frame_from_td = int(math.ceil(result.contact_time_s / dt_frame - 1e-9))
    frames = np.arange(-before, takeoff_frame_from_td + after + 1)
    times = frames * dt_frame
    t_fly, fly = flight_after_takeoff(sim, result, controls,
                                      times[-1] - result.contact_time_s + sim.step_s)
    t_all = np.concatenate([result.histories["time_s"], t_fly[1:]])
    s_all = np.concatenate([result.histories["state"], fly[1:]])
    y0 = result.histories["state"][0]
    xy = np.zeros((len(frames), len(LANDMARK_NAMES), 2))
    for k, t in enumerate(times):
        if t < 0.0:
            q, u, r = _ballistic_before_touchdown(sim, y0, t)
        else:
            i = int(round(t / sim.step_s))
            assert abs(t_all[i] - t) < 1e-9, "video frames must fall on integration steps"
            q, u, r = s_all[i, :NQ], s_all[i, NQ:2 * NQ], sim.model.prescribed.at(t)
        xy[k] = landmark_positions(sim.athlete, q, u, r, sim.model.p)
    return times, xy, before, before + takeoff_frame_from_td


def make_trial(name: str, provenance: dict, activations: np.ndarray, rng) -> Recording:
    trial = provenance["trials"][name]
    sim = reference_simulator(provenance, (DATA / trial["touchdown"]).resolve())
    return recording_of(sim, name, provenance["recording"], activations, rng)


def recording_of(sim, name: str, rec: dict, activations: np.ndarray, rng,
                 description: str | None = None) -> Recording:
    """The SYNTHETIC recording of one simulated trial: landmarks at the video rate with
    digitising noise (`rec`: the [recording] table of provenance.toml); the description
    defaults to the shipped recordings' one."""
    result = sim.run(activations)
    if not result.ok:
        raise RuntimeError(f"reference simulation of trial {name} failed: {result.status}")
    times, xy, td, to = sample_landmarks(sim, result, activations, rec["rate_hz"],
                                         rec["frames_before_touchdown"],
                                         rec["frames_after_takeoff"])
    sigma = rec["digitising_noise_sigma_m"]
    noisy = xy + rng.normal(0.0, sigma, xy.shape)
    description = f"{description or rec['description']}; trial '{name}'"
    return Recording(
        name=name, landmark_names=LANDMARK_NAMES, time_s=times - times[0], xy_m=noisy,
        rate_hz=rec["rate_hz"], touchdown_frame=td, takeoff_frame=to, synthetic=True,
        digitising_noise_sigma_m=sigma, description=description,
        metadata={"generator": "highjump.recording.synthesize"},
    )


def force_plate_of(sim, recording: Recording, activations: np.ndarray, plate: dict, rng,
                   description: str | None = None):
    """The SYNTHETIC force plate of a synthetic recording (`plate`: the [force_plate] table of
    provenance.toml): the same simulation's ground force from the first to the last frame."""
    from highjump.recording.force_plate import plate_of_simulation

    result = sim.run(activations)
    if not result.ok:
        raise RuntimeError(f"reference simulation of trial {recording.name} failed: "
                           f"{result.status}")
    return plate_of_simulation(
        result, plate["rate_hz"], float(recording.time_s[-1]),
        float(recording.time_s[recording.touchdown_frame]), plate["noise_sigma_n"], rng,
        name=recording.name,
        description=(description or "SYNTHETIC force plate of the synthetic elite male "
                     "(highjump reference model)") + f"; trial '{recording.name}'")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m highjump.recording.synthesize",
        description="Regenerate the SYNTHETIC recordings (CSV and C3D) from the reference "
        "model, with a fixed seed.")
    parser.add_argument("--out", type=Path, default=DATA, help="output folder")
    parser.add_argument("--retune", action="store_true",
                        help="re-tune each trial's reference activations (CMA-ES)")
    parser.add_argument("--evaluations", type=int, default=4000,
                        help="CMA-ES evaluations per trial when tuning")
    args = parser.parse_args(argv)
    from highjump.recording.c3d_write import write_c3d
    from highjump.recording.csv_format import write_csv
    from highjump.recording.force_plate import write_force_plate

    provenance = tomllib.loads(PROVENANCE.read_text())
    rng = np.random.default_rng(provenance["recording"]["seed"])
    plate_rng = np.random.default_rng(provenance["force_plate"]["seed"])
    start = load_activations(STARTING_GUESS_PATH)
    for name, trial in provenance["trials"].items():
        act_path = DATA / f"reference_activations_{name}.toml"
        if args.retune or not act_path.exists():
            sim = reference_simulator(provenance, (DATA / trial["touchdown"]).resolve())
            x = sim.feasible_controls(tune_activations(sim, trial, start, args.evaluations))
            save_activations(act_path, x, note=f"reference activations of synthetic trial "
                             f"'{name}' (withheld truth)",
                             source="highjump.recording.synthesize: CMA-ES tuned to the "
                             "trial's targets in provenance.toml")
            start = x
        recording = make_trial(name, provenance, load_activations(act_path), rng)
        args.out.mkdir(parents=True, exist_ok=True)
        write_csv(recording, args.out / f"trial_{name}.csv")
        write_c3d(recording, args.out / f"trial_{name}.c3d")
        sim = reference_simulator(provenance, (DATA / trial["touchdown"]).resolve())
        plate = force_plate_of(sim, recording, load_activations(act_path),
                               provenance["force_plate"], plate_rng)
        write_force_plate(plate, args.out / f"trial_{name}_force.csv")
        print(f"trial {name}: {len(recording.time_s)} frames, touchdown frame "
              f"{recording.touchdown_frame}, takeoff frame {recording.takeoff_frame}")


if __name__ == "__main__":
    main()
