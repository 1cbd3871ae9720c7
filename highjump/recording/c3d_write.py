"""Writing a Recording as a C3D file (py-c3d); the layout is described in c3d_format."""

from __future__ import annotations

import json
import math
import struct
import warnings
from pathlib import Path

import c3d
import numpy as np

from highjump.recording.c3d_format import FOOT_OFF, FOOT_STRIKE, FORMAT_VERSION
from highjump.recording.csv_format import SYNTHETIC_BANNER
from highjump.recording.marker_map import WRITE_FORWARD_AXIS, WRITE_UP_AXIS
from highjump.recording.trial import Recording, RecordingError

_MAX_PARAM_BYTES = 32000  # a parameter's size is stored in an int16
_MAX_INT16 = 32767


def _set(group, name: str, desc: str, bpe: int, data: bytes, dims) -> None:
    if name in group:
        group.remove_param(name)
    group.add_param(name, desc=desc, bytes_per_element=bpe, bytes=data, dimensions=list(dims))


def _set_int16(group, name, desc, value: int) -> None:
    _set(group, name, desc, 2, struct.pack("<h", value), [])


def _set_float32(group, name, desc, value: float) -> None:
    _set(group, name, desc, 4, struct.pack("<f", value), [])


def _set_strings(group, name, desc, values) -> None:
    enc = [v.encode("utf-8") for v in values]
    width = max([1] + [len(b) for b in enc])
    if width > 255 or len(enc) > 255:
        raise RecordingError(f"C3D {name}: {len(enc)} strings of up to {width} bytes; at most "
                             "255 of 255")
    _set(group, name, desc, -1, b"".join(b.ljust(width, b" ") for b in enc), [width, len(enc)])


def _set_text(group, name, desc, text: str) -> None:
    """A text of any length: one string up to 255 bytes, else rows of 255 bytes."""
    data = text.encode("utf-8") or b" "
    if len(data) <= 255:
        _set(group, name, desc, -1, data, [len(data)])
        return
    rows = -(-len(data) // 255)
    if rows * 255 > _MAX_PARAM_BYTES:
        raise RecordingError(f"C3D {name}: {len(data)} bytes of text, more than a C3D parameter "
                             f"holds ({_MAX_PARAM_BYTES})")
    _set(group, name, desc, -1, data.ljust(rows * 255, b" "), [255, rows])


def write_c3d(recording: Recording, path) -> Path:
    """Write a recording as a float C3D file (see the module doc for its layout)."""
    rec = recording
    path = Path(path)
    n, n_lm = rec.n_frames, len(rec.landmark_names)
    if n > _MAX_INT16:
        raise RecordingError(f"{path}: {n} frames; the C3D writer stores at most {_MAX_INT16}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "No analog data found" and friends
        writer = c3d.Writer(point_rate=rec.rate_hz, analog_rate=0.0, point_scale=-1.0,
                            point_units="mm")
        valid = np.isfinite(rec.xy_m).all(axis=2)  # (n, L)
        mm = np.where(valid[..., None], rec.xy_m, 0.0) * 1000.0
        no_analog = np.zeros((0, 0), np.float32)
        for k in range(n):
            pts = np.zeros((n_lm, 5), np.float32)
            pts[:, 0] = mm[k, :, 0]  # lab X = x (forward)
            pts[:, 2] = mm[k, :, 1]  # lab Z = y (up); lab Y (lateral) = 0
            pts[~valid[k], 3] = -1.0  # residual -1: invalid point
            writer.add_frames((pts, no_analog))

        point = writer.point_group
        writer.set_point_labels(list(rec.landmark_names))
        kind = "synthetic " if rec.synthetic else ""
        _set_strings(point, "DESCRIPTIONS", "Point descriptions",
                     [f"{kind}highjump landmark {nm}" for nm in rec.landmark_names])
        _set(point, "UNITS", "Units of the point data", -1, b"mm", [2])
        writer.set_screen_axis(WRITE_FORWARD_AXIS, WRITE_UP_AXIS)

        analog = writer.analog_group
        writer.set_analog_general_scale(1.0)
        _set(analog, "SCALE", "Analog channel scale factors", 4, b"", [0])
        _set(analog, "OFFSET", "Analog channel offsets", 2, b"", [0])
        for name in ("LABELS", "DESCRIPTIONS", "UNITS"):
            _set(analog, name, f"Analog channel {name.lower()}", -1, b"", [0, 0])
        _set(analog, "FORMAT", "Analog data format", -1, b"SIGNED", [6])
        _set_int16(analog, "BITS", "Analog resolution (bits)", 16)

        dt = 1.0 / rec.rate_hz
        event = writer.get_create("EVENT")
        _set_int16(event, "USED", "Number of events", 2)
        _set_strings(event, "LABELS", "Event labels", [FOOT_STRIKE, FOOT_OFF])
        _set_strings(event, "CONTEXTS", "Event contexts", ["General", "General"])
        _set_strings(event, "DESCRIPTIONS", "Event descriptions",
                     ["touchdown of the takeoff foot", "takeoff: the takeoff foot leaves"])
        _set_strings(event, "SUBJECTS", "Event subjects", ["", ""])
        times = []
        for frame in (rec.touchdown_frame, rec.takeoff_frame):
            t = frame * dt  # from frame 1 (index 0) at 0 s
            minutes = math.floor(t / 60.0)
            times += [minutes, t - 60.0 * minutes]
        _set(event, "TIMES", "Event times (minutes, seconds)", 4,
             np.array(times, np.float32).tobytes(), [2, 2])
        _set(event, "ICON_IDS", "Event icons", 2, struct.pack("<2h", 1, 2), [2])
        _set(event, "GENERIC_FLAGS", "Event generic flags", 2, struct.pack("<2h", 0, 0), [2])

        hj = writer.add_group(
            writer.numeric_key_next, "HIGHJUMP",
            "highjump recording: SYNTHETIC (made from the model, not a real athlete)"
            if rec.synthetic else "highjump recording",
        )
        _set_int16(hj, "FORMAT_VERSION", "HIGHJUMP group layout version", FORMAT_VERSION)
        _set_int16(hj, "TOUCHDOWN_FRAME", "Touchdown: 0-based frame index", rec.touchdown_frame)
        _set_int16(hj, "TAKEOFF_FRAME", "Takeoff: 0-based frame index", rec.takeoff_frame)
        _set_int16(hj, "SYNTHETIC", "1 = synthetic (made by highjump), 0 = real",
                   int(rec.synthetic))
        sigma = rec.digitising_noise_sigma_m
        _set_float32(hj, "NOISE_SIGMA_M", "Digitising noise sigma, m (-1 = not stated)",
                     -1.0 if sigma is None else sigma)
        _set_float32(hj, "START_TIME_S", "Time of the first frame, s", float(rec.time_s[0]))
        _set_text(hj, "NAME", "Recording name", rec.name)
        _set_text(hj, "DESCRIPTION", "Recording description", rec.description)
        if rec.synthetic:
            _set_text(hj, "NOTE", "Synthetic flag", SYNTHETIC_BANNER.lstrip("# "))
        exact = {
            "name": rec.name, "description": rec.description, "rate_hz": rec.rate_hz,
            "start_time_s": float(rec.time_s[0]), "digitising_noise_sigma_m": sigma,
            "metadata": rec.metadata,
        }
        _set_text(hj, "EXACT", "Exact values (JSON)", json.dumps(exact, ensure_ascii=True))

        with open(path, "wb") as handle:
            writer.write(handle)
    return path
