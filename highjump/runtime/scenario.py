"""One place that builds simulators: athlete, touchdown, prescribed motion, contact, effects.

    Scenario().simulator()                         the shipped athlete and Table 1
    Scenario(touchdown=path, effects=EffectSet(...), contact_factors={...}).simulator()

Every simulator in the package (api.load_simulator, the match, the matched model of the
studies, the synthetic recordings' reference model) comes from here, so an effect or a
contact factor is applied the same way everywhere.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from highjump.body.athlete import Athlete, load_athlete
from highjump.effects import EffectSet
from highjump.generated import full as eom
from highjump.physics.prescribed import PrescribedMotion, interim_motion
from highjump.runtime.model import build_model
from highjump.runtime.simulation import DEFAULT_STEP_S, Simulator
from highjump.runtime.touchdown import TABLE1_PATH, load_touchdown


@dataclass
class Scenario:
    """athlete: an Athlete or an athlete file (None: the shipped one); touchdown: a touchdown
    dict or file (default Table 1); prescribed: the elbow and free-knee motion (None: the
    touchdown file's interim history); contact_factors: heel/toe vertical and horizontal
    stiffness factors (highjump.runtime.model.CONTACT_FACTOR_SLOTS names); effects: what is added to
    the paper's model."""

    athlete: Athlete | str | Path | None = None
    touchdown: dict | str | Path = TABLE1_PATH
    prescribed: PrescribedMotion | None = None
    contact_factors: dict = field(default_factory=dict)
    effects: EffectSet = field(default_factory=EffectSet)
    step_s: float = DEFAULT_STEP_S
    reuse: bool = True  # runs start from recent runs' stored starts (exact; off: benchmarks)
    integrator: str = "rk4"  # or "hybrid" (highjump.runtime.integrator.StepScheme)

    def simulator(self) -> Simulator:
        athlete = (self.athlete if isinstance(self.athlete, Athlete)
                   else load_athlete(self.athlete))
        td = self.touchdown if isinstance(self.touchdown, dict) else load_touchdown(
            self.touchdown)
        prescribed = self.prescribed
        if prescribed is None:
            prescribed = interim_motion({j: td[j] for j in ("elbow", "free_knee")},
                                        td["interim_prescribed"])
        model = build_model(athlete, prescribed, eom, self.effects)
        if self.contact_factors:
            model.set_contact_factors(self.contact_factors)
        return Simulator(model, td, step_s=self.step_s, athlete=athlete, reuse=self.reuse,
                         integrator=self.integrator)
