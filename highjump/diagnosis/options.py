"""How each match is compared with its recording and refitted before the attribution.

One object instead of four flags threaded through every diagnosis entry point (diagnose,
gap-validate, the end-to-end validation); its `as_dict` keys are the ones the output JSON
files have always carried.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass


@dataclass(frozen=True)
class RefitOptions:
    """force_plates: each trial's force plate (beside its recording) joins its video
    (highjump.diagnosis.force_channels). polish: at most this many residual evaluations of a
    least-squares polish of each match on the compared channels first (0: none;
    highjump.diagnosis.polish). refit_inputs: the measured inputs (touchdown state, prescribed
    histories) join the polish and the refit the attribution projects away
    (highjump.diagnosis.input_nuisance). step_floor: the simulation's step error joins the
    noise floor (Comparison.add_step_floor)."""

    force_plates: bool = False
    polish: int = 0
    refit_inputs: bool = False
    step_floor: bool = False

    def __post_init__(self):
        if isinstance(self.polish, bool) or not isinstance(self.polish, int) or self.polish < 0:
            raise ValueError(f"polish = {self.polish!r}: expected a number of evaluations >= 0")

    @classmethod
    def from_args(cls, args) -> RefitOptions:
        """From the CLI's --force-plates, --polish, --refit-inputs and --step-floor."""
        return cls(force_plates=bool(args.force_plates), polish=int(args.polish),
                   refit_inputs=bool(args.refit_inputs), step_floor=bool(args.step_floor))

    @classmethod
    def coerce(cls, value) -> RefitOptions:
        """An options object from itself, a dict of its fields (a sweep task's arguments)
        or None (the defaults)."""
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        unknown = set(value) - set(cls.__dataclass_fields__)
        if unknown:
            raise ValueError(f"unknown refit options {sorted(unknown)}; expected "
                             f"{sorted(cls.__dataclass_fields__)}")
        return cls(**value)

    def as_dict(self) -> dict:
        return asdict(self)

    def phrases(self) -> str:
        """What the options add, for the reports' one-line descriptions."""
        return (("; the force plates' ground force compared as well" if self.force_plates
                 else "")
                + ("; each match first polished on the compared channels (least squares, "
                   "activations and stiffness factors)" if self.polish else "")
                + ("; the measured inputs (touchdown state, prescribed histories) refitted "
                   "too" if self.refit_inputs else "")
                + ("; the simulation's step error in the noise floor" if self.step_floor
                   else ""))


PLAIN = RefitOptions()
"""The default: video only, the match as it is, the processed inputs taken as measured."""
