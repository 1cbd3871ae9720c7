"""The worker side of a Dask sweep: the task wrapper and the objects shared with every
worker (sent once per worker by a plugin, so a worker that replaces a lost one gets them)."""

from __future__ import annotations

import uuid
from contextlib import contextmanager

import cloudpickle
from distributed import WorkerPlugin

from highjump.distribute.task import call

_PAYLOADS: dict[str, bytes] = {}   # key -> pickled shared objects, as the plugin delivered
_LOADED: dict[str, dict] = {}      # key -> the objects, unpickled by the first task needing them


class SharedObjects(WorkerPlugin):
    idempotent = False

    def __init__(self, key: str, payload: bytes):
        self.key, self.payload = key, payload

    def setup(self, worker) -> None:
        # unpickled in the task, not here: setup runs on the worker's event loop
        _PAYLOADS[self.key] = self.payload

    def teardown(self, worker) -> None:
        _PAYLOADS.pop(self.key, None)
        _LOADED.pop(self.key, None)


def _shared(key: str | None) -> dict:
    if key is None:
        return {}
    if key not in _LOADED:
        if key not in _PAYLOADS:
            raise RuntimeError(f"the sweep's shared objects ({key}) never reached this worker")
        _LOADED[key] = cloudpickle.loads(_PAYLOADS[key])
    return _LOADED[key]


def call_on_worker(fn, args: dict, shared_key: str | None) -> dict:
    import numba

    # one task per worker thread: Numba must not start threads of its own on top
    numba.set_num_threads(1)
    return call(fn, args, _shared(shared_key))


@contextmanager
def share(client, shared: dict | None):
    """Send `shared` to every worker for the duration of a sweep; yields its key."""
    if not shared:
        yield None
        return
    key = uuid.uuid4().hex
    name = f"highjump-shared-{key}"
    client.register_plugin(SharedObjects(key, cloudpickle.dumps(shared)), name=name)
    try:
        yield key
    finally:
        try:
            client.unregister_worker_plugin(name)
        except Exception:  # the cluster may be gone already; nothing left to free then
            pass
