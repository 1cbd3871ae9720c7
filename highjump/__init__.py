"""highjump: simulation and optimisation of the contact phase of a running jump for height."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def _numba_cache_dir() -> Path:
    """A Numba cache directory keyed by the hash of every source file of the package.

    Numba's `cache=True` re-checks only the file that defines a function, so a function that
    calls into another module keeps running the old machine code after that module changes.
    Keying the whole cache on all sources makes any change start a fresh cache.
    """
    digest = hashlib.sha256()
    root = Path(__file__).resolve().parent
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "highjump" / f"numba-{digest.hexdigest()[:16]}"


if "NUMBA_CACHE_DIR" not in os.environ:
    from numba.core import config as _numba_config

    _numba_config.CACHE_DIR = str(_numba_cache_dir())
