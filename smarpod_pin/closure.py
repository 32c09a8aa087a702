r"""Loop-closure equations on the Pinocchio model: residual and Jacobian, one owned ``Data``.

The three closures are :class:`pinocchio.PointAnchorConstraintModel` (wrapped in
:class:`pinocchio.ConstraintModel`, see :mod:`smarpod_pin.assembly`); their stacked residual
:math:`r(q)` (``constraint_position_error``, each in its leg's rotule frame [m]) is zero on
the closed chain, and :func:`pinocchio.getConstraintsJacobian` gives
:math:`J = +\partial r / \partial v` in the tangent space of :func:`pinocchio.integrate`.
Extra constraints (e.g. a platform-pose anchor) can be stacked after the closures.

The IGM projection, the DGM projection and the velocity kinematics all use this one class,
so the Pinocchio calls (and the order ``forwardKinematics`` / ``computeJointJacobians``,
then ``calc`` on every constraint) live in one place.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .assembly import Assembly


class ClosureEquations:
    """Stacked constraint residual and Jacobian of an assembly (closures, then ``extra``).

    Attributes:
        model: The Pinocchio model.
        data: Its ``Data``, owned and reused by every call.
        cms, cds: The constraint models and datas (std vectors: they hold copies; change a
            model through ``cms[k].extract()``).
        size: Number of residual rows.
    """

    def __init__(self, asm: Assembly, extra: Sequence[pin.ConstraintModel] = ()) -> None:
        self.model = asm.model
        self.data = self.model.createData()
        self.cms, self.cds = asm.constraint_vectors()
        for cm in extra:
            self.cms.append(cm)
            self.cds.append(cm.createData())
        self._sizes = [cm.residualSize() for cm in self.cms]
        self.size = int(sum(self._sizes))
        self._r = np.empty(self.size)

    def calc(self) -> NDArray:
        """Residual (size,) from the kinematics already in ``data`` (calls ``calc`` on each constraint)."""
        k = 0
        for cm, cd, n in zip(self.cms, self.cds, self._sizes):
            cm.calc(self.model, self.data, cd)
            self._r[k : k + n] = cd.extract().constraint_position_error
            k += n
        return self._r.copy()

    def residual(self, q_pin: NDArray) -> NDArray:
        """Residual (size,) at ``q_pin`` (closures [m]; extra rows in their own units)."""
        pin.forwardKinematics(self.model, self.data, q_pin)
        return self.calc()

    def jacobian(self, q_pin: NDArray) -> NDArray:
        """:math:`\\partial r / \\partial v` (size, nv) at ``q_pin``."""
        return self.residual_and_jacobian(q_pin)[1]

    def residual_and_jacobian(self, q_pin: NDArray) -> tuple[NDArray, NDArray]:
        """Both at ``q_pin`` with one kinematics pass."""
        pin.computeJointJacobians(self.model, self.data, q_pin)
        r = self.calc()
        return r, pin.getConstraintsJacobian(self.model, self.data, self.cms, self.cds)
