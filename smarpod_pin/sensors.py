r"""Actuator sensor errors: what a stage's position sensor reads against where the stage is.

Direction
---------
The controller reports each actuator's **reading** :math:`q_r` [m]; the Pinocchio model's
actuated joint value is the **true** coordinate :math:`q` [m] (the stage's displacement
from its zero along its axis, in the model's joint units: the geometry's scale
:math:`(1 + k)` then turns it into metres along the axis,
:class:`~smarpod_pin.geometry.LegDeviation`).
A sensor model is the map from the reading to the truth, per actuator,

.. math::

    q = f(q_r) = q_r + \sum_{k=2}^{N} c_k \Big(\frac{q_r}{L}\Big)^k
        + \sum_j \Big[ a_j \sin\frac{2\pi q_r}{\lambda_j}
        + b_j \Big(\cos\frac{2\pi q_r}{\lambda_j} - 1\Big)\Big],

- a polynomial of degrees 2 to :math:`N` in the reading normalised by :math:`L` (the
  actuator's half travel), coefficients :math:`c_k` [m] (degrees 0 and 1, an offset and a
  scale, are the geometry's zero offset and actuator scale, so they are not repeated here);
- periodic terms of periods :math:`\lambda_j` [m] (a scale's graduation, an interpolation
  error), amplitudes :math:`a_j, b_j` [m]; the cosine enters as :math:`\cos - 1`, so that
  :math:`f(0) = 0`: a reading of zero stays at the stage's zero and the zero offset keeps its meaning.

Hence: **the DGM takes readings** (:math:`q = f(q_r)`, then the geometric DGM), **the IGM
returns readings** (the geometric IGM gives :math:`q`, then :math:`q_r = f^{-1}(q)`), and the
travel limits, the workspace and every collision check are on the true :math:`q` (a stage's
end stop is where the stage is, not what its sensor says). The passive slides have no sensor.

Invertibility: with :math:`D = \sum_k k |c_k| / L + \sum_j (2\pi/\lambda_j) \sqrt{a_j^2 + b_j^2}`,
:math:`|f'(q_r) - 1| \le D` for :math:`|q_r| \le L`; a model must have :math:`D \le` :data:`MAX_SLOPE_ERROR`
(1/2), so :math:`f' \in [1/2, 3/2]` there: :math:`f` is strictly increasing and Newton's
iteration :math:`q_r \leftarrow q_r - (f(q_r) - q)/f'(q_r)`, started from the fixed-point step
:math:`q - (f(q) - q)`, converges; it stops when a step is at most :data:`INVERSE_TOL` = 1e-15 m
(the DGM's tolerance; the next step would be of order :math:`D\,(10^{-15}/L)\,10^{-15}` m).

A :class:`SensorModel` holds the six :class:`ActuatorSensor` (rows legs, columns radial,
tangential); all zero (:attr:`SensorModel.is_identity`) is the ideal sensor, and the
functions a caller applies to readings return their input unchanged for it (bit for bit).
The geometry file stores a model in ``[sensors.<leg>]`` (:mod:`smarpod_pin.geometry`).

Facade helpers (what :class:`~smarpod_pin.robot.SmarPod` calls): :func:`joints_from_readings`
(DGM inputs), :func:`readings_from_joints` (IGM outputs), :func:`reading_rate_factors` (the
inverse kinematic Jacobian's rows: reading rates per true rate, :math:`1/f'`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validate import finite_array
from .exceptions import SensorInversionError, SensorModelError

#: The two actuated joints of a leg, columns of a (3, 2) array of readings.
ACTUATORS: tuple[str, str] = ("radial", "tangential")
#: Largest slope error :math:`D` of a model over :math:`|q_r| \le L` [-] (module docstring).
MAX_SLOPE_ERROR: float = 0.5
#: Newton's stopping step of :meth:`ActuatorSensor.reading` [m].
INVERSE_TOL: float = 1e-15
#: Newton iterations allowed (quadratic convergence from a start within D |correction|: 4 suffice).
MAX_NEWTON: int = 50


def _floats(name: str, values: Sequence[float]) -> tuple[float, ...]:
    arr = finite_array(name, list(values), (None,), "(n,) [m]")
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class ActuatorSensor:
    r"""One actuator's sensor model :math:`q = f(q_r)` (module docstring).

    Attributes:
        poly: Coefficients :math:`c_2 \dots c_N` [m] of :math:`(q_r/L)^k`, degree 2 first.
        length: :math:`L` [m], the normalising length of the polynomial (positive when ``poly``
            is not empty; the actuator's half travel when the calibration adds the terms).
        periods: Periods :math:`\lambda_j` [m] of the periodic terms (positive, distinct).
        sin: Amplitudes :math:`a_j` [m] of :math:`\sin(2\pi q_r/\lambda_j)`.
        cos: Amplitudes :math:`b_j` [m] of :math:`\cos(2\pi q_r/\lambda_j) - 1`.
        name: The actuator's name in messages (``"A.radial"``).

    Raises:
        SensorModelError: a non-positive length or period, repeated periods, unequal counts
            of periods and amplitudes, or a slope error :math:`D > 1/2`.
    """

    poly: tuple[float, ...] = ()
    length: float = 0.0
    periods: tuple[float, ...] = ()
    sin: tuple[float, ...] = ()
    cos: tuple[float, ...] = ()
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        for f in ("poly", "periods", "sin", "cos"):
            object.__setattr__(self, f, _floats(f, getattr(self, f)))
        L = float(self.length)
        object.__setattr__(self, "length", L)
        if self.poly and not (math.isfinite(L) and L > 0.0):
            raise SensorModelError(self.name, f"the polynomial's length L must be positive, got {L!r} m", L)
        n = len(self.periods)
        if len(self.sin) != n or len(self.cos) != n:
            raise SensorModelError(self.name, f"{n} periods need {n} sine and {n} cosine amplitudes, got "
                                   f"{len(self.sin)} and {len(self.cos)}")
        if any(not p > 0.0 for p in self.periods):
            raise SensorModelError(self.name, f"periods must be positive, got {list(self.periods)} m",
                                   self.periods)
        if len(set(self.periods)) != n:
            raise SensorModelError(self.name, f"periods must be distinct, got {list(self.periods)} m",
                                   self.periods)
        d = self.slope_error
        if d > MAX_SLOPE_ERROR:
            raise SensorModelError(
                self.name, f"slope error D = {d:.3g} > {MAX_SLOPE_ERROR:g}: |f' - 1| may reach D over "
                f"|q_r| <= L, so f may not be invertible (coefficients too large for their length or period)",
                d)

    # -- structure ----------------------------------------------------------------------
    @property
    def size(self) -> int:
        """Number of coefficients: ``len(poly) + 2 len(periods)``."""
        return len(self.poly) + 2 * len(self.periods)

    @property
    def coefficient_names(self) -> tuple[str, ...]:
        """``("poly2", ..., "periodic1.sin", "periodic1.cos", ...)``: :attr:`coefficients` order."""
        out = [f"poly{k}" for k in range(2, len(self.poly) + 2)]
        for j in range(len(self.periods)):
            out += [f"periodic{j + 1}.sin", f"periodic{j + 1}.cos"]
        return tuple(out)

    @property
    def coefficients(self) -> NDArray:
        """``[c_2..c_N, a_1, b_1, a_2, b_2, ...]`` (size,) [m]."""
        per = [x for ab in zip(self.sin, self.cos) for x in ab]
        return np.array([*self.poly, *per], dtype=float)

    def with_coefficients(self, values: ArrayLike) -> ActuatorSensor:
        """The same terms with other :attr:`coefficients` (size,) [m]."""
        v = finite_array("coefficients", values, (self.size,), f"({self.size},) [m]")
        n = len(self.poly)
        return ActuatorSensor(tuple(v[:n].tolist()), self.length, self.periods, tuple(v[n::2].tolist()),
                              tuple(v[n + 1 :: 2].tolist()), self.name)

    @property
    def is_zero(self) -> bool:
        """``True`` when every coefficient is zero (the ideal sensor: :math:`f(q_r) = q_r`)."""
        return not any(self.poly) and not any(self.sin) and not any(self.cos)

    @property
    def slope_error(self) -> float:
        r""":math:`D = \sum_k k |c_k|/L + \sum_j (2\pi/\lambda_j)\sqrt{a_j^2 + b_j^2}` [-]."""
        d = sum(k * abs(c) for k, c in enumerate(self.poly, start=2)) / self.length if self.poly else 0.0
        for lam, a, b in zip(self.periods, self.sin, self.cos):
            d += 2.0 * math.pi / lam * math.hypot(a, b)
        return float(d)

    # -- evaluation ---------------------------------------------------------------------
    def correction(self, q_r: ArrayLike) -> NDArray:
        """:math:`f(q_r) - q_r` [m], elementwise."""
        x = np.asarray(q_r, dtype=float)
        out = np.zeros_like(x)
        if self.poly:
            u = x / self.length
            for k, c in enumerate(self.poly, start=2):
                out = out + c * u**k
        for lam, a, b in zip(self.periods, self.sin, self.cos):
            w = (2.0 * math.pi / lam) * x
            out = out + (a * np.sin(w) + b * (np.cos(w) - 1.0))
        return out

    def true(self, q_r: ArrayLike) -> NDArray:
        """:math:`q = f(q_r)` [m], elementwise."""
        x = np.asarray(q_r, dtype=float)
        return x + self.correction(x)

    def derivative(self, q_r: ArrayLike) -> NDArray:
        """:math:`f'(q_r)` [-], elementwise."""
        x = np.asarray(q_r, dtype=float)
        out = np.ones_like(x)
        if self.poly:
            u = x / self.length
            for k, c in enumerate(self.poly, start=2):
                out = out + (k * c / self.length) * u ** (k - 1)
        for lam, a, b in zip(self.periods, self.sin, self.cos):
            om = 2.0 * math.pi / lam
            w = om * x
            out = out + om * (a * np.cos(w) - b * np.sin(w))
        return out

    def basis(self, q_r: ArrayLike) -> NDArray:
        r""":math:`\partial f/\partial` :attr:`coefficients` at ``q_r`` (..., size) [-]."""
        x = np.asarray(q_r, dtype=float)
        cols = []
        if self.poly:
            u = x / self.length
            cols += [u**k for k in range(2, len(self.poly) + 2)]
        for lam in self.periods:
            w = (2.0 * math.pi / lam) * x
            cols += [np.sin(w), np.cos(w) - 1.0]
        return np.stack(cols, axis=-1) if cols else np.zeros((*x.shape, 0))

    def reading(self, q: ArrayLike) -> NDArray:
        """:math:`q_r = f^{-1}(q)` [m], elementwise, by Newton to :data:`INVERSE_TOL`.

        Raises:
            SensorInversionError: a step still above the tolerance after :data:`MAX_NEWTON` steps.
        """
        t = np.asarray(q, dtype=float)
        x = t - self.correction(t)  # the fixed-point step: error <= D |correction|
        step = np.full(t.shape, np.inf)
        for _ in range(MAX_NEWTON):
            step = (self.true(x) - t) / self.derivative(x)
            x = x - step
            if np.all(np.abs(step) <= INVERSE_TOL):
                return x
        k = int(np.argmax(np.abs(step)))
        worst = float(np.abs(step).ravel()[k])
        raise SensorInversionError(worst, INVERSE_TOL, MAX_NEWTON, float(t.ravel()[k]))


def _actuator_names(leg_names: Sequence[str]) -> tuple[str, ...]:
    return tuple(f"{leg}.{a}" for leg in leg_names for a in ACTUATORS)


@dataclass(frozen=True)
class SensorModel:
    """The six actuators' sensor models, rows legs (A, B, C), columns radial, tangential.

    Attributes:
        actuators: Six :class:`ActuatorSensor`, leg-major (A radial, A tangential, B radial...).
    """

    actuators: tuple[ActuatorSensor, ...] = (ActuatorSensor(),) * 6

    def __post_init__(self) -> None:
        acts = tuple(self.actuators)
        if len(acts) != 6 or not all(isinstance(a, ActuatorSensor) for a in acts):
            raise SensorModelError("", f"a sensor model has 6 ActuatorSensor (3 legs x 2), got {acts!r}")
        object.__setattr__(self, "actuators", acts)

    @classmethod
    def identity(cls) -> SensorModel:
        """The ideal sensors: no term at all."""
        return _IDENTITY

    @property
    def is_identity(self) -> bool:
        """``True`` when every coefficient is zero: readings are the true values, bit for bit."""
        return all(a.is_zero for a in self.actuators)

    @property
    def has_terms(self) -> bool:
        """``True`` when some actuator has a term (even with zero coefficients)."""
        return any(a.size for a in self.actuators)

    def actuator(self, leg: int, joint: int) -> ActuatorSensor:
        """The model of actuator ``joint`` (0 radial, 1 tangential) of leg ``leg`` (0, 1, 2)."""
        return self.actuators[2 * leg + joint]

    # -- the parameter vector of the calibration ---------------------------------------
    @property
    def size(self) -> int:
        """Total number of coefficients."""
        return sum(a.size for a in self.actuators)

    def names(self, leg_names: Sequence[str] = ("A", "B", "C")) -> tuple[str, ...]:
        """Coefficient names ``A.sensor.radial.poly2``..., :attr:`coefficients` order."""
        return tuple(f"{n.split('.')[0]}.sensor.{n.split('.')[1]}.{c}"
                     for n, a in zip(_actuator_names(leg_names), self.actuators) for c in a.coefficient_names)

    @property
    def coefficients(self) -> NDArray:
        """Every actuator's coefficients, concatenated leg-major (size,) [m]."""
        return np.concatenate([a.coefficients for a in self.actuators]) if self.size else np.zeros(0)

    def with_coefficients(self, values: ArrayLike) -> SensorModel:
        """The same terms with other :attr:`coefficients` (size,) [m].

        Raises:
            SensorModelError: coefficients making a model non-invertible (slope error above 1/2).
        """
        v = finite_array("coefficients", values, (self.size,), f"({self.size},) [m]")
        out, k = [], 0
        for a in self.actuators:
            out.append(a.with_coefficients(v[k : k + a.size]))
            k += a.size
        return SensorModel(tuple(out))

    def zeroed(self) -> SensorModel:
        """The same terms, every coefficient zero."""
        return self.with_coefficients(np.zeros(self.size))

    def union(self, other: SensorModel) -> SensorModel:
        """Every term of either model, per actuator (coefficients and lengths of ``self``, else ``other``)."""
        out = []
        for a, b in zip(self.actuators, other.actuators):
            n = max(len(a.poly), len(b.poly))
            poly = (*a.poly, *(0.0,) * (n - len(a.poly)))
            length = a.length if a.poly else b.length
            periods, sin, cos = list(a.periods), list(a.sin), list(a.cos)
            for lam in b.periods:
                if lam not in periods:
                    periods.append(lam)
                    sin.append(0.0)
                    cos.append(0.0)
            out.append(ActuatorSensor(poly, length if n else 0.0, tuple(periods), tuple(sin), tuple(cos),
                                      a.name or b.name))
        return SensorModel(tuple(out))

    @property
    def structure(self) -> tuple[tuple[int, float, tuple[float, ...]], ...]:
        """Per actuator ``(len(poly), length, periods)``: models of one structure share a parameter layout."""
        return tuple((len(a.poly), a.length, a.periods) for a in self.actuators)

    # -- evaluation on arrays (..., 3, 2) ------------------------------------------------
    def _map(self, values: NDArray, fn: str) -> NDArray:
        out = np.array(values, dtype=float, copy=True)
        for i in range(3):
            for j in range(2):
                a = self.actuators[2 * i + j]
                if not a.is_zero:
                    out[..., i, j] = getattr(a, fn)(values[..., i, j])
        return out

    def true(self, readings: ArrayLike) -> NDArray:
        """True actuated values (..., 3, 2) [m] of readings (..., 3, 2) [m]: :math:`q = f(q_r)`."""
        return self._map(np.asarray(readings, dtype=float), "true")

    def readings(self, q: ArrayLike) -> NDArray:
        """Readings (..., 3, 2) [m] of true actuated values (..., 3, 2) [m]: :math:`q_r = f^{-1}(q)`.

        Raises:
            SensorInversionError: Newton did not reach :data:`INVERSE_TOL` (never for a valid model
                within :math:`|q_r| \\le L`).
        """
        return self._map(np.asarray(q, dtype=float), "reading")

    def derivative(self, readings: ArrayLike) -> NDArray:
        """:math:`f'` (..., 3, 2) [-] at readings (..., 3, 2) [m] (1 for an ideal sensor)."""
        r = np.asarray(readings, dtype=float)
        out = np.ones_like(r)
        for i in range(3):
            for j in range(2):
                a = self.actuators[2 * i + j]
                if not a.is_zero:
                    out[..., i, j] = a.derivative(r[..., i, j])
        return out

    def basis(self, readings: ArrayLike) -> list[NDArray]:
        """Per actuator (leg-major), :math:`\\partial f/\\partial` coefficients at readings: (..., size_a)."""
        r = np.asarray(readings, dtype=float)
        return [a.basis(r[..., i // 2, i % 2]) for i, a in enumerate(self.actuators)]


_IDENTITY = SensorModel()


# -- specifications (the calibrate command's --sensor-model) ---------------------------------
@dataclass(frozen=True)
class SensorSpec:
    """Terms to add to every actuator: ``poly:N`` (degrees 2..N) and ``periodic:PERIOD_MM``.

    Attributes:
        degree: Highest polynomial degree (0: none; else at least 2).
        periods: Periods of the periodic terms [m].
    """

    degree: int = 0
    periods: tuple[float, ...] = ()

    @classmethod
    def parse(cls, text: str | Sequence[str]) -> SensorSpec:
        """``"poly:3"``, ``"periodic:1.0"`` (period in mm), ``"none"``, or terms joined by ``+``
        (``"poly:3+periodic:1.0"``); a sequence of them is their union.

        Raises:
            SensorModelError: an unknown term, a degree below 2, a non-positive period.
        """
        parts = [text] if isinstance(text, str) else list(text)
        degree, periods = 0, []
        for part in parts:
            if not isinstance(part, str):
                raise SensorModelError("", f"a sensor model is a string like 'poly:3', got {part!r}", part)
            for term in part.split("+"):
                term = term.strip()
                kind, _, arg = term.partition(":")
                if kind == "none" and not arg:
                    continue
                try:
                    if kind == "poly":
                        n = int(arg)
                        if n < 2:
                            raise ValueError
                        degree = max(degree, n)
                        continue
                    if kind == "periodic":
                        p = float(arg)
                        if not (math.isfinite(p) and p > 0.0):
                            raise ValueError
                        if p * 1e-3 not in periods:
                            periods.append(p * 1e-3)
                        continue
                except ValueError:
                    pass
                raise SensorModelError(
                    "", f"unknown sensor term {term!r}; expected 'none', 'poly:N' (N >= 2: degrees 2..N) or "
                    "'periodic:PERIOD_MM' (a positive period in mm), joined by '+'", term)
        return cls(degree, tuple(periods))

    def __str__(self) -> str:
        terms = [f"poly:{self.degree}"] if self.degree else []
        terms += [f"periodic:{p * 1e3:g}" for p in self.periods]
        return "+".join(terms) or "none"

    @property
    def is_none(self) -> bool:
        """``True`` when no term is asked."""
        return not self.degree and not self.periods

    def template(self, lengths: ArrayLike, leg_names: Sequence[str] = ("A", "B", "C")) -> SensorModel:
        """A model with these terms on every actuator, coefficients zero; ``lengths`` (3, 2) [m] the ``L``."""
        L = finite_array("lengths", lengths, (3, 2), "(3, 2) [m]")
        n = max(0, self.degree - 1)
        z = (0.0,) * len(self.periods)
        return SensorModel(tuple(
            ActuatorSensor((0.0,) * n, float(L[i, j]) if n else 0.0, self.periods, z, z, name)
            for (i, j), name in zip(((i, j) for i in range(3) for j in range(2)), _actuator_names(leg_names))
        ))

    def nested(self) -> tuple[SensorSpec, ...]:
        """The nested models up to this one, for model selection: polynomial degrees 0, 2..N
        (cumulative), each with or without each periodic term (simplest first)."""
        degrees = [0, *range(2, self.degree + 1)]
        out = []
        for mask in range(2 ** len(self.periods)):
            per = tuple(p for b, p in enumerate(self.periods) if mask >> b & 1)
            out += [SensorSpec(d, per) for d in degrees]
        return tuple(sorted(set(out), key=lambda s: (max(0, s.degree - 1) + 2 * len(s.periods), str(s))))


# -- what the facade calls -------------------------------------------------------------------
def _values(name: str, value: ArrayLike, last: tuple[tuple[int, ...], ...], expected: str) -> NDArray:
    """``value`` as finite floats whose trailing shape is one of ``last`` (typed errors otherwise)."""
    from ._validate import real_array, within
    from .bounds import MAX_LENGTH
    from .exceptions import NonFiniteInputError, ShapeError

    a = real_array(name, value, expected)
    if not any(a.shape[a.ndim - len(t):] == t for t in last if a.ndim >= len(t)):
        raise ShapeError(name, expected, a.shape)
    if not np.isfinite(a).all():
        raise NonFiniteInputError(name, value)
    within(name, a, MAX_LENGTH, "m")  # before the polynomial (a huge reading overflows it)
    return np.array(a, dtype=float, copy=True)


def joints_from_readings(model: SensorModel, q_active: ArrayLike) -> ArrayLike:
    """DGM inputs: the true actuated values :math:`f(q_r)` of readings ``q_active`` ((..., 3, 2) or
    (..., 6), leg-major) [m], in the same shape.

    Returns ``q_active`` itself (the same object, unchecked: the caller's checks follow) for an
    ideal sensor model, so a robot without sensor model computes what it always did; else a new
    float array.

    Raises:
        ShapeError, ArgumentTypeError, NonFiniteInputError: not (..., 3, 2) or (..., 6) finite numbers.
    """
    if model.is_identity:
        return q_active
    a = _values("q_active", q_active, ((3, 2), (6,)), "(3, 2), (6,), (N, 3, 2) or (N, 6) [m]")
    shape = a.shape
    return model.true(a.reshape(*shape[:-1], 3, 2) if shape[-1:] == (6,) else a).reshape(shape)


def true_joints_of(model: SensorModel, q: ArrayLike) -> ArrayLike:
    """Joint values given with readings in the actuated columns ((..., 3, 3)) [m] -> the model's joints
    (actuated columns :math:`f(q_r)`, passive unchanged); ``q`` itself for an ideal sensor model.

    Raises:
        ShapeError, ArgumentTypeError, NonFiniteInputError: not (..., 3, 3) finite numbers.
    """
    if model.is_identity:
        return q
    a = _values("q", q, ((3, 3),), "(3, 3) or (N, 3, 3) [m]")
    a[..., :2] = model.true(a[..., :2])
    return a


def readings_from_joints(model: SensorModel, q: ArrayLike) -> ArrayLike:
    """IGM outputs: the model's joint values ``q`` ((..., 3, 3), or actuated (..., 3, 2)) [m] with the
    actuated columns turned into readings :math:`f^{-1}(q)`, the passive column unchanged.

    Returns ``q`` itself for an ideal sensor model; else a new float array.

    Raises:
        SensorInversionError: Newton did not reach :data:`INVERSE_TOL` (never within the travels).
    """
    if model.is_identity:
        return q
    a = np.array(q, dtype=float, copy=True)
    a[..., :2] = model.readings(a[..., :2])
    return a


def reading_rate_factors(model: SensorModel, q: ArrayLike) -> NDArray:
    r"""Reading rate per true rate, :math:`\dot q_r / \dot q = 1/f'(f^{-1}(q))`, (..., 6) leg-major.

    ``q``: joint values (..., 3, 3) [m] (or actuated (..., 3, 2)). The inverse kinematic Jacobian
    in readings is ``factors[..., :, None] * J`` (rows actuators); ones for an ideal sensor.
    """
    a = np.asarray(q, dtype=float)[..., :2]
    if model.is_identity:
        return np.ones((*a.shape[:-2], 6))
    return (1.0 / model.derivative(model.readings(a))).reshape(*a.shape[:-2], 6)


__all__ = [
    "ACTUATORS",
    "INVERSE_TOL",
    "MAX_SLOPE_ERROR",
    "ActuatorSensor",
    "SensorInversionError",
    "SensorModel",
    "SensorModelError",
    "SensorSpec",
    "joints_from_readings",
    "reading_rate_factors",
    "readings_from_joints",
    "true_joints_of",
]
