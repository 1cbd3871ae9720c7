"""Independent runs as a sweep: serial in-process, on a Dask LocalCluster or on an existing
scheduler; each result written to `<out>/<id>.json` as it arrives, a rerun skipping them.
See docs/scale_out.md."""

from highjump.distribute.cluster import SchedulerUnreachable, dask_client, sweep_client
from highjump.distribute.sweep import SweepFailed, SweepResult, run_sweep
from highjump.distribute.task import Task

__all__ = ["SchedulerUnreachable", "SweepFailed", "SweepResult", "Task", "dask_client",
           "run_sweep", "sweep_client"]
