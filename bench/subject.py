"""What the benchmarks time: the matched model of a match summary and its controls.

The default is the shipped quick match (docs/results/quick), so `make bench` measures the
same full-length takeoff on every clone; `--match` times another.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

SHIPPED_MATCH = Path(__file__).resolve().parent.parent / "docs" / "results" / "quick" / \
    "match_summary.json"


@dataclass
class Subject:
    label: str
    match_summary: Path
    controls: np.ndarray

    def matched(self, step_s: float | None = None, reuse: bool = False,
                integrator: str = "rk4"):
        """The matched model; without `reuse` (the rates of whole takeoffs: a repeated batch
        would otherwise be a stored run)."""
        from highjump.studies.objectives import MatchedModel

        return MatchedModel(self.match_summary, step_s=step_s, reuse=reuse,
                            integrator=integrator)

    def simulator(self, step_s: float | None = None, integrator: str = "rk4"):
        return self.matched(step_s, integrator=integrator).simulator


def load_subject(match_summary=None) -> Subject:
    """The matched model of `match_summary` (default: the shipped quick match)."""
    from highjump.studies.objectives import MatchedModel

    path = Path(match_summary or SHIPPED_MATCH)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no match summary to benchmark (run `make match` or "
                                f"pass --match)")
    model = MatchedModel(path)
    controls = model.simulator.feasible_controls(np.array(model.match_parameters, float))
    return Subject(f"matched model of {path}", path, controls)
