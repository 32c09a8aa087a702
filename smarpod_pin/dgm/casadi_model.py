r"""CasADi form of the SmarPod loop closures, with the geometry as parameters.

Built from the Pinocchio model's own data (``pinocchio.casadi`` is not in the PyPI
wheel, so the kinematics is rewritten here from what the model holds):

- each leg joint :math:`k`: its placement in the parent joint ``model.jointPlacements``
  and its axis (``JointModelPX/PY/PZ`` or ``JointModelPrismaticUnaligned.axis``);
- each closure (``pin.PointAnchorConstraintModel``): its anchor on the passive joint
  (``joint1_placement``) and on the platform (``joint2_placement``);
- the platform free-flyer's placement (home).

With :math:`{}^0M_k = {}^0M_{k-1}\, M_k(\theta)\, T(a_k q_k)` down each leg and the
platform :math:`{}^0M_p = M_p(\theta)\, (R(\mathbf{q}), t)` (free-flyer translation
:math:`t`, quaternion :math:`\mathbf{q} = (x, y, z, w)` as Pinocchio orders it), the
closure of leg :math:`i` is Pinocchio's point-anchor residual

.. math:: r_i = R_{c_1}^\top \big( {}^0M_p\, p_{2,i} - {}^0M_{3,i}\, p_{1,i} \big),
          \qquad R_{c_1} = {}^0R_{3,i}\, R_{1,i}

(the platform point minus the rotule, in the rotule anchor frame) [m]. The geometry
vector :math:`\theta` (:class:`ParameterLayout`) holds, per leg and joint, the
placement translation [m], a rotation perturbation :math:`\delta` [rad] (placement
rotation :math:`R_{nom}\, \mathrm{Cay}(\delta)`, Cayley
:math:`\mathrm{Cay}(\delta) = I + \frac{2}{1 + |w|^2}(K + K^2)`, :math:`K = [w]_\times`,
:math:`w = \delta/2`: smooth, a rotation for any :math:`\delta`, equal to
:math:`\exp([\delta]_\times)` to first order) and the axis; the two anchor points [m];
and the platform placement (translation, rotation perturbation). :attr:`CasadiDGM.theta0`
reproduces the Pinocchio model exactly (checked against Pinocchio's residual to
machine precision in the tests), and derivatives with respect to :math:`\theta` are
what calibration needs.

Solvers (unknowns :math:`x = (s, t, \mathbf{q})`, 10; equations the 9 closures and
:math:`|\mathbf{q}|^2 = 1`; :math:`R(\mathbf{q})` is the homogeneous quaternion
formula divided by :math:`|\mathbf{q}|^2`, Pinocchio's on the unit sphere):

- ``casadi.rootfinder`` (``"newton"``): stops at :math:`\max|g| \le` ``abstol``
  (default 1e-15, in metres for the closures);
- ``casadi.nlpsol`` (IPOPT): :math:`\min \tfrac12 |(s - s_{ref})/\ell|^2` subject to
  :math:`g = 0` (closures scaled by :math:`1/\ell`) and the passive joint limits as
  bounds, ``tol`` 1e-12 and ``constr_viol_tol`` 1e-14 (scaled, i.e. about
  3e-16 m).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .._validate import finite_array, option
from ..assembly import Assembly
from ..exceptions import ConvergenceError, GeometryFileError, UnknownOptionError
from ..pose import Pose
from ..rotations import cayley as cayley_matrix
from .result import DGMResult
from .solver import DGMSolver

_AXES = {"JointModelPX": (1.0, 0.0, 0.0), "JointModelPY": (0.0, 1.0, 0.0), "JointModelPZ": (0.0, 0.0, 1.0)}


def joint_axis(model: pin.Model, joint_id: int) -> NDArray:
    """Axis (3,) of prismatic joint ``joint_id`` in its own frame, read from the model."""
    jm = model.joints[joint_id]
    kind = jm.shortname()
    if kind in _AXES:
        return np.array(_AXES[kind])
    if kind == "JointModelPrismaticUnaligned":
        return np.array(jm.extract().axis, dtype=float)
    raise GeometryFileError(model.name, model.names[joint_id], f"expected a prismatic joint, found {kind}")


def cayley(delta: ca.SX) -> ca.SX:
    r"""Rotation :math:`\mathrm{Cay}(\delta)` (3, 3) of a perturbation ``delta`` (3,) [rad]."""
    w = delta / 2
    K = ca.skew(w)
    return ca.SX.eye(3) + 2.0 / (1.0 + ca.dot(w, w)) * (K + K @ K)


def quaternion_matrix(q: ca.SX) -> ca.SX:
    """Rotation of quaternion ``q = (x, y, z, w)`` (any non-zero norm), Pinocchio's order."""
    x, y, z, w = q[0], q[1], q[2], q[3]
    n = x * x + y * y + z * z + w * w
    return ca.vertcat(
        ca.horzcat(w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)),
        ca.horzcat(2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)),
        ca.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z),
    ) / n


@dataclass(frozen=True)
class ParameterLayout:
    """Names and slices of the geometry vector :math:`\\theta`.

    Attributes:
        names: Block names in order, e.g. ``"A_radial.translation"``, ``"B_rotule"``.
        sizes: Size of each block.
        units: Unit of each block (``"m"``, ``"rad"`` or ``""`` for an axis).
    """

    names: tuple[str, ...]
    sizes: tuple[int, ...]
    units: tuple[str, ...]

    @property
    def size(self) -> int:
        """Length of :math:`\\theta`."""
        return int(sum(self.sizes))

    def slice(self, name: str) -> slice:
        """Slice of block ``name`` in :math:`\\theta`."""
        start = 0
        for n, k in zip(self.names, self.sizes):
            if n == name:
                return slice(start, start + k)
            start += k
        raise UnknownOptionError("parameter block", name, self.names)


@dataclass(frozen=True)
class CasadiSolution:
    """A DGM solution from CasADi.

    Attributes:
        passive: Passive values (3,) [m].
        free_flyer: Platform free-flyer configuration (7,) (xyz [m], quaternion xyzw).
        placement: SE3 of the platform frame ``P`` in ``B``.
        pose: The pose (thesis convention, pivot ``E``) relative to this geometry's home.
        residual: Largest closure residual norm [m] at the solution.
        iterations: Solver iterations.
        status: Solver return status.
    """

    passive: NDArray
    free_flyer: NDArray
    placement: pin.SE3
    pose: Pose
    residual: float
    iterations: int
    status: str


class CasadiDGM:
    """Closure equations of a SmarPod in CasADi, from its Pinocchio model.

    Safe to share between threads: the symbolic functions are immutable, and the
    solvers (whose statistics a solve reads back) are built per thread and cached there.

    Args:
        assembly: The Pinocchio side (joint placements and axes, closure anchors).
        dgm: The DGM solver of the same robot (input checks, scale, guesses).

    Attributes:
        layout: The :class:`ParameterLayout` of :math:`\\theta`.
        theta0: :math:`\\theta` of the model (96 + 9 values; rotation perturbations 0).
        closure: ``casadi.Function`` ``(q_active (6), s (3), free_flyer (7), theta) -> r (9)``,
            Pinocchio's residuals [m], legs A, B, C.
    """

    def __init__(self, assembly: Assembly, dgm: DGMSolver) -> None:
        asm = assembly
        self.asm = asm
        model = asm.model
        self.dgm = dgm
        self.scale = self.dgm.scale
        names, sizes, units, theta0 = [], [], [], []
        self._R_nom: list[NDArray] = []  # nominal rotations, same order as the rotation blocks

        def block(name: str, value: ArrayLike, unit: str) -> None:
            v = np.asarray(value, dtype=float).ravel()
            names.append(name)
            sizes.append(v.size)
            units.append(unit)
            theta0.extend(v.tolist())

        self._legs = []
        for leg, cm in zip(asm.legs, asm.constraint_models):
            anchor = cm.extract()
            if anchor.joint1_id != leg.joint_ids[2] or anchor.joint2_id != asm.platform_joint_id:
                raise GeometryFileError(
                    model.name, f"closure_{leg.name}", "must join the passive joint to the platform"
                )
            chain = []
            for jn, jid in zip(("radial", "tangential", "passive"), leg.joint_ids):
                M = model.jointPlacements[jid]
                base = f"{leg.name}_{jn}"
                block(f"{base}.translation", M.translation, "m")
                block(f"{base}.rotation", np.zeros(3), "rad")
                block(f"{base}.axis", joint_axis(model, jid), "")
                self._R_nom.append(np.array(M.rotation))
                chain.append((jid, model.parents[jid]))
            block(f"{leg.name}_rotule", anchor.joint1_placement.translation, "m")
            block(f"{leg.name}_platform_point", anchor.joint2_placement.translation, "m")
            self._legs.append((leg.name, chain, np.array(anchor.joint1_placement.rotation)))
        Mp = model.jointPlacements[asm.platform_joint_id]
        if model.parents[asm.platform_joint_id] != 0:
            raise GeometryFileError(
                model.name, "platform", "the platform free-flyer must hang from the universe"
            )
        block("platform.translation", Mp.translation, "m")
        block("platform.rotation", np.zeros(3), "rad")
        self._R_nom.append(np.array(Mp.rotation))
        self.layout = ParameterLayout(tuple(names), tuple(sizes), tuple(units))
        self.theta0 = np.array(theta0)
        self._jMP = model.frames[asm.platform_frame_id].placement.copy()
        self._Mp = Mp.copy()
        self._build()

    # -- symbolic model -------------------------------------------------------------------
    def _build(self) -> None:
        lay = self.layout
        qa = ca.SX.sym("q_active", 6)
        s = ca.SX.sym("s", 3)
        ff = ca.SX.sym("free_flyer", 7)
        th = ca.SX.sym("theta", lay.size)

        def blk(name: str) -> ca.SX:
            sl = lay.slice(name)
            return th[sl.start : sl.stop]

        rot_index = 0
        Rp_nom = self._R_nom[-1]
        Rp = ca.DM(Rp_nom) @ cayley(blk("platform.rotation"))
        tp = blk("platform.translation")
        Rq = quaternion_matrix(ff[3:7])
        R_plat = Rp @ Rq
        t_plat = Rp @ ff[0:3] + tp
        res = []
        for i, (name, chain, R_a1) in enumerate(self._legs):
            R = ca.SX.eye(3)
            p = ca.SX.zeros(3)
            for k, (jn, _) in enumerate(zip(("radial", "tangential", "passive"), chain)):
                base = f"{name}_{jn}"
                Rk = ca.DM(self._R_nom[rot_index]) @ cayley(blk(f"{base}.rotation"))
                rot_index += 1
                qk = qa[2 * i + k] if k < 2 else s[i]
                # 0M_k = 0M_{k-1} * M_k * T(axis q): p += R (t_k + R_k axis q), R = R R_k.
                p = p + R @ (blk(f"{base}.translation") + Rk @ (blk(f"{base}.axis") * qk))
                R = R @ Rk
            p1 = p + R @ blk(f"{name}_rotule")
            Rc1 = R @ ca.DM(R_a1)
            p2 = R_plat @ blk(f"{name}_platform_point") + t_plat
            res.append(Rc1.T @ (p2 - p1))
        r = ca.vertcat(*res)
        self._sym = (qa, s, ff, th, r)
        self.closure = ca.Function(
            "closure", [qa, s, ff, th], [r], ["q_active", "s", "free_flyer", "theta"], ["r"]
        )

        # Rootfinder: x = (s, t, quat), p = (q_active, theta); g = (r, |quat|^2 - 1).
        x = ca.vertcat(s, ff)
        g = ca.vertcat(r, ca.dot(ff[3:7], ff[3:7]) - 1.0)
        p = ca.vertcat(qa, th)
        self._g = ca.Function("closure_eq", [x, p], [g])
        self._x, self._p = x, p
        # NLP in scaled unknowns z = (s/l, t/l, quat) with the closures over l.
        L = self.scale
        z = ca.SX.sym("z", 10)
        s_ref = ca.SX.sym("s_ref", 3)
        xz = ca.vertcat(z[0:6] * L, z[6:10])
        gz = ca.substitute(ca.vertcat(r / L, ca.dot(ff[3:7], ff[3:7]) - 1.0), x, xz)
        fz = 0.5 * ca.sumsqr(z[0:3] - s_ref / L)
        self._nlp = {"x": z, "p": ca.vertcat(p, s_ref), "f": fz, "g": gz}
        # Solvers per thread: a CasADi solver keeps the statistics of its last call.
        self._local = threading.local()

    def _cache(self, kind: str) -> dict:
        """This thread's cache of solvers of ``kind``."""
        cache = getattr(self._local, kind, None)
        if cache is None:
            cache = {}
            setattr(self._local, kind, cache)
        return cache

    def rootfinder(self, abstol: float = 1e-15, max_iter: int = 50) -> ca.Function:
        """``casadi.rootfinder("newton")`` of the closure equations: ``(x0 (10), p) -> x``.

        ``p = (q_active (6), theta)``; it stops when :math:`\\max|g| \\le` ``abstol``
        (metres for the closures) or the step is below 1e-17.
        """
        key = (abstol, max_iter)
        cache = self._cache("rootfinders")
        if key not in cache:
            opts = {"abstol": abstol, "abstolStep": 1e-17, "max_iter": max_iter, "error_on_fail": False}
            cache[key] = ca.rootfinder("dgm_newton", "newton", self._g, opts)
        return cache[key]

    def nlpsol(self, tol: float = 1e-12, constr_viol_tol: float = 1e-14, max_iter: int = 100) -> ca.Function:
        """``casadi.nlpsol("ipopt")`` of the scaled problem (bounds: passive travel / ell)."""
        key = (tol, constr_viol_tol, max_iter)
        cache = self._cache("nlpsols")
        if key not in cache:
            opts = {
                "ipopt.print_level": 0,
                "ipopt.sb": "yes",
                "print_time": False,
                "ipopt.tol": tol,
                "ipopt.constr_viol_tol": constr_viol_tol,
                "ipopt.max_iter": max_iter,
                "error_on_fail": False,
            }
            cache[key] = ca.nlpsol("dgm_ipopt", "ipopt", self._nlp, opts)
        return cache[key]

    def solution_function(self, abstol: float = 1e-15) -> ca.Function:
        """``(q_active (6), theta, x0 (10)) -> x (10)``: the DGM as a differentiable CasADi function.

        CasADi differentiates the rootfinder by the implicit function theorem, so
        ``casadi.jacobian`` of its output with respect to ``theta`` gives the
        sensitivity of the solution to the geometry (calibration).
        """
        qa = ca.MX.sym("q_active", 6)
        th = ca.MX.sym("theta", self.layout.size)
        x0 = ca.MX.sym("x0", 10)
        x = self.rootfinder(abstol)(x0, ca.vertcat(qa, th))
        return ca.Function("dgm_solution", [qa, th, x0], [x], ["q_active", "theta", "x0"], ["x"])

    # -- numeric helpers ------------------------------------------------------------------
    def theta(self, theta: ArrayLike | None = None) -> NDArray:
        """Checked geometry vector (default :attr:`theta0`)."""
        if theta is None:
            return self.theta0
        n = self.layout.size
        return finite_array("theta", theta, (n,), f"({n},)")

    def residual(
        self, q_active: ArrayLike, s: ArrayLike, free_flyer: ArrayLike, theta: ArrayLike | None = None
    ) -> NDArray:
        """Closure residuals (9,) [m] (Pinocchio's convention) at the given values."""
        qa = finite_array("q_active", q_active, (None,), "(6,) [m]").ravel()
        return np.array(self.closure(qa, s, free_flyer, self.theta(theta))).ravel()

    def residual_of_configuration(self, q_pin: ArrayLike, theta: ArrayLike | None = None) -> NDArray:
        """Closure residuals (9,) [m] of a full Pinocchio configuration (nq,)."""
        asm = self.asm
        qp = finite_array("q_pin", q_pin, (asm.model.nq,), f"({asm.model.nq},)")
        qa = [qp[leg.idx_q[k]] for leg in asm.legs for k in (0, 1)]
        s = [qp[leg.idx_q[2]] for leg in asm.legs]
        k = asm.platform_idx_q
        return self.residual(qa, s, qp[k : k + 7], theta)

    def _free_flyer(self, oMP: pin.SE3) -> NDArray:
        """Free-flyer configuration (7,) of the model's platform joint with ``P`` at ``oMP``."""
        return pin.SE3ToXYZQUAT(self._Mp.actInv(oMP * self._jMP.inverse()))

    def _x0(self, guess: object) -> NDArray:
        if guess is None:
            return np.array([0.0] * 6 + [0.0, 0.0, 0.0, 1.0])
        if isinstance(guess, CasadiSolution):
            return np.concatenate([guess.passive, guess.free_flyer])
        if isinstance(guess, DGMResult):
            return np.concatenate([guess.q[:, 2], self._free_flyer(guess.placement)])
        if isinstance(guess, Pose):
            s = self.dgm.passive_of_pose(guess)
            return np.concatenate([s, self._free_flyer(guess.to_se3(self.dgm.e_home))])
        expected = "(10,): s [m], free-flyer xyz [m] + quaternion xyzw"
        return finite_array("guess", guess, (10,), expected).copy()

    def _solution(
        self, x: NDArray, qa: list[float], th: NDArray, iterations: int, status: str
    ) -> CasadiSolution:
        s, ff = x[:3].copy(), x[3:10].copy()
        ff[3:7] /= np.linalg.norm(ff[3:7])
        r = self.residual(qa, s, ff, th).reshape(3, 3)
        lay = self.layout
        Rp = self._R_nom[-1] @ cayley_matrix(th[lay.slice("platform.rotation")])
        Mp = pin.SE3(Rp, th[lay.slice("platform.translation")].copy())
        oMj = Mp * pin.XYZQUATToSE3(ff)
        oMP = oMj * self._jMP
        home = Mp * self._jMP
        # Pose relative to this geometry's home (equal to the model's for theta0).
        pose = Pose.from_se3(pin.SE3(oMP.rotation @ home.rotation.T, oMP.translation), home.translation)
        return CasadiSolution(
            passive=s, free_flyer=ff, placement=oMP, pose=pose,
            residual=float(np.linalg.norm(r, axis=1).max()), iterations=iterations, status=status,
        )

    def solve(
        self,
        q_active: ArrayLike,
        guess: object = None,
        theta: ArrayLike | None = None,
        method: str = "rootfinder",
        abstol: float = 1e-15,
        check_travel: bool = True,
    ) -> CasadiSolution:
        """DGM with CasADi: ``method`` ``"rootfinder"`` (Newton) or ``"ipopt"`` (bounded NLP).

        Args:
            q_active: Actuator values (3, 2) or (6,) [m].
            guess: Start (a :class:`DGMResult`, :class:`Pose`, :class:`CasadiSolution` or x (10,));
                home by default. For IPOPT it is also the reference ``s_ref``.
            theta: Geometry vector (default :attr:`theta0`, the Pinocchio model).
            abstol: Rootfinder tolerance on the closures [m].

        Raises:
            ConvergenceError: the solver did not succeed.
        """
        option("method", method, ("rootfinder", "ipopt"))
        qa = self.dgm.actuators(q_active, check_travel)
        th = self.theta(theta)
        x0 = self._x0(guess)
        p = np.concatenate([qa, th])
        if method == "rootfinder":
            rf = self.rootfinder(abstol)
            x = np.array(rf(x0, p)).ravel()
            st = rf.stats()
            its = int(st.get("iter_count", st.get("n_iter", -1)))
            sol = self._solution(x, qa, th, its, str(st.get("return_status", "")))
            if not st.get("success", False) and sol.residual > abstol:
                raise ConvergenceError("CasADi rootfinder", sol.residual, abstol, sol.iterations)
            return sol
        L = self.scale
        lo = self.dgm.passive_lower / L
        hi = self.dgm.passive_upper / L
        lbx = np.concatenate([lo, [-np.inf] * 7])
        ubx = np.concatenate([hi, [np.inf] * 7])
        z0 = np.concatenate([x0[:6] / L, x0[6:10]])
        z0[:3] = np.clip(z0[:3], lo, hi)
        solver = self.nlpsol()
        out = solver(x0=z0, p=np.concatenate([p, x0[:3]]), lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0)
        z = np.array(out["x"]).ravel()
        st = solver.stats()
        x = np.concatenate([z[:6] * L, z[6:10]])
        sol = self._solution(x, qa, th, int(st.get("iter_count", -1)), str(st.get("return_status", "")))
        if not st.get("success", False):
            raise ConvergenceError(f"CasADi IPOPT ({sol.status})", sol.residual, 1e-14 * L, sol.iterations)
        return sol

