"""metaopt: metaheuristic optimisation with one interface, one budget rule, one seed rule.

Public API::

    from metaopt import minimize, get_problem, get_optimizer
    res = minimize("rastrigin", "hod", budget=10_000, seed=0)
"""

from metaopt.errors import MetaoptError, UnknownNameError
from metaopt.minimize import RunState, make_rng, minimize
from metaopt.optimizer import Optimizer
from metaopt.problem import FunctionProblem, Problem
from metaopt.record import RunRecord, SolutionReport
from metaopt.registry import (
    get_optimizer,
    get_problem,
    list_optimizers,
    list_problems,
    register_optimizer,
    register_problem,
)
from metaopt.result import Result

__version__ = "0.1.0"

__all__ = [
    "FunctionProblem",
    "MetaoptError",
    "Optimizer",
    "Problem",
    "Result",
    "RunRecord",
    "RunState",
    "SolutionReport",
    "UnknownNameError",
    "get_optimizer",
    "get_problem",
    "list_optimizers",
    "list_problems",
    "make_rng",
    "minimize",
    "register_optimizer",
    "register_problem",
]
