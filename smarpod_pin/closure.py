r"""Loop-closure equations on the Pinocchio model: residual and Jacobian, a ``Data`` per thread.

The three closures are :class:`pinocchio.PointAnchorConstraintModel` (wrapped in
:class:`pinocchio.ConstraintModel`, see :mod:`smarpod_pin.assembly`); their stacked residual
:math:`r(q)` (``constraint_position_error``, each in its leg's rotule frame [m]) is zero on
the closed chain, and :func:`pinocchio.getConstraintsJacobian` gives
:math:`J = +\partial r / \partial v` in the tangent space of :func:`pinocchio.integrate`.
Extra constraints (e.g. a platform-pose anchor) can be stacked after the closures.

The IGM projection, the DGM projection and the velocity kinematics all use this one class,
so the Pinocchio calls (and the order ``forwardKinematics`` / ``computeJointJacobians``,
then ``calc`` on every constraint) live in one place.

State: :class:`ClosureEquations` holds only what never changes (the model and the
constraint models). The mutable part, a Pinocchio ``Data`` and the constraint vectors
and datas, is a :class:`ClosureWorkspace`, one per thread (:meth:`ClosureEquations.workspace`):
repeated calls in one thread allocate nothing in Pinocchio, and calls in several threads
never share a ``Data``.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from .assembly import Assembly


class ClosureWorkspace:
    """One thread's Pinocchio state for :class:`ClosureEquations`: a ``Data`` and the constraints.

    Attributes:
        model: The Pinocchio model (shared, never written).
        data: This workspace's ``Data``.
        cms, cds: This workspace's constraint models and datas (std vectors: they hold
            copies; change a model through ``cms[k].extract()``, it affects this workspace only).
    """

    def __init__(self, model: pin.Model, constraints: Sequence[pin.ConstraintModel]) -> None:
        self.model = model
        self.data = model.createData()
        self.cms = pin.StdVec_ConstraintModel()
        self.cds = pin.StdVec_ConstraintData()
        for cm in constraints:
            self.cms.append(cm)
            self.cds.append(cm.createData())
        self._sizes = [cm.residualSize() for cm in self.cms]

    def calc(self) -> NDArray:
        """Residual from the kinematics already in ``data`` (calls ``calc`` on each constraint)."""
        r = np.empty(int(sum(self._sizes)))
        k = 0
        for cm, cd, n in zip(self.cms, self.cds, self._sizes):
            cm.calc(self.model, self.data, cd)
            r[k : k + n] = cd.extract().constraint_position_error
            k += n
        return r

    def residual(self, q_pin: NDArray) -> NDArray:
        """Residual at ``q_pin`` (closures [m]; extra rows in their own units)."""
        pin.forwardKinematics(self.model, self.data, q_pin)
        return self.calc()

    def residual_and_jacobian(self, q_pin: NDArray) -> tuple[NDArray, NDArray]:
        """Residual and :math:`\\partial r / \\partial v` (size, nv) at ``q_pin``, one kinematics pass."""
        pin.computeJointJacobians(self.model, self.data, q_pin)
        r = self.calc()
        return r, pin.getConstraintsJacobian(self.model, self.data, self.cms, self.cds)


class ClosureEquations:
    """Stacked constraint residual and Jacobian of an assembly (closures, then ``extra``).

    Safe to share between threads: each thread computes in its own :class:`ClosureWorkspace`.

    Attributes:
        model: The Pinocchio model.
        constraints: The constraint models, closures first (never modified).
        size: Number of residual rows.
    """

    def __init__(self, asm: Assembly, extra: Sequence[pin.ConstraintModel] = ()) -> None:
        self.model = asm.model
        self.constraints: tuple[pin.ConstraintModel, ...] = (*asm.constraint_models, *extra)
        self.size = int(sum(cm.residualSize() for cm in self.constraints))
        self._local = threading.local()

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        del state["_local"]  # per-thread workspaces are remade where it is unpickled
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._local = threading.local()

    def workspace(self) -> ClosureWorkspace:
        """The calling thread's workspace (made on its first call, then reused)."""
        ws = getattr(self._local, "workspace", None)
        if ws is None:
            ws = ClosureWorkspace(self.model, self.constraints)
            self._local.workspace = ws
        return ws

    def residual(self, q_pin: NDArray) -> NDArray:
        """Residual (size,) at ``q_pin`` (closures [m]; extra rows in their own units)."""
        return self.workspace().residual(q_pin)

    def jacobian(self, q_pin: NDArray) -> NDArray:
        """:math:`\\partial r / \\partial v` (size, nv) at ``q_pin``."""
        return self.workspace().residual_and_jacobian(q_pin)[1]

    def residual_and_jacobian(self, q_pin: NDArray) -> tuple[NDArray, NDArray]:
        """Both at ``q_pin`` with one kinematics pass."""
        return self.workspace().residual_and_jacobian(q_pin)
