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

from ._validate import finite_array
from .closure import ClosureEquations
from .dgm import DEFAULT_POSE_OPTIONS, TOL, DGMResult, DGMSolver, PoseOptions
from .exceptions import ConvergenceError
from .pose import Pose


class DGMProjection:
    """Newton on the Pinocchio closure Jacobians with the actuators fixed.

    Owns its ``pin.Data`` and constraint datas (no allocation in Pinocchio per call).

    Args:
        robot: A :class:`~smarpod_pin.robot.SmarPod`.
    """

    def __init__(self, robot: object) -> None:
        self.robot = robot
        asm = robot.assembly  # type: ignore[attr-defined]
        self.asm = asm
        self.closure = ClosureEquations(asm)
        self.model = self.closure.model
        self.data = self.closure.data
        self.dgm: DGMSolver = robot._dgm  # type: ignore[attr-defined]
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
        robot = self.robot
        if guess is None:
            q = pin.neutral(self.model)
        elif isinstance(guess, DGMResult):
            q = robot.configuration_from(guess.q, guess.placement)  # type: ignore[attr-defined]
        elif isinstance(guess, Pose):
            q = robot.configuration(guess)  # type: ignore[attr-defined]
        else:
            nq = self.model.nq
            q = finite_array("guess", guess, (nq,), f"({nq},) full configuration").copy()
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
        dv = np.zeros(model.nv)
        cols = self.unknown_v
        err = np.inf
        for it in range(max_iter + 1):
            r, J = self.closure.residual_and_jacobian(q)
            err = float(np.max(np.abs(r)))
            if err <= tol:
                return self._result(qa, q, r, it, options)
            if it == max_iter:
                break
            dv[cols] = -np.linalg.solve(J[:, cols], r)
            q = pin.integrate(model, q, dv)
        raise ConvergenceError("DGM projection (Pinocchio)", err, tol, max_iter)

    def _result(self, qa: list[float], q: NDArray, r: NDArray, it: int, options: PoseOptions) -> DGMResult:
        s = q[self.idx_pas_q].tolist()
        oMj = self.data.oMi[self.asm.platform_joint_id]
        residual = float(np.linalg.norm(r.reshape(3, 3), axis=1).max())
        return self.dgm.result_from_placement(qa, s, oMj, residual, it, options)
