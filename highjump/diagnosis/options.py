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
    noise floor (Comparison.add_step_floor). nonlinear: each candidate also refitted with the
    effect in the model, at most this many simulations a trial, against the null refit of the
    same budget (0: the linear attribution only; highjump.diagnosis.nonlinear). anneal: each
    match first annealed again on the compared channels, at most this many evaluations
    (before any polish; highjump.diagnosis.anneal_fit)."""

    force_plates: bool = False
    polish: int = 0
    refit_inputs: bool = False
    step_floor: bool = False
    nonlinear: int = 0
    anneal: int = 0

    def __post_init__(self):
        for name in ("polish", "nonlinear", "anneal"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name} = {value!r}: expected a number of evaluations >= 0")

    @classmethod
    def from_args(cls, args) -> RefitOptions:
        """From the CLI's --force-plates, --polish, --refit-inputs, --step-floor,
        --nonlinear-refit and --anneal-fit."""
        return cls(force_plates=bool(args.force_plates), polish=int(args.polish),
                   refit_inputs=bool(args.refit_inputs), step_floor=bool(args.step_floor),
                   nonlinear=int(getattr(args, "nonlinear_refit", 0)),
                   anneal=int(getattr(args, "anneal_fit", 0)))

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
                + (f"; each match first annealed again on the compared channels "
                   f"({self.anneal} evaluations)" if self.anneal else "")
                + ("; each match first polished on the compared channels (least squares, "
                   "activations and stiffness factors)" if self.polish else "")
                + ("; the measured inputs (touchdown state, prescribed histories) refitted "
                   "too" if self.refit_inputs else "")
                + ("; the simulation's step error in the noise floor" if self.step_floor
                   else "")
                + (f"; each candidate refitted with the effect in the model ({self.nonlinear} "
                   "simulations a trial) against the null refit" if self.nonlinear else ""))


PLAIN = RefitOptions()
"""The default: video only, the match as it is, the processed inputs taken as measured."""
