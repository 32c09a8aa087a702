r"""Direct geometric model (DGM): the six actuator values -> the platform pose.

With the actuators fixed, each leg leaves one passive slide free, and the rigid platform
fixes the three mutual distances of the rotules: three quadratic equations in the three
passive values, up to 8 solutions (the *assembly modes*). The package:

- :mod:`~smarpod_pin.dgm.equations`: the equations, their constants read from the
  Pinocchio model, the input checks (:class:`DGMEquations`);
- :mod:`~smarpod_pin.dgm.newton`: Newton on the distance errors, one solve in floats and
  N solves vectorised;
- :mod:`~smarpod_pin.dgm.placement`: the platform placement, pose, residual, feasibility
  and mode label from the three rotules;
- :mod:`~smarpod_pin.dgm.result`: :class:`DGMResult`, :class:`DGMBatchResult` (values only:
  they pickle);
- ``csrc/dgm.c`` (:data:`smarpod_pin.compiled.DGM`): the same arithmetic in C, built by the
  system's compiler (the Python path without one);
- :mod:`~smarpod_pin.dgm.solver`: :class:`DGMSolver`, the equations with the compiled or
  Python solves;
- :mod:`~smarpod_pin.dgm.modes`: every assembly mode (eigenvalue method), the census;
- :mod:`~smarpod_pin.dgm.selection`: which mode is returned, single and batch;
- :mod:`~smarpod_pin.dgm.projection`: Newton on the Pinocchio closure Jacobians (the
  general path that checks the fast one);
- :mod:`~smarpod_pin.dgm.casadi_model`: the closures in CasADi, rootfinder and IPOPT.

Every object here is built from the robot's parts (the
:class:`~smarpod_pin.assembly.Assembly`, the :class:`~smarpod_pin.leg_maps.LegAffineMaps`,
the :class:`~smarpod_pin.limits.Limits`), never from the :class:`~smarpod_pin.robot.SmarPod`
facade, which builds them once and delegates to them.
"""

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

if TYPE_CHECKING:  # the names, for type checkers and readers; imported on first use at run time
    from .casadi_model import CasadiDGM, CasadiSolution, ParameterLayout
    from .equations import MAX_ITER, PAIRS, TOL, DGMEquations
    from .modes import DEDUP, Census, ModeSolver, census
    from .projection import DGMProjection
    from .result import DGMBatchResult, DGMResult, ResultFrame
    from .selection import SELECT, SELECT_RULES, select, solve, solve_batch
    from .solver import HAS_KERNEL, DGMSolver

#: Public name -> the module that defines it (imported on first use: start-up).
_EXPORTS = {
    "CasadiDGM": ".casadi_model",
    "CasadiSolution": ".casadi_model",
    "ParameterLayout": ".casadi_model",
    "MAX_ITER": ".equations",
    "PAIRS": ".equations",
    "TOL": ".equations",
    "DGMEquations": ".equations",
    "DEDUP": ".modes",
    "Census": ".modes",
    "ModeSolver": ".modes",
    "census": ".modes",
    "DGMProjection": ".projection",
    "DGMBatchResult": ".result",
    "DGMResult": ".result",
    "ResultFrame": ".result",
    "SELECT": ".selection",
    "SELECT_RULES": ".selection",
    "select": ".selection",
    "solve": ".selection",
    "solve_batch": ".selection",
    "HAS_KERNEL": ".solver",
    "DGMSolver": ".solver",
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = [
    "DEDUP",
    "HAS_KERNEL",
    "MAX_ITER",
    "PAIRS",
    "SELECT",
    "SELECT_RULES",
    "TOL",
    "CasadiDGM",
    "CasadiSolution",
    "Census",
    "DGMBatchResult",
    "DGMEquations",
    "DGMProjection",
    "DGMResult",
    "DGMSolver",
    "ModeSolver",
    "ParameterLayout",
    "ResultFrame",
    "census",
    "select",
    "solve",
    "solve_batch",
]
