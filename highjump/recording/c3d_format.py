"""Recordings in C3D files, read and written with the `c3d` package (py-c3d).

Axes. C3D is 3-D; the project's labs use X forward, Y lateral (to the athlete's left),
Z up, so that (X, Y, Z) is right-handed like the project's (x, y, z). `write_c3d` writes
lab X = x, lab Y = 0, lab Z = y (in mm), with POINT:X_SCREEN = "+X", Y_SCREEN = "+Z".
Reading a lab file, a `MarkerMap` says which signed lab axis is forward (our x) and which is
up (our y); the remaining axis is dropped.

What `write_c3d` writes: an Intel float file (POINT:SCALE = -1), POINT:UNITS "mm",
POINT:LABELS = the landmark names, POINT:RATE, no analog channels (ANALOG:USED 0 and the
other ANALOG parameters set explicitly, so that readers such as ezc3d accept the file), a
missing point (NaN) as residual -1. Touchdown and takeoff are in the standard EVENT group
("Foot Strike" and "Foot Off", context "General", EVENT:TIMES as (minutes, seconds) from
frame 1 at 0 s) and in a HIGHJUMP group: TOUCHDOWN_FRAME, TAKEOFF_FRAME (0-based indices
into the frames), SYNTHETIC (0/1), NOISE_SIGMA_M (-1 = not stated), START_TIME_S, NAME,
DESCRIPTION, NOTE (the synthetic banner) and EXACT: a JSON text with the values float32
cannot hold exactly (rate, start time, noise sigma, name, description, metadata).

Precision. Coordinates are float32 millimetres, so a C3D round trip of our own file returns
every coordinate within float32 rounding: |error| <= 2**-24 * |value| (1.2e-4 mm = 1.2e-7 m
for values under 2 m); everything else returns exactly. The CSV is the exact format.
"""

from __future__ import annotations

import json
import math
import re
import struct
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import c3d
import numpy as np

from highjump.landmarks import LANDMARK_NAMES
from highjump.recording.csv_format import SYNTHETIC_BANNER
from highjump.recording.trial import DEFAULT_MAX_GAP_FRAMES, Recording, RecordingError

FORMAT_VERSION = 1
WRITE_FORWARD_AXIS = "+X"
WRITE_UP_AXIS = "+Z"
FOOT_STRIKE = "Foot Strike"
FOOT_OFF = "Foot Off"
_UNIT_TO_M = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
_AXIS = re.compile(r"^([+-]?)([XYZ])$")
_MAX_PARAM_BYTES = 32000  # a parameter's size is stored in an int16
_MAX_INT16 = 32767


# --- the low-level reader ------------------------------------------------------------------
@dataclass(frozen=True)
class C3DEvent:
    label: str
    context: str
    time_s: float  # from frame 1 at 0 s
    frame: int  # 0-based index into the file's frames (rounded)


@dataclass(frozen=True, eq=False)
class C3DPoints:
    """Every point of a C3D file, in the lab's axes, metres, float64, NaN where invalid."""

    path: str
    labels: tuple[str, ...]
    xyz_m: np.ndarray  # (n_frames, n_points, 3), lab axes
    rate_hz: float
    first_frame: int
    units: str  # POINT:UNITS as in the file (stripped)
    processor: str  # INTEL, DEC or MIPS
    screen_axes: tuple[str, str] | None
    events: tuple[C3DEvent, ...]  # from the EVENT group
    header_events: tuple[tuple[float, str], ...]  # the header's (time from frame 1, label)
    highjump: dict | None = field(default=None, repr=False)  # our HIGHJUMP group, parsed

    @property
    def n_frames(self) -> int:
        return int(self.xyz_m.shape[0])

    def point(self, label: str) -> np.ndarray:
        """(n, 3) coordinates of one label (the first if it appears twice)."""
        return self.xyz_m[:, self.labels.index(label), :]


def _text(param) -> str:
    """A string parameter's bytes as one text, padding stripped."""
    if param is None:
        return ""
    raw = bytes(param.bytes)
    try:
        return raw.decode("utf-8").rstrip(" \x00")
    except UnicodeDecodeError:
        return raw.decode("latin-1").rstrip(" \x00")


def _strings(param) -> list[str]:
    if param is None:
        return []
    arr = np.atleast_1d(param.string_array)
    return [str(s).strip(" \x00") for s in arr.ravel()]


def _int_value(param) -> int:
    if param.bytes_per_element == 4:  # C3D stores 4-byte parameters as floats
        return int(round(float(param.float_value)))
    if param.bytes_per_element == 1:
        return int(param.int8_value)
    return int(param.int16_value)


def _point_labels(reader, used: int, src: str) -> tuple[str, ...]:
    labels = _strings(reader.get("POINT:LABELS"))
    k = 2
    while len(labels) < used and reader.get(f"POINT:LABELS{k}") is not None:
        labels += _strings(reader.get(f"POINT:LABELS{k}"))
        k += 1
    if len(labels) < used:
        raise RecordingError(f"{src}: POINT:LABELS has {len(labels)} labels for POINT:USED = "
                             f"{used} points")
    return tuple(labels[:used])


def _events(reader, rate: float, first_frame: int) -> tuple[C3DEvent, ...]:
    if reader.get("EVENT") is None or reader.get("EVENT:TIMES") is None:
        return ()
    used_p = reader.get("EVENT:USED")
    labels = _strings(reader.get("EVENT:LABELS"))
    contexts = _strings(reader.get("EVENT:CONTEXTS"))
    times = np.asarray(reader.get("EVENT:TIMES").float_array, dtype=np.float64).reshape(-1, 2)
    used = _int_value(used_p) if used_p is not None else len(times)
    used = min(used, len(times), len(labels))
    out = []
    for i in range(used):
        t = float(times[i, 0] * 60.0 + times[i, 1])
        out.append(C3DEvent(
            label=labels[i], context=contexts[i] if i < len(contexts) else "",
            time_s=t, frame=int(round(t * rate)) + 1 - first_frame,
        ))
    return tuple(out)


def _highjump_group(reader, src: str) -> dict | None:
    if reader.get("HIGHJUMP") is None:
        return None
    out = {}
    for key in ("TOUCHDOWN_FRAME", "TAKEOFF_FRAME", "SYNTHETIC"):
        p = reader.get(f"HIGHJUMP:{key}")
        if p is None:
            raise RecordingError(f"{src}: HIGHJUMP group without HIGHJUMP:{key}")
        out[key] = _int_value(p)
    for key in ("NOISE_SIGMA_M", "START_TIME_S"):
        p = reader.get(f"HIGHJUMP:{key}")
        out[key] = None if p is None else float(p.float_value)
    for key in ("NAME", "DESCRIPTION"):
        out[key] = _text(reader.get(f"HIGHJUMP:{key}"))
    exact = reader.get("HIGHJUMP:EXACT")
    if exact is not None:
        try:
            out["EXACT"] = json.loads(_text(exact))
        except json.JSONDecodeError as exc:
            raise RecordingError(f"{src}: HIGHJUMP:EXACT is not valid JSON ({exc.msg})") from None
    return out


def _explain(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    if "inconsistent scale factor" in text:
        return (f"the header's scale factor disagrees with POINT:SCALE ({text}); the file was "
                "probably rewritten by a tool that left the header stale")
    if "magic" in text:
        return f"not a C3D file ({text})"
    return f"{type(exc).__name__}: {text}"


def read_c3d_points(path) -> C3DPoints:
    """Read every point of a C3D file (any processor, integer or float), no mapping."""
    path = Path(path)
    src = str(path)
    with open(path, "rb") as handle, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            reader = c3d.Reader(handle)
            used = int(reader.point_used)
            n_expected = int(reader.frame_count)
            frames = [points for _, points, _ in reader.read_frames(copy=True)]
            rate = float(reader.point_rate)
            first_frame = int(reader.first_frame)
            labels = _point_labels(reader, used, src)
            units_p = reader.get("POINT:UNITS")
            screen = reader.get_screen_axis()
            events = _events(reader, rate, first_frame)
            header_events = tuple((float(t), str(lab).strip())
                                  for t, lab in reader.header.events)
            highjump = _highjump_group(reader, src)
            processor = reader.proc_type
        except RecordingError:
            raise
        except (AssertionError, ValueError, KeyError, TypeError, IndexError, AttributeError,
                struct.error, EOFError, UnicodeDecodeError, OverflowError) as exc:
            raise RecordingError(f"{src}: cannot read as C3D: {_explain(exc)}") from exc
    eof = [w for w in caught if "end of file" in str(w.message)]
    if eof or len(frames) != n_expected:
        raise RecordingError(f"{src}: cannot read as C3D: truncated: {len(frames)} of "
                             f"{n_expected} frames present")
    if not math.isfinite(rate) or rate <= 0:
        raise RecordingError(f"{src}: POINT:RATE {rate!r} is not a positive rate")
    units = _text(units_p).strip() if units_p is not None else ""
    key = units.lower() if units else "mm"  # C3D's default unit
    if key not in _UNIT_TO_M:
        raise RecordingError(f"{src}: POINT:UNITS {units!r} is not a length unit this reader "
                             f"knows (mm, cm, m)")
    if frames:
        pts = np.stack(frames)  # float32 (n, used, 5)
    else:
        pts = np.zeros((0, used, 5), np.float32)
    xyz = pts[:, :, :3].astype(np.float64) * _UNIT_TO_M[key]
    xyz[pts[:, :, 3] < 0] = np.nan
    xyz.flags.writeable = False
    return C3DPoints(
        path=src, labels=labels, xyz_m=xyz, rate_hz=rate, first_frame=first_frame,
        units=units or "mm (assumed: no POINT:UNITS)", processor=processor,
        screen_axes=None if screen is None else (screen[0].strip(), screen[1].strip()),
        events=events, header_events=header_events, highjump=highjump,
    )


# --- marker maps ---------------------------------------------------------------------------
@dataclass(frozen=True)
class MarkerMap:
    """How a lab's C3D file maps onto the model: from a small TOML file.

        [markers]                # model landmark = "lab label"
        toe = "RTOE"
        heel = "RHEE"
        [axes]                   # signed lab axes
        forward = "+Y"
        up = "+Z"
        [events]                 # optional: 0-based indices into the file's frames
        touchdown_frame = 19
        takeoff_frame = 46
        [recording]              # optional
        name = "trial 3"
        description = "..."
        digitising_noise_sigma_m = 0.002
    """

    path: str
    markers: dict[str, str]
    forward: str = WRITE_FORWARD_AXIS
    up: str = WRITE_UP_AXIS
    touchdown_frame: int | None = None
    takeoff_frame: int | None = None
    name: str | None = None
    description: str | None = None
    digitising_noise_sigma_m: float | None = None


def _parse_axis(text, where: str) -> tuple[int, float]:
    m = _AXIS.match(str(text).strip().upper()) if isinstance(text, str) else None
    if m is None:
        raise RecordingError(f"{where}: {text!r} is not a signed lab axis (+X, -Y, +Z, ...)")
    return "XYZ".index(m.group(2)), -1.0 if m.group(1) == "-" else 1.0


def _axis_text(text: str) -> str:
    t = text.strip().upper()
    return t if t[0] in "+-" else "+" + t


def load_marker_map(path) -> MarkerMap:
    """Load and check a marker-map TOML file."""
    path = Path(path)
    src = str(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise RecordingError(f"{src}: not valid TOML ({exc})") from None
    unknown = sorted(set(data) - {"markers", "axes", "events", "recording"})
    if unknown:
        raise RecordingError(f"{src}: unknown table [{unknown[0]}] (expected [markers], [axes], "
                             "[events], [recording])")
    markers = data.get("markers")
    if not isinstance(markers, dict) or not markers:
        raise RecordingError(f"{src}: [markers] is missing or empty (landmark = \"lab label\")")
    seen: dict[str, str] = {}
    for lm, label in markers.items():
        if lm not in LANDMARK_NAMES:
            raise RecordingError(f"{src}: [markers] {lm!r} is not a model landmark (one of "
                                 f"{', '.join(LANDMARK_NAMES)})")
        if not isinstance(label, str) or not label.strip():
            raise RecordingError(f"{src}: [markers] {lm}: the lab label must be a non-empty "
                                 f"string, got {label!r}")
        if label.strip() in seen:
            raise RecordingError(f"{src}: [markers] lab label {label!r} is given for both "
                                 f"{seen[label.strip()]!r} and {lm!r}")
        seen[label.strip()] = lm
    axes = data.get("axes")
    if not isinstance(axes, dict) or "forward" not in axes or "up" not in axes:
        raise RecordingError(f"{src}: [axes] needs forward and up (signed lab axes, e.g. "
                             "forward = \"+Y\", up = \"+Z\")")
    extra = sorted(set(axes) - {"forward", "up"})
    if extra:
        raise RecordingError(f"{src}: [axes] unknown key {extra[0]!r}")
    fi, _ = _parse_axis(axes["forward"], f"{src}: [axes] forward")
    ui, _ = _parse_axis(axes["up"], f"{src}: [axes] up")
    if fi == ui:
        raise RecordingError(f"{src}: [axes] forward {axes['forward']!r} and up {axes['up']!r} "
                             "are the same lab axis")
    events = data.get("events", {})
    td = events.get("touchdown_frame")
    to = events.get("takeoff_frame")
    extra = sorted(set(events) - {"touchdown_frame", "takeoff_frame"})
    if extra:
        raise RecordingError(f"{src}: [events] unknown key {extra[0]!r}")
    if (td is None) != (to is None):
        raise RecordingError(f"{src}: [events] needs both touchdown_frame and takeoff_frame")
    for key, v in (("touchdown_frame", td), ("takeoff_frame", to)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
            raise RecordingError(f"{src}: [events] {key} = {v!r}: expected a frame index >= 0")
    rec = data.get("recording", {})
    extra = sorted(set(rec) - {"name", "description", "digitising_noise_sigma_m"})
    if extra:
        raise RecordingError(f"{src}: [recording] unknown key {extra[0]!r}")
    sigma = rec.get("digitising_noise_sigma_m")
    if sigma is not None and (isinstance(sigma, bool) or not isinstance(sigma, (int, float))):
        raise RecordingError(f"{src}: [recording] digitising_noise_sigma_m must be a number (m)")
    return MarkerMap(
        path=src, markers={lm: label.strip() for lm, label in markers.items()},
        forward=_axis_text(axes["forward"]), up=_axis_text(axes["up"]),
        touchdown_frame=td, takeoff_frame=to,
        name=rec.get("name"), description=rec.get("description"),
        digitising_noise_sigma_m=None if sigma is None else float(sigma),
    )


# --- reading a recording -------------------------------------------------------------------
def _file_events(raw: C3DPoints, src: str) -> tuple[int, int]:
    strikes = [e for e in raw.events if e.label.lower() == FOOT_STRIKE.lower()]
    offs = [e for e in raw.events if e.label.lower() == FOOT_OFF.lower()]
    if len(strikes) == 1 and len(offs) == 1:
        return strikes[0].frame, offs[0].frame
    found = ", ".join(f"{e.label!r} ({e.context}) at frame {e.frame}" for e in raw.events)
    raise RecordingError(
        f"{src}: touchdown/takeoff: the file has no HIGHJUMP group and not exactly one "
        f"'Foot Strike' and one 'Foot Off' event (EVENT group: {found or 'none'}); give "
        "touchdown_frame and takeoff_frame in the marker map's [events]"
    )


def read_c3d(
    path,
    marker_map: MarkerMap | str | Path | None = None,
    *,
    required=None,
    max_gap_frames: int = DEFAULT_MAX_GAP_FRAMES,
) -> Recording:
    """Read a C3D file as a Recording.

    Without a marker map the labels must be landmark names (our own files) and the axes are
    +X forward, +Z up. With one (a `MarkerMap` or the path of its TOML file), the mapped lab
    labels become the landmarks and the map's axes apply. Events: the map's [events], else
    our HIGHJUMP group, else the EVENT group's single 'Foot Strike' and 'Foot Off'.
    `required` (None = all model landmarks) and `max_gap_frames` go to `validate`.
    """
    if isinstance(marker_map, (str, Path)):
        marker_map = load_marker_map(marker_map)
    raw = read_c3d_points(path)
    src = raw.path
    hj = raw.highjump
    req = LANDMARK_NAMES if required is None else tuple(required)
    if marker_map is None:
        forward, up = WRITE_FORWARD_AXIS, WRITE_UP_AXIS
        pairs = [(lab, lab) for lab in raw.labels]
        missing = [lm for lm in req if lm not in raw.labels]
        if missing:
            raise RecordingError(
                f"{src}: landmark {missing[0]!r}: missing required landmark: no marker map "
                f"given, and the file's labels ({', '.join(raw.labels[:12])}"
                f"{', ...' if len(raw.labels) > 12 else ''}) are not all model landmarks; "
                "pass a marker map (load_marker_map) to read a lab's file"
            )
    else:
        forward, up = marker_map.forward, marker_map.up
        pairs = []
        for lm, label in marker_map.markers.items():
            if label not in raw.labels:
                raise RecordingError(
                    f"{marker_map.path}: landmark {lm!r}: lab label {label!r} is not in "
                    f"{src} (its labels: {', '.join(raw.labels)})"
                )
            if raw.labels.count(label) > 1:
                raise RecordingError(f"{src}: lab label {label!r} (for landmark {lm!r} in "
                                     f"{marker_map.path}) appears more than once")
            pairs.append((lm, label))
        order = {lm: i for i, lm in enumerate(LANDMARK_NAMES)}
        pairs.sort(key=lambda p: order[p[0]])
    fi, fs = _parse_axis(forward, f"{src}: forward axis")
    ui, us = _parse_axis(up, f"{src}: up axis")
    cols = [raw.labels.index(label) for _, label in pairs]
    lab = raw.xyz_m[:, cols, :]
    xy = np.stack([fs * lab[:, :, fi], us * lab[:, :, ui]], axis=-1)

    exact = (hj or {}).get("EXACT")
    n = raw.n_frames
    if marker_map is not None and marker_map.touchdown_frame is not None:
        td, to = marker_map.touchdown_frame, marker_map.takeoff_frame
    elif hj is not None:
        td, to = hj["TOUCHDOWN_FRAME"], hj["TAKEOFF_FRAME"]
    else:
        td, to = _file_events(raw, src)
    if exact is not None:
        rate = float(exact["rate_hz"])
        if np.float32(rate) != np.float32(raw.rate_hz):
            raise RecordingError(f"{src}: HIGHJUMP:EXACT rate_hz {rate!r} disagrees with "
                                 f"POINT:RATE {raw.rate_hz!r} (was the file edited?)")
        start = float(exact["start_time_s"])
        name, description = exact["name"], exact["description"]
        sigma, metadata = exact["digitising_noise_sigma_m"], dict(exact["metadata"])
    else:
        rate = raw.rate_hz
        start = (raw.first_frame - 1) / rate
        if hj is not None:
            if hj["START_TIME_S"] is not None:
                start = hj["START_TIME_S"]
            name, description = hj["NAME"] or Path(src).stem, hj["DESCRIPTION"]
            s = hj["NOISE_SIGMA_M"]
            sigma = None if s is None or s < 0 else s
        else:
            name, description, sigma = Path(src).stem, "", None
        metadata = {
            "c3d_forward_axis": forward, "c3d_up_axis": up, "c3d_units": raw.units,
            "c3d_first_frame": raw.first_frame,
        }
        if marker_map is not None:
            metadata.update({f"c3d_label.{lm}": label for lm, label in pairs})
    if marker_map is not None:
        name = marker_map.name if marker_map.name is not None else name
        if marker_map.description is not None:
            description = marker_map.description
        if marker_map.digitising_noise_sigma_m is not None:
            sigma = marker_map.digitising_noise_sigma_m
    return Recording(
        name=name,
        landmark_names=tuple(lm for lm, _ in pairs),
        time_s=start + np.arange(n) / rate,
        xy_m=xy,
        rate_hz=rate,
        touchdown_frame=td,
        takeoff_frame=to,
        synthetic=bool(hj["SYNTHETIC"]) if hj is not None else False,
        digitising_noise_sigma_m=sigma,
        description=description,
        metadata=metadata,
        source=src,
        required_landmarks=None if required is None else req,
        max_gap_frames=max_gap_frames,
    )


# --- writing -------------------------------------------------------------------------------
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
