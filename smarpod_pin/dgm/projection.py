r"""DGM on the full closed-chain Pinocchio model: the general path that checks the fast one.

With the six actuators fixed, the unknowns are the three passive joints and the
platform free-flyer: 9 tangent dimensions :math:`\delta v = (\delta s, \nu)` (``nu``
the free-flyer's 6 in Pinocchio's local convention), and the equations are the three
point-anchor closures :math:`r(q) \in \mathbb{R}^9` (Pinocchio's
``constraint_position_error``, in each leg's rotule frame [m]). Newton on the
configuration manifold:

.. math:: J_{\mathcal{U}}\, \delta v_{\mathcal{U}} = -r(q), \qquad
          q \leftarrow q \oplus \delta v \quad (\texttt{pin.integrate}),

with :math:`J = \partial r / \partial v` from :func:`pinocchio.getConstraintsJacobian`
(after :func:`pinocchio.computeJointJacobians` and each ``cm.calc``) restricted to the
9 unknown columns :math:`\mathcal{U}`, and :math:`\delta v = 0` on the actuators. It
stops when :math:`\max |r| \le` ``tol`` (default 1e-15 m; the floor is about
:math:`\epsilon` times the 30 mm size of the robot, 7e-18 m).

It converges to the assembly mode of its starting configuration (home by default),
which :class:`DGMProjection` builds from the guess (a pose, a result or a
configuration) with the actuators replaced by the given ones.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..assembly import Assembly
from ..closure import ClosureEquations
from ..exceptions import ConvergenceError
from ..igm import closed_form
from ..leg_maps import LegAffineMaps
from ..pose import DEFAULT_POSE_OPTIONS, Pose, PoseOptions
from .equations import TOL
from .result import DGMResult
from .solver import DGMSolver


class DGMProjection:
    """Newton on the Pinocchio closure Jacobians with the actuators fixed.

    Safe to share between threads: each solve computes in the calling thread's Pinocchio
    ``Data`` and constraint datas (:class:`~smarpod_pin.closure.ClosureWorkspace`), reused
    by that thread's later calls.

    Args:
        assembly: The Pinocchio side.
        maps: The legs' affine maps (the IGM of a :class:`Pose` guess).
        dgm: The DGM solver (input checks and the result's pose, feasibility and mode).
    """

    def __init__(self, assembly: Assembly, maps: LegAffineMaps, dgm: DGMSolver) -> None:
        asm = assembly
        self.asm = asm
        self.maps = maps
        self.closure = ClosureEquations(asm)
        self.model = self.closure.model
        self.dgm = dgm
        self.e_home = np.array(asm.home_placement.translation)
        legs = asm.legs
        self.idx_act_q = np.array([leg.idx_q[k] for leg in legs for k in (0, 1)])
        self.idx_pas_q = np.array([leg.idx_q[2] for leg in legs])
        pv = asm.platform_idx_v
        #: Unknown tangent columns: the 3 passive joints, then the platform's 6.
        self.unknown_v = np.array([leg.idx_v[2] for leg in legs] + list(range(pv, pv + 6)))

    def residual(self, q_pin: NDArray) -> NDArray:
        """Stacked closure residuals (9,) [m] (forward kinematics included)."""
        return self.closure.residual(q_pin)

    def jacobian(self, q_pin: NDArray) -> NDArray:
        """``d residual / d v`` restricted to the unknowns (9, 9), tangent space of ``pin.integrate``."""
        return self.closure.jacobian(q_pin)[:, self.unknown_v]

    def start(self, qa: list[float], guess: object = None) -> NDArray:
        """Initial configuration (nq,): the guess (or home) with the actuators set to ``qa`` [m]."""
        asm = self.asm
        if guess is None:
            q = pin.neutral(self.model)
        elif isinstance(guess, DGMResult):
            q = asm.configuration(guess.q, guess.placement)
        elif isinstance(guess, Pose):
            q = asm.configuration(closed_form(self.maps, guess, self.e_home)[0], guess.to_se3(self.e_home))
        else:
            q = asm.checked_configuration(guess, "guess").copy()
        q[self.idx_act_q] = qa
        return q

    def solve(
        self,
        q_active: ArrayLike,
        guess: object = None,
        tol: float = TOL,
        max_iter: int = 50,
        options: PoseOptions = DEFAULT_POSE_OPTIONS,
        check_travel: bool = True,
    ) -> DGMResult:
        """Newton from the guess (a :class:`Pose`, a :class:`DGMResult`, a configuration (nq,), or home).

        Raises:
            ConvergenceError: ``max |r| <= tol`` not reached in ``max_iter`` iterations.
            ActuatorLimitError, NonFiniteInputError, ShapeError: bad actuator values.
        """
        qa = self.dgm.actuators(q_active, check_travel)
        q = self.start(qa, guess)
        model = self.model
        ws = self.closure.workspace()
        dv = np.zeros(model.nv)
        cols = self.unknown_v
        err = np.inf
        for it in range(max_iter + 1):
            r, J = ws.residual_and_jacobian(q)
            err = float(np.max(np.abs(r)))
            if err <= tol:
                oMj = ws.data.oMi[self.asm.platform_joint_id]
                return self._result(qa, q, r, oMj, it, options)
            if it == max_iter:
                break
            dv[cols] = -np.linalg.solve(J[:, cols], r)
            q = pin.integrate(model, q, dv)
        raise ConvergenceError("DGM projection (Pinocchio)", err, tol, max_iter)

    def _result(
        self, qa: list[float], q: NDArray, r: NDArray, oMj: pin.SE3, it: int, options: PoseOptions
    ) -> DGMResult:
        s = q[self.idx_pas_q].tolist()
        residual = float(np.linalg.norm(r.reshape(3, 3), axis=1).max())
        return self.dgm.result_from_placement(qa, s, oMj, residual, it, options)
