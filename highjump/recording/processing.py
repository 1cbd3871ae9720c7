"""Digitised landmarks -> what the model is compared with (see docs/processing.md).

``process(recording, athlete)`` smooths each landmark coordinate with a quintic smoothing
spline (highjump.recording.smoothing) and derives, at the frame times and at any time in the
recorded span (the geometry is in highjump.recording.body_kinematics):

* segment angles ``phi`` (docs/conventions.md directions) and their rates, from the smoothed
  landmark positions and the splines' first derivatives,
  ``d/dt atan2(dy, dx) = (dx dy' - dy dx') / (dx^2 + dy^2)``, so noisy angles are never
  differentiated;
* the Figure 1 joint angles and trunk orientation, with rates;
* segment and whole-body mass centres and velocities, treating every segment as rigid (the
  model's wobbling masses move relative to their segments; video cannot see that);
* whole-body angular momentum about the mass centre, reported as ``-H_z``;
* contact time, peak height, touchdown conditions (Table 1 keys), takeoff values and the
  elbow / free-knee ``PrescribedMotion`` the simulator is driven with.

The recording is duck-typed: any object with the fields of
``highjump.recording.trial.Recording`` (name, landmark_names, time_s, xy_m (n, L, 2) with NaN
= missing, rate_hz, touchdown_frame, takeoff_frame, synthetic, digitising_noise_sigma_m,
description, metadata).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import PPoly

from highjump.body.landmarks import SEGMENT_DIRECTIONS
from highjump.physics.prescribed import N_COEFFS, PrescribedMotion
from highjump.recording.body_kinematics import (
    JOINT_BRANCH_LOW_RAD,
    JOINT_DEFINITIONS,
    JOINTS,
    REQUIRED_LANDMARKS,
    SEGMENTS,
    TWO_PI,
    _rot90,
    body_kinematics,
    joint_angles_from_segments,
    unwrap_near,
)
from highjump.recording.smoothing import (
    DEFAULT_GCV_SIGMA_GRID_M,
    GcvResult,
    SmoothedSeries,
    fit_quintic,
    gcv_sigma,
    gcv_sigma_per_series,
)
from highjump.runtime.model import GRAVITY_M_S2

PRESCRIBED_JOINTS = ("elbow", "free_knee")
TOUCHDOWN_JOINTS = ("ankle", "knee", "hip", "shoulder", "elbow", "free_hip", "free_knee",
                    "trunk")
DEFAULT_MAX_GAP_FRAMES = 5


# --------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Kinematics:
    """Processed kinematics at instants ``time_s`` (radians and SI inside)."""

    time_s: np.ndarray
    segment_angle_rad: dict  # SEGMENTS, unwrapped
    segment_rate_rad_s: dict
    joint_angle_rad: dict  # JOINTS (ankle ... free_knee, trunk)
    joint_rate_rad_s: dict
    com_m: np.ndarray  # (m, 2) or (2,)
    com_velocity_m_s: np.ndarray
    angular_momentum_kg_m2_s: np.ndarray  # -H_z, forward somersault positive

    def to_degrees(self) -> dict:
        """Named columns for people: angles in deg (``_deg``), rates in deg/s (``_deg_s``)."""
        cols: dict = {"time_s": self.time_s}
        for j in JOINTS:
            cols[f"{j}_deg"] = np.degrees(self.joint_angle_rad[j])
            cols[f"{j}_deg_s"] = np.degrees(self.joint_rate_rad_s[j])
        for s in SEGMENTS:
            cols[f"phi_{s}_deg"] = np.degrees(self.segment_angle_rad[s])
            cols[f"phi_{s}_deg_s"] = np.degrees(self.segment_rate_rad_s[s])
        com, vel = self.com_m, self.com_velocity_m_s
        cols.update(com_x_m=com[..., 0], com_y_m=com[..., 1], com_vx_m_s=vel[..., 0],
                    com_vy_m_s=vel[..., 1],
                    angular_momentum_kg_m2_s=self.angular_momentum_kg_m2_s)
        return cols


@dataclass(frozen=True)
class SmoothingInfo:
    """How the landmark coordinates were smoothed."""

    method: str  # "known_sigma", "gcv_pooled" or "gcv_per_coordinate"
    sigma_m: float  # digitising noise per coordinate used (known or GCV's estimate)
    knots: str  # "data" (fixed, every interior frame) or "adaptive" (FITPACK's choice)
    s: dict  # (landmark, "x"|"y") -> FITPACK smoothing condition used
    n: dict  # (landmark, "x"|"y") -> samples fitted
    gcv: GcvResult | None = None


@dataclass(frozen=True, eq=False)
class ProcessedTrial:
    """A processed recording: kinematics on the frame times and callable at any time."""

    name: str
    synthetic: bool
    time_s: np.ndarray
    touchdown_frame: int
    takeoff_frame: int
    frames: Kinematics
    contact_time_s: float
    peak_height_m: float
    smoothing: SmoothingInfo
    athlete: object = field(repr=False)
    splines: dict = field(repr=False)  # (landmark, axis) -> SmoothedSeries
    raw_xy_m: dict = field(repr=False)  # landmark -> (n, 2) digitised (NaN = missing)
    _phi_reference: dict = field(repr=False)
    _joint_offsets: dict = field(repr=False)

    # ----- evaluation -------------------------------------------------------------------

    @property
    def touchdown_time_s(self) -> float:
        return float(self.time_s[self.touchdown_frame])

    @property
    def takeoff_time_s(self) -> float:
        return float(self.time_s[self.takeoff_frame])

    def landmark_position(self, name: str, t, nu: int = 0) -> np.ndarray:
        """Smoothed landmark position (nu = 0), velocity (1) or acceleration (2), (m, 2)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.stack([self.splines[(name, "x")](t, nu), self.splines[(name, "y")](t, nu)],
                        axis=-1)

    def at(self, t) -> Kinematics:
        """Kinematics at time(s) t (s, recording clock); scalar t gives scalar entries."""
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        pos = {n: self.landmark_position(n, tt) for n in REQUIRED_LANDMARKS}
        vel = {n: self.landmark_position(n, tt, 1) for n in REQUIRED_LANDMARKS}
        kin = kinematics_near(self.athlete, tt, pos, vel, self.time_s, self._phi_reference,
                              self._joint_offsets)
        return _first(kin) if scalar else kin

    def to_degrees(self) -> dict:
        """Frame-by-frame columns (``_deg``, ``_deg_s``, SI for the rest)."""
        return self.frames.to_degrees()

    # ----- summaries --------------------------------------------------------------------

    def touchdown_conditions(self) -> dict:
        """Touchdown conditions in wilson_table1.toml's ``[touchdown]`` keys and units."""
        k = self.at(self.touchdown_time_s)
        out = {"com_vx_m_s": float(k.com_velocity_m_s[0]),
               "com_vy_m_s": float(k.com_velocity_m_s[1])}
        for j in TOUCHDOWN_JOINTS:
            out[f"{j}_deg"] = math.degrees(k.joint_angle_rad[j])
            out[f"{j}_deg_s"] = math.degrees(k.joint_rate_rad_s[j])
        return out

    def write_touchdown_toml(self, path, source: str | None = None) -> Path:
        """Write a touchdown file (``[touchdown]`` table) that highjump.runtime.touchdown reads."""
        path = Path(path)
        if source is None:
            source = (f"recording '{self.name}'{' (SYNTHETIC)' if self.synthetic else ''}, "
                      f"frame {self.touchdown_frame} at t = {self.touchdown_time_s:.4f} s, "
                      f"processed by highjump.recording.processing "
                      f"({self.smoothing.method}, sigma = {1e3 * self.smoothing.sigma_m:.3g}"
                      f" mm)")
        lines = [
            "# Touchdown conditions from a processed recording (highjump.recording.processing).",
            "# Angles follow docs/conventions.md (the project's Figure 1).",
            "[touchdown]",
            f"source = {json.dumps(source)}",
        ]
        lines += [f"{key} = {round(value, 6)!r}"
                  for key, value in self.touchdown_conditions().items()]
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return path

    def takeoff_values(self) -> dict:
        """Values at the takeoff frame (SI, angles in deg with ``_deg`` keys)."""
        k = self.at(self.takeoff_time_s)
        out = {"time_s": self.takeoff_time_s, "contact_time_s": self.contact_time_s,
               "peak_height_m": self.peak_height_m,
               "com_x_m": float(k.com_m[0]), "com_y_m": float(k.com_m[1]),
               "com_vx_m_s": float(k.com_velocity_m_s[0]),
               "com_vy_m_s": float(k.com_velocity_m_s[1]),
               "angular_momentum_kg_m2_s": float(k.angular_momentum_kg_m2_s)}
        for j in TOUCHDOWN_JOINTS:
            out[f"{j}_deg"] = math.degrees(k.joint_angle_rad[j])
            out[f"{j}_deg_s"] = math.degrees(k.joint_rate_rad_s[j])
        return out

    # ----- joint-angle series for the angle-driven joints -------------------------------

    def raw_joint_angle(self, joint: str) -> tuple[np.ndarray, np.ndarray]:
        """Joint angle (rad) per frame from the digitised (unsmoothed) landmarks and its
        propagated noise (rad, first order, from the landmark sigma and the smoothed
        geometry). Frames with a missing landmark are NaN."""
        const, terms = JOINT_DEFINITIONS[joint]
        smooth = self.frames.joint_angle_rad[joint]
        sigma = self.smoothing.sigma_m
        value = np.full(len(self.time_s), const)
        grad: dict = {}
        for seg, c in terms.items():
            a, b = SEGMENT_DIRECTIONS[seg]
            d = self.raw_xy_m[b] - self.raw_xy_m[a]
            value = value + c * np.arctan2(d[:, 1], d[:, 0])
            ds = self.landmark_position(b, self.time_s) - self.landmark_position(a, self.time_s)
            g = c * _rot90(ds) / np.sum(ds * ds, axis=-1, keepdims=True)  # d phi / d b
            grad[b] = grad.get(b, 0.0) + g
            grad[a] = grad.get(a, 0.0) - g
        value = unwrap_near(value, smooth)
        noise = sigma * np.sqrt(sum(np.sum(g * g, axis=-1) for g in grad.values()))
        return value, noise

    def joint_angle_spline(self, joint: str) -> SmoothedSeries:
        """Quintic smoothing spline of the digitised joint angle (weights 1 / propagated
        noise, s = number of frames; interpolating when the noise is zero)."""
        value, noise = self.raw_joint_angle(joint)
        ok = np.isfinite(value)
        if self.smoothing.sigma_m > 0:
            return fit_quintic(self.time_s[ok], value[ok], s=float(ok.sum()),
                               weights=1.0 / noise[ok], knots=self.smoothing.knots)
        return fit_quintic(self.time_s[ok], value[ok], s=0.0, knots=self.smoothing.knots)

    def prescribed_motion(self, joints: tuple[str, ...] = PRESCRIBED_JOINTS,
                          extend_s: float = 0.5) -> PrescribedMotion:
        """The elbow and free-knee histories for the simulator, t = 0 at the touchdown frame.

        Quintic pieces of each joint angle's smoothing spline; after the last frame the angle
        continues at its final rate (continuous angle and rate) for the rest of any
        simulated contact, instead of extrapolating the last quintic.
        """
        pieces = []
        t0 = self.touchdown_time_s
        for joint in joints:
            pp = self.joint_angle_spline(joint).ppoly()
            x = pp.x - t0
            end = x[-1]
            angle, rate = float(pp(pp.x[-1])), float(pp(pp.x[-1], 1))
            c = np.zeros((N_COEFFS, pp.c.shape[1] + 1))
            c[N_COEFFS - pp.c.shape[0]:, :-1] = pp.c
            c[-1, -1], c[-2, -1] = angle, rate
            pieces.append(PPoly(c, np.append(x, end + extend_s)))
        sm = self.smoothing
        source = (f"recording '{self.name}'{' (SYNTHETIC)' if self.synthetic else ''}: quintic "
                  f"smoothing splines of the {' and '.join(joints)} angles (landmark sigma "
                  f"{1e3 * sm.sigma_m:.3g} mm, {sm.method}), t = 0 at touchdown frame "
                  f"{self.touchdown_frame}; constant rate after the last frame")
        return PrescribedMotion(pieces, tuple(joints), source=source)


def frame_kinematics(athlete, t, pos: dict, vel: dict) -> tuple[Kinematics, dict]:
    """Kinematics at the frames `t` from smoothed landmark positions and velocities, each
    segment angle unwrapped along the frames (first frame in (-pi, pi]), and each joint
    angle's branch offset (its mean over the frames in [low, low + 2 pi))."""
    body = body_kinematics(athlete, pos, vel)
    phi = {s: np.unwrap(body.segment_angle_raw_rad[s]) for s in SEGMENTS}
    angles, rates = joint_angles_from_segments(phi, body.segment_rate_rad_s)
    offsets = {}
    for j in JOINTS:
        low = JOINT_BRANCH_LOW_RAD[j]
        offsets[j] = -TWO_PI * math.floor((float(np.mean(angles[j])) - low) / TWO_PI)
        angles[j] = angles[j] + offsets[j]
    return Kinematics(t, phi, dict(body.segment_rate_rad_s), angles, rates, body.com_m,
                      body.com_velocity_m_s, -body.h_z_kg_m2_s), offsets


def kinematics_near(athlete, tt, pos: dict, vel: dict, frame_times, phi_reference: dict,
                    offsets: dict) -> Kinematics:
    """Kinematics at times tt, each segment angle on the branch nearest the frames' unwrapped
    angles there and each joint angle on the frames' branch (frame_kinematics)."""
    body = body_kinematics(athlete, pos, vel)
    phi = {s: unwrap_near(body.segment_angle_raw_rad[s],
                          np.interp(tt, frame_times, phi_reference[s]))
           for s in SEGMENTS}
    angles, rates = joint_angles_from_segments(phi, body.segment_rate_rad_s, offsets)
    return Kinematics(tt, phi, dict(body.segment_rate_rad_s), angles, rates, body.com_m,
                      body.com_velocity_m_s, -body.h_z_kg_m2_s)


def _first(kin: Kinematics) -> Kinematics:
    return Kinematics(
        float(kin.time_s[0]),
        {k: float(v[0]) for k, v in kin.segment_angle_rad.items()},
        {k: float(v[0]) for k, v in kin.segment_rate_rad_s.items()},
        {k: float(v[0]) for k, v in kin.joint_angle_rad.items()},
        {k: float(v[0]) for k, v in kin.joint_rate_rad_s.items()},
        kin.com_m[0], kin.com_velocity_m_s[0], float(kin.angular_momentum_kg_m2_s[0]))


# --------------------------------------------------------------------------------------
# processing
# --------------------------------------------------------------------------------------


def _longest_gap(valid: np.ndarray) -> int:
    longest = run = 0
    for ok in valid:
        run = 0 if ok else run + 1
        longest = max(longest, run)
    return longest


def process(recording, athlete, sigma_m="recording", gcv: str = "pooled", knots: str = "data",
            gcv_grid_sigma_m=DEFAULT_GCV_SIGMA_GRID_M,
            max_gap_frames: int | None = None, smoother=None) -> ProcessedTrial:
    """Smooth a recording's landmarks and derive the kinematics the model is compared with.

    sigma_m: digitising noise per coordinate (m); "recording" (default) takes the recording's
    ``digitising_noise_sigma_m``; None (or a recording without one) chooses it by GCV
    (``gcv="pooled"``: one sigma for all coordinates; ``"per_coordinate"``: one each).
    knots: "data" (default; fixed knots at the interior frames, the fit a linear smoother) or
    "adaptive" (FITPACK places fewer knots; GCV is unreliable then, see docs/processing.md).
    Missing samples (NaN) are dropped before fitting; a gap longer than ``max_gap_frames``
    (default: the recording's own ``max_gap_frames`` if it has one, else 5), including at
    either end, raises ValueError.
    smoother: a recording.fixed_sites.FixedSitesSmoother on the recording's frame times, used
    (with a known sigma and data knots) for every complete series instead of FITPACK: the same
    criterion solved exactly, 30x faster, for the thousands of simulated recordings a
    diagnosis processes.
    """
    if max_gap_frames is None:
        max_gap_frames = int(getattr(recording, "max_gap_frames", DEFAULT_MAX_GAP_FRAMES))
    names = tuple(recording.landmark_names)
    missing = [n for n in REQUIRED_LANDMARKS if n not in names]
    if missing:
        raise ValueError(f"recording '{recording.name}' lacks landmarks: {', '.join(missing)}")
    t = np.asarray(recording.time_s, dtype=float)
    xy = np.asarray(recording.xy_m, dtype=float)
    if xy.shape != (len(t), len(names), 2):
        raise ValueError(f"xy_m has shape {xy.shape}, expected {(len(t), len(names), 2)}")
    if np.any(np.diff(t) <= 0):
        raise ValueError("time_s must increase")
    td, to = int(recording.touchdown_frame), int(recording.takeoff_frame)
    if not 0 <= td < to < len(t):
        raise ValueError(f"need 0 <= touchdown_frame < takeoff_frame < {len(t)}, "
                         f"got {td}, {to}")
    raw = {n: xy[:, names.index(n), :] for n in REQUIRED_LANDMARKS}
    series = {}
    for n in REQUIRED_LANDMARKS:
        for axis, i in (("x", 0), ("y", 1)):
            y = raw[n][:, i]
            gap = _longest_gap(np.isfinite(y))
            if gap > max_gap_frames:
                raise ValueError(f"landmark '{n}' {axis}: gap of {gap} frames exceeds "
                                 f"max_gap_frames = {max_gap_frames}")
            series[(n, axis)] = (t, y)

    if isinstance(sigma_m, str):
        if sigma_m != "recording":
            raise ValueError(f"sigma_m: expected a number, None or 'recording', got {sigma_m!r}")
        sigma_m = getattr(recording, "digitising_noise_sigma_m", None)
    gcv_result = None
    per_sigma = None
    if sigma_m is None:
        if gcv == "pooled":
            gcv_result = gcv_sigma(list(series.values()), gcv_grid_sigma_m, knots)
        elif gcv == "per_coordinate":
            gcv_result = gcv_sigma_per_series(list(series.values()), gcv_grid_sigma_m,
                                              knots)
            per_sigma = dict(zip(series, gcv_result.per_series_sigma_m, strict=True))
        else:
            raise ValueError(f"gcv: expected 'pooled' or 'per_coordinate', got {gcv!r}")
        sigma_m = gcv_result.sigma_m
        method = f"gcv_{gcv}"
    else:
        sigma_m = float(sigma_m)
        if not sigma_m >= 0:
            raise ValueError(f"sigma_m must be >= 0, got {sigma_m}")
        method = "known_sigma"

    splines, s_used, n_used = {}, {}, {}
    for key, (_, yk) in series.items():
        sig = sigma_m if per_sigma is None else per_sigma[key]
        s_used[key] = (n_ok := int(np.isfinite(yk).sum())) * sig**2
        n_used[key] = n_ok
    if smoother is not None and knots == "data" and method == "known_sigma":
        if not np.array_equal(smoother.t, t):
            raise ValueError("smoother: built on other sample times than the recording's")
        fast = [key for key, (_, yk) in series.items() if np.all(np.isfinite(yk))]
        if fast:
            fitted = smoother.series(np.stack([series[k][1] for k in fast], axis=1),
                                     [s_used[k] for k in fast])
            splines.update(zip(fast, fitted, strict=True))
    for key, (tk, yk) in series.items():
        if key not in splines:
            splines[key] = fit_quintic(tk, yk, s=s_used[key], knots=knots)
    smoothing = SmoothingInfo(method, float(sigma_m), knots, s_used, n_used, gcv_result)

    def spl(n, nu):
        return np.stack([splines[(n, "x")](t, nu), splines[(n, "y")](t, nu)], axis=-1)

    frames, offsets = frame_kinematics(athlete, t, {n: spl(n, 0) for n in REQUIRED_LANDMARKS},
                                       {n: spl(n, 1) for n in REQUIRED_LANDMARKS})
    phi = frames.segment_angle_rad
    y_to, vy_to = frames.com_m[to, 1], frames.com_velocity_m_s[to, 1]
    return ProcessedTrial(
        name=str(recording.name), synthetic=bool(getattr(recording, "synthetic", False)),
        time_s=t, touchdown_frame=td, takeoff_frame=to, frames=frames,
        contact_time_s=float(t[to] - t[td]),
        peak_height_m=float(y_to + max(vy_to, 0.0) ** 2 / (2 * GRAVITY_M_S2)),
        smoothing=smoothing, athlete=athlete, splines=splines, raw_xy_m=raw,
        _phi_reference=phi, _joint_offsets=offsets,
    )
