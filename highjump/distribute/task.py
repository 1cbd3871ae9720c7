"""What a task of a sweep is, and how it is called: in this process (a serial sweep) or on a
Dask worker (highjump.distribute.worker)."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Task:
    id: str                    # stable across reruns: the result's file name
    fn: Callable[..., dict]    # module-level; returns a JSON-able dict
    args: dict = field(default_factory=dict)  # JSON-able keyword arguments


def _name(fn) -> str:
    return f"{fn.__module__}.{fn.__qualname__}"


def call(fn, args: dict, shared: dict | None = None) -> dict:
    result = fn(**args, **(shared or {}))
    if not isinstance(result, dict):
        raise TypeError(f"{_name(fn)} returned {type(result).__name__}, not a dict")
    json.dumps(result)  # not JSON-able: fail here, as the task's error
    return result

