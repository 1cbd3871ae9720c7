"""A force plate's channels in the comparison: the ground force over the plate's contact, in
body weights and in units of the plate's noise floor.

Like with like: the simulation's ground force is put on a plate sampling at the recorded
plate's times, its touchdown placed so that its vertical force crosses the contact threshold
when the recorded one does (the plate, not the video, says when the foot landed), low-passed
by the same filter, and read at the same grid over the recorded contact. The floor is the
plate's noise through that filter (noisy copies of the simulated plate), as for the video.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from highjump.recording.force_plate import (
    CONTACT_THRESHOLD_N,
    CUTOFF_HZ,
    ForcePlate,
    contact_window,
    lowpass,
    simulated_force,
)

GRF_CHANNELS = ("grf_x_bw", "grf_y_bw")
WORDS = {"grf_x_bw": "horizontal ground force", "grf_y_bw": "vertical ground force"}


def simulated_crossing_s(result, threshold_n: float = CONTACT_THRESHOLD_N) -> float | None:
    """When the simulation's vertical ground force first exceeds the threshold (s from
    touchdown, interpolated between steps); None if it never does."""
    tau = result.histories["time_s"]
    fy = simulated_force(result, tau)[:, 1]
    window = contact_window(tau, fy, threshold_n)
    return None if window is None else window[0]


@dataclass
class PlateComparison:
    plate: ForcePlate
    t: np.ndarray          # the grid over the recorded plate's contact (plate clock)
    touchdown_s: float     # the recorded plate's threshold crossing
    body_weight_n: float
    cutoff_hz: float
    floor: np.ndarray | None = None  # (2 len(t),) BW
    bias: np.ndarray | None = None   # whitened mean of noisy minus clean

    @classmethod
    def on(cls, plate: ForcePlate, body_weight_n: float, n_points: int = 40,
           cutoff_hz: float = CUTOFF_HZ) -> PlateComparison:
        """The grid over the plate's contact, without a floor (series only)."""
        window = contact_window(plate.time_s, plate.force_n[:, 1])
        if window is None:
            raise ValueError(f"{plate.source}: the vertical force never exceeds "
                             f"{CONTACT_THRESHOLD_N} N: no contact on the plate")
        return cls(plate, np.linspace(window[0], window[1], n_points), window[0],
                   float(body_weight_n), float(cutoff_hz))

    @classmethod
    def build(cls, plate: ForcePlate, result, body_weight_n: float, draws: int, rng,
              n_points: int = 40, cutoff_hz: float = CUTOFF_HZ) -> PlateComparison:
        """With the floor and bias of `draws` noisy copies of the simulated plate."""
        out = cls.on(plate, body_weight_n, n_points, cutoff_hz)
        force = out.aligned_force(result)
        if force is None:
            raise ValueError("the simulation to compare never loads the plate")
        clean = out._at_grid(force)
        sigma = plate.noise_sigma_n
        dev = np.array([out._at_grid(force + rng.normal(0.0, sigma, force.shape)) - clean
                        for _ in range(draws)])
        out.floor = np.sqrt(np.mean(dev ** 2, axis=0))
        out.bias = np.mean(dev, axis=0) / out.floor
        return out

    def aligned_force(self, result) -> np.ndarray | None:
        """The simulation's ground force at the plate's samples (N, unfiltered), its
        threshold crossing on the recorded one's; None if it never loads the plate."""
        crossing = simulated_crossing_s(result)
        if crossing is None:
            return None
        return simulated_force(result, self.plate.time_s - (self.touchdown_s - crossing))

    def series(self, result, rng=None) -> np.ndarray | None:
        """The simulation on this plate, filtered, at the grid (BW): x then y."""
        force = self.aligned_force(result)
        if force is None:
            return None
        if rng is not None:
            force = force + rng.normal(0.0, self.plate.noise_sigma_n, force.shape)
        return self._at_grid(force)

    def _at_grid(self, force: np.ndarray) -> np.ndarray:
        """Low-passed, read at the grid, in body weights: x then y."""
        filtered = lowpass(force, self.plate.rate_hz, self.cutoff_hz)
        times = self.plate.time_s
        return np.concatenate([np.interp(self.t, times, filtered[:, k])
                               for k in range(2)]) / self.body_weight_n

    def vector(self, result, rng=None) -> np.ndarray | None:
        s = self.series(result, rng)
        return None if s is None else s / self.floor

    def recorded_series(self) -> np.ndarray:
        """The recorded plate, filtered, at the grid (BW): x then y."""
        return self._at_grid(self.plate.force_n)

    def recorded_vector(self) -> np.ndarray:
        return self.recorded_series() / self.floor

    def unwhiten(self, v: np.ndarray) -> dict:
        n = len(self.t)
        return {c: v[i * n:(i + 1) * n] * self.floor[i * n:(i + 1) * n]
                for i, c in enumerate(GRF_CHANNELS)}
