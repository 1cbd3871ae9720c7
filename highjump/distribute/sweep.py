"""A sweep of independent tasks, each finished result written at once to `<out>/<id>.json`.

A task is a stable id, a module-level function (picklable by reference) and JSON-able keyword
arguments; the function returns a JSON-able dict. The record holds the id, the function's
name, the arguments and the result, so a rerun skips a task only when all of them match
(changed arguments are run again). A task that keeps failing is written to
`<out>/<id>.failed.json` with its error and the others go on; a rerun tries it again.

`shared` objects (too big or not JSON-able, e.g. a linearised model) are passed to every
task as keyword arguments but never stored: put a fingerprint of them in the arguments.
"""

from __future__ import annotations

import json
import os
import re
import sys
import traceback
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from highjump.distribute.task import Task, _name, call

DEFAULT_RETRIES = 2  # extra attempts for a task that raises (a lost worker is retried anyway)
_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


@dataclass
class SweepResult:
    results: list              # in task order; None where the task failed
    failed: dict[str, str]     # id -> error of the tasks that failed
    skipped: int               # done by an earlier run
    ran: int                   # run by this one (finished or failed)

    @property
    def ok(self) -> bool:
        return not self.failed


class SweepFailed(RuntimeError):
    """Some tasks kept failing; their errors are in <out>/<id>.failed.json."""


def _plain(obj):
    """obj as it reads back from JSON (tuples become lists), for comparing with a record."""
    return json.loads(json.dumps(obj))


def write_json(path: Path, obj) -> None:
    """Write atomically: a reader (or a rerun after a crash) never sees half a file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=1))
    os.replace(tmp, path)


def result_path(out_dir, task_id: str) -> Path:
    return Path(out_dir) / f"{task_id}.json"


def failed_path(out_dir, task_id: str) -> Path:
    return Path(out_dir) / f"{task_id}.failed.json"


def load_done(out_dir, task: Task):
    """The stored result of `task`, or None if it is missing, unreadable or for other
    arguments."""
    try:
        rec = json.loads(result_path(out_dir, task.id).read_text())
    except (OSError, ValueError):
        return None
    same = (isinstance(rec, dict) and rec.get("id") == task.id
            and rec.get("fn") == _name(task.fn)
            and rec.get("args") == _plain(task.args))
    return rec.get("result") if same and "result" in rec else None


class _Recorder:
    """Writes each outcome as it arrives and keeps the results in task order."""

    def __init__(self, tasks, out_dir: Path, results: list, bar):
        self.tasks, self.out, self.results, self.bar = tasks, out_dir, results, bar
        self.failed: dict[str, str] = {}

    def done(self, i: int, result: dict) -> None:
        t = self.tasks[i]
        write_json(result_path(self.out, t.id), {"id": t.id, "fn": _name(t.fn),
                                                 "args": t.args, "result": result})
        failed_path(self.out, t.id).unlink(missing_ok=True)
        self.results[i] = result
        self.bar.update(1)

    def fail(self, i: int, err: BaseException, tb: str = "") -> None:
        t = self.tasks[i]
        msg = f"{type(err).__name__}: {err}"
        write_json(failed_path(self.out, t.id), {"id": t.id, "fn": _name(t.fn),
                                                 "args": t.args, "error": msg,
                                                 "traceback": tb})
        self.failed[t.id] = msg
        self.bar.update(1)


def _serial(todo, rec: _Recorder, shared, retries: int) -> None:
    for i in todo:
        t = rec.tasks[i]
        for attempt in range(retries + 1):
            try:
                result = call(t.fn, t.args, shared)
            except Exception as err:  # a task's failure must not end the sweep
                if attempt == retries:
                    rec.fail(i, err, traceback.format_exc())
            else:
                rec.done(i, result)
                break


def _on_dask(todo, rec: _Recorder, client, shared, retries: int) -> None:
    from distributed import as_completed

    from highjump.distribute.worker import call_on_worker, share

    token = uuid.uuid4().hex[:8]
    with share(client, shared) as shared_key:
        futures, index = [], {}
        for i in todo:
            t = rec.tasks[i]
            f = client.submit(call_on_worker, t.fn, t.args, shared_key, retries=retries,
                              pure=False, key=f"{t.id}-{token}")
            futures.append(f)
            index[f.key] = i
        for f in as_completed(futures):
            i = index[f.key]
            if f.status == "finished":
                rec.done(i, f.result())
            elif f.status == "error":  # raised retries + 1 times, or its worker kept dying
                rec.fail(i, f.exception(), "".join(traceback.format_tb(f.traceback())))
            else:
                rec.fail(i, RuntimeError(f"task {f.status}"))
            f.release()


def run_sweep(tasks: Sequence[Task], out_dir, client=None, shared: dict | None = None,
              retries: int = DEFAULT_RETRIES, desc: str = "tasks", progress: bool = True,
              log: Callable[[str], None] | None = None) -> SweepResult:
    """Run the tasks not yet done in `out_dir`: in this process (client None) or on the Dask
    `client`'s workers; results in task order."""
    log = log or (lambda msg: print(msg, file=sys.stderr))
    ids = [t.id for t in tasks]
    bad = [i for i in ids if not _ID.match(i)]
    if bad or len(set(ids)) != len(ids):
        raise ValueError(f"task ids must be unique file names ([A-Za-z0-9._-]): {bad or ids}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    results = [load_done(out_dir, t) for t in tasks]
    todo = [i for i, r in enumerate(results) if r is None]
    skipped = len(tasks) - len(todo)
    if skipped:
        log(f"{desc}: {skipped} of {len(tasks)} already done in {out_dir}/, skipped")
    bar = tqdm(total=len(tasks), initial=skipped, desc=desc, unit="task", file=sys.stderr,
               disable=None if progress else True, dynamic_ncols=True)
    rec = _Recorder(tasks, out_dir, results, bar)
    try:
        if todo and client is None:
            _serial(todo, rec, shared, retries)
        elif todo:
            _on_dask(todo, rec, client, shared, retries)
    finally:
        bar.close()
    lost = [tasks[i].id for i in todo if results[i] is None and tasks[i].id not in rec.failed]
    if lost:  # never return a hole silently
        raise RuntimeError(f"{desc}: no result and no error for {lost}")
    if rec.failed:
        log(f"{desc}: {len(rec.failed)} of {len(tasks)} failed (errors in "
            f"{out_dir}/<id>.failed.json; a rerun tries them again): "
            + "; ".join(f"{k}: {v}" for k, v in rec.failed.items()))
    return SweepResult(results, rec.failed, skipped, len(todo))
