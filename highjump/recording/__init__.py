"""Recordings of a takeoff (landmark coordinates, events) and their CSV and C3D formats.

See docs/recording_formats.md.
"""

from highjump.recording.c3d_format import C3DEvent, C3DPoints, read_c3d, read_c3d_points
from highjump.recording.c3d_write import write_c3d
from highjump.recording.csv_format import SYNTHETIC_BANNER, read_csv, write_csv
from highjump.recording.marker_map import MarkerMap, load_marker_map
from highjump.recording.trial import Recording, RecordingError, validate

__all__ = [
    "C3DEvent", "C3DPoints", "MarkerMap", "Recording", "RecordingError", "SYNTHETIC_BANNER",
    "load_marker_map", "read_c3d", "read_c3d_points", "read_csv", "validate", "write_c3d",
    "write_csv",
]
