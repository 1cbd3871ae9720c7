"""Optimisers for the takeoff model: Corana simulated annealing (speculatively parallel) and
CMA-ES, both maximising an objective over a box, as ask/tell objects (``interface``) run by
one driver (``driver.run_optimiser``: checkpoints, Ctrl-C, progress) and chosen by name
(``registry``)."""

from .annealing import Annealer, AnnealStatus, anneal
from .checkpoint import CheckpointMismatch
from .cmaes import CmaEs, cmaes
from .driver import run_optimiser
from .evaluators import Evaluator, PoolEvaluator, SerialEvaluator, ThreadedEvaluator, as_evaluator
from .interface import Optimiser, RunStatus
from .registry import OPTIMISERS, optimiser_named, register
from .result import OptimisationInterrupted, OptimResult
from .settings import BUDGETS, AnnealSettings, Budget

__all__ = [
    "BUDGETS", "OPTIMISERS", "AnnealSettings", "AnnealStatus", "Annealer", "Budget",
    "CheckpointMismatch", "CmaEs", "Evaluator", "OptimResult", "OptimisationInterrupted",
    "Optimiser", "PoolEvaluator", "RunStatus", "SerialEvaluator", "ThreadedEvaluator", "anneal",
    "as_evaluator",
    "cmaes", "optimiser_named", "register", "run_optimiser",
]
