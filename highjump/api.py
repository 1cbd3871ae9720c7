"""Convenience entry points: build a simulator from files, tabulate a result for people.

Everything here is outside the hot path: it loads files, converts to degrees and named
columns, and writes JSON.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from highjump.checks.audit import body_weight_n, generator_maxima
from highjump.effects import EffectSet
from highjump.runtime.histories import history_columns, joint_angle_table  # noqa: F401 (API)
from highjump.runtime.scenario import Scenario
from highjump.runtime.simulation import DEFAULT_STEP_S, Simulator, TakeoffResult
from highjump.runtime.touchdown import TABLE1_PATH


def load_simulator(athlete_path=None, touchdown_path=TABLE1_PATH, step_s=DEFAULT_STEP_S,
                   prescribed=None, effects=None) -> Simulator:
    """A Simulator for an athlete file and touchdown file (defaults: the shipped ones).

    Without `prescribed`, the elbow and free knee follow the touchdown file's interim history.
    """
    return Scenario(athlete_path, touchdown_path, prescribed, step_s=step_s,
                    effects=effects if effects is not None else EffectSet()).simulator()


def result_json(sim: Simulator, result: TakeoffResult, extra: dict | None = None) -> dict:
    doc = {
        "athlete": getattr(sim.athlete, "name", None),
        "synthetic_athlete": bool(getattr(sim.athlete, "synthetic", False)),
        "touchdown_source": sim.touchdown.get("source", ""),
        "prescribed_source": sim.model.prescribed.source,
        "step_s": sim.step_s,
        "summary": result.summary(),
        # what `highjump audit` needs besides the histories
        "body_weight_n": body_weight_n(sim),
        "generator_max_torque_n_m": generator_maxima(sim),
    }
    if extra:
        doc.update(extra)
    if result.histories:
        doc["histories"] = {k: np.asarray(v).tolist()
                            for k, v in history_columns(sim, result).items()}
    return doc


def write_json(path: str | Path, doc: dict) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1, allow_nan=True))
    return path
