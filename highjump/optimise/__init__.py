"""Optimisers for the takeoff model: Corana simulated annealing (speculatively parallel,
checkpointed) and CMA-ES, both maximising an objective over a box."""

from .annealing import AnnealStatus, anneal
from .checkpoint import CheckpointMismatch
from .cmaes import cmaes
from .evaluators import Evaluator, PoolEvaluator, SerialEvaluator, as_evaluator
from .result import OptimisationInterrupted, OptimResult
from .settings import BUDGETS, AnnealSettings, Budget

__all__ = [
    "BUDGETS", "AnnealSettings", "AnnealStatus", "Budget", "CheckpointMismatch", "Evaluator",
    "OptimResult", "OptimisationInterrupted", "PoolEvaluator", "SerialEvaluator", "anneal",
    "as_evaluator", "cmaes",
]
