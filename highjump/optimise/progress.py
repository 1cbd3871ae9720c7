"""A tqdm progress bar on stderr, off when stderr is not a terminal or when asked."""

from __future__ import annotations

import sys
import time

from tqdm import tqdm


class ProgressBar:
    """Evaluations done out of the budget's maximum (so the ETA is the worst case)."""

    def __init__(self, total: int, initial: int = 0, enabled: bool = True, desc: str = ""):
        disable = not enabled or not getattr(sys.stderr, "isatty", lambda: False)()
        self._bar = tqdm(
            total=total, initial=initial, desc=desc, unit="eval", file=sys.stderr,
            disable=disable, dynamic_ncols=True, smoothing=0.05,
        )
        self._done = initial
        self._last_postfix = 0.0

    def update(self, done: int, **postfix) -> None:
        if self._bar.disable:
            return
        self._bar.update(done - self._done)
        self._done = done
        now = time.monotonic()
        if postfix and now - self._last_postfix > 0.5:
            self._last_postfix = now
            self._bar.set_postfix(postfix, refresh=False)

    def close(self) -> None:
        self._bar.close()
