"""`process(recording, athlete, smoother=...).at(times)` for the complete recordings a diagnosis
makes by the thousand, without building a ProcessedTrial.

On fixed sites with a known sigma every landmark coordinate's fit is `FixedSitesSmoother`'s,
and its values and rates at the frames and at the compared times are fixed matrices times the
spline coefficients, so one recording costs two small matrix products and the geometry,
where `process` builds 40 splines and evaluates each by de Boor's algorithm (equal to rounding:
tests/test_fast_processing.py). Anything else (a missing sample, GCV, adaptive knots) goes
through `process`.
"""

from __future__ import annotations

import numpy as np

from highjump.recording.body_kinematics import REQUIRED_LANDMARKS
from highjump.recording.processing import Kinematics, frame_kinematics, kinematics_near


class FixedSitesProcessing:
    """Kinematics at `times` of recordings sampled at `smoother.t` with landmark columns
    `landmark_names`, processed with a known digitising sigma."""

    def __init__(self, smoother, athlete, landmark_names, times):
        names = tuple(landmark_names)
        missing = [n for n in REQUIRED_LANDMARKS if n not in names]
        if missing:
            raise ValueError(f"landmark columns lack {', '.join(missing)}")
        self.smoother, self.athlete = smoother, athlete
        self.times = np.asarray(times, dtype=float)
        self._columns = [names.index(n) for n in REQUIRED_LANDMARKS]
        frames = smoother.t
        self._frames = (smoother.design(frames, 0), smoother.design(frames, 1))
        self._at = (smoother.design(self.times, 0), smoother.design(self.times, 1))

    def kinematics(self, xy: np.ndarray, sigma_m: float) -> Kinematics:
        """xy: (frames, landmarks, 2) positions (m), all finite."""
        # process's column order: each required landmark's x then y
        y = xy[:, self._columns, :].reshape(len(self.smoother.t), -1)
        s = np.full(y.shape[1], len(self.smoother.t) * float(sigma_m) ** 2)
        c = self.smoother.coefficients(y, s)

        def landmarks(design):
            v = (design @ c).reshape(design.shape[0], -1, 2)
            return {n: v[:, i, :] for i, n in enumerate(REQUIRED_LANDMARKS)}

        frames, offsets = frame_kinematics(self.athlete, self.smoother.t,
                                           landmarks(self._frames[0]),
                                           landmarks(self._frames[1]))
        return kinematics_near(self.athlete, self.times, landmarks(self._at[0]),
                               landmarks(self._at[1]), self.smoother.t,
                               frames.segment_angle_rad, offsets)
