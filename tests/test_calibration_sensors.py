"""Sensor models: the map reading -> true value, its exact inverse, its storage in the geometry file,
and the functions the facade calls to apply it to the IGM's outputs and the DGM's inputs.

Tolerances: the inverse stops when Newton's step is at most INVERSE_TOL = 1e-15 m; with
f' >= 1/2 (a valid model's slope error D <= 1/2 over |q_r| <= L) the remaining error in the
reading is at most 2 * INVERSE_TOL plus the rounding of f (eps |q| < 2e-18 m here). Central
differences of f at step h: truncation h^2 M3 / 6 (M3 the bound of the third derivative
computed from the coefficients) plus rounding 2 eps max|q| / h; in the coefficients f is
linear (rounding only).
"""

from __future__ import annotations

import numpy as np
import pytest

from smarpod_pin import Geometry, GeometryFileError, SmarPod
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.sensors import (
    INVERSE_TOL,
    ActuatorSensor,
    SensorModel,
    SensorModelError,
    SensorSpec,
    joints_from_readings,
    reading_rate_factors,
    readings_from_joints,
)

L = 6e-3


def _sensor(seed: int, scale: float = 1.0) -> ActuatorSensor:
    rng = np.random.default_rng(seed)
    return ActuatorSensor(tuple(rng.normal(0, 3e-6, 2) * scale), L, (1e-3, 0.37e-3),
                          tuple(rng.normal(0, 2e-6, 2) * scale), tuple(rng.normal(0, 2e-6, 2) * scale))


def test_inverse_derivative_and_basis():
    q = np.linspace(-2 * L, 2 * L, 401)
    for seed, scale in ((0, 1.0), (1, 1.0), (2, 3.0)):
        a = _sensor(seed, scale)
        assert a.slope_error <= 0.5
        r = a.reading(q)
        assert np.abs(a.true(r) - q).max() <= INVERSE_TOL
        assert np.abs(a.reading(a.true(q)) - q).max() <= 2 * INVERSE_TOL + 2e-18
        # M3 = sum_k k(k-1)(k-2) |c_k| |q|^(k-3) / L^k + sum_j w_j^3 sqrt(a_j^2 + b_j^2), |q| <= 2 L
        m3 = sum(k * (k - 1) * (k - 2) * abs(c) * (2 * L) ** (k - 3) / L**k for k, c in enumerate(a.poly, 2))
        m3 += sum((2 * np.pi / lam) ** 3 * np.hypot(s, c) for lam, s, c in zip(a.periods, a.sin, a.cos))
        h = 1e-8
        fd = (a.true(q + h) - a.true(q - h)) / (2 * h)
        tol = h**2 * m3 / 6 + 2 * np.finfo(float).eps * 2 * L / h
        np.testing.assert_allclose(a.derivative(q), fd, rtol=0, atol=tol)
        c = a.coefficients
        B = a.basis(q)
        for k in range(a.size):
            e = np.zeros(a.size)
            e[k] = 1e-7
            fdk = (a.with_coefficients(c + e).true(q) - a.with_coefficients(c - e).true(q)) / 2e-7
            np.testing.assert_allclose(B[:, k], fdk, rtol=0, atol=1e-9)  # linear in c: rounding only
    assert a.coefficient_names == ("poly2", "poly3", "periodic1.sin", "periodic1.cos", "periodic2.sin",
                                   "periodic2.cos")
    ideal = ActuatorSensor()
    assert ideal.is_zero and ideal.size == 0 and np.array_equal(ideal.true(q), q)


def test_invalid_models_are_refused():
    with pytest.raises(SensorModelError, match=r"slope error D = .* > 0.5") as exc:
        ActuatorSensor((), 0.0, (1e-3,), (1e-4,), (0.0,), name="A.radial")
    assert exc.value.actuator == "A.radial" and exc.value.value > 0.5
    with pytest.raises(SensorModelError, match="length L must be positive"):
        ActuatorSensor((1e-6,), 0.0)
    with pytest.raises(SensorModelError, match="2 periods need 2 sine"):
        ActuatorSensor((), 0.0, (1e-3, 2e-3), (0.0,), (0.0, 0.0))
    with pytest.raises(SensorModelError, match="distinct"):
        ActuatorSensor((), 0.0, (1e-3, 1e-3), (0.0, 0.0), (0.0, 0.0))
    with pytest.raises(SensorModelError, match="unknown sensor term 'poly:1'"):
        SensorSpec.parse("poly:1")
    with pytest.raises(SensorModelError, match="unknown sensor term 'perodic:1'"):
        SensorSpec.parse("poly:3+perodic:1")


def test_specifications_and_their_nested_models():
    s = SensorSpec.parse(["poly:3", "periodic:1.0", "periodic:0.5+poly:2"])
    assert s.degree == 3 and s.periods == (1e-3, 0.5e-3) and str(s) == "poly:3+periodic:1+periodic:0.5"
    assert SensorSpec.parse("none").is_none
    nested = [str(n) for n in SensorSpec.parse("poly:3+periodic:1").nested()]
    # simplest first (coefficients per actuator: 0, 1, 2, 2, 3, 4)
    assert nested == ["none", "poly:2", "periodic:1", "poly:3", "poly:2+periodic:1", "poly:3+periodic:1"]
    tpl = s.template(np.full((3, 2), L))
    assert tpl.size == 6 * (2 + 4) and tpl.names()[:3] == (
        "A.sensor.radial.poly2", "A.sensor.radial.poly3", "A.sensor.radial.periodic1.sin")
    assert tpl.is_identity and tpl.has_terms


def _model() -> SensorModel:
    return SensorModel(tuple(_sensor(s) for s in range(6)))


def test_geometry_file_round_trip_is_exact(tmp_path):
    g = syn.perturbed_geometry(Geometry.nominal(), 2).with_sensors(_model())
    path = tmp_path / "g.toml"
    path.write_text(g.to_toml())
    back = Geometry.from_file(path)
    assert back.sensors == g.sensors and back.deviations == g.deviations
    for a, b in zip(back.sensors.actuators, g.sensors.actuators):
        assert a.coefficients.tobytes() == b.coefficients.tobytes() and a.length == b.length
    assert back.to_toml() == g.to_toml()
    assert "[sensors.B]" in g.to_toml() and "radial_periods" in g.to_toml()
    assert Geometry.nominal().sensors.is_identity and "[sensors" not in Geometry.nominal().to_toml()


@pytest.mark.parametrize(("text", "key", "needle"), [
    ('radial_poly = { value = [1e-6], unit = "m" }\n', "sensors.A.radial_poly_length",
     "radial_poly needs radial_poly_length"),
    ('radial_periods = { value = [1.0], unit = "mm" }\nradial_sin = { value = [1.0], unit = "um" }\n',
     "sensors.A.radial_cos", "come together"),
    ('radial_periods = { value = [1.0], unit = "mm" }\nradial_sin = { value = [1.0], unit = "um" }\n'
     'radial_cos = { value = [1.0, 2.0], unit = "um" }\n', "sensors.A", "1 periods need 1 sine and 1 cosine"),
    ('radial_periods = { value = [0.01], unit = "mm" }\nradial_sin = { value = [1.0], unit = "um" }\n'
     'radial_cos = { value = [0.0], unit = "um" }\n', "sensors.A", "slope error"),
    ('radial_poly = { value = [], unit = "m" }\n', "sensors.A.radial_poly", "non-empty list"),
    ('radial_pol = { value = [1e-6], unit = "m" }\n', "sensors.A.radial_pol", "did you mean 'radial_poly'"),
    ('radial_poly = { value = [1e-6], unit = "deg" }\nradial_poly_length = { value = 6, unit = "mm" }\n',
     "sensors.A.radial_poly", "unit must be one of"),
])
def test_malformed_sensor_sections_are_refused(tmp_path, text, key, needle):
    from smarpod_pin import resources

    path = tmp_path / "g.toml"
    path.write_text(resources.nominal_geometry_path().read_text() + "\n[sensors.A]\n" + text)
    with pytest.raises(GeometryFileError) as exc:
        Geometry.from_file(path)
    assert exc.value.key == key and needle in str(exc.value), str(exc.value)


def test_what_the_facade_calls():
    """IGM outputs become readings, DGM inputs become true values; nothing changes without a model."""
    robot = SmarPod(syn.perturbed_geometry(Geometry.nominal(), 4))
    P = syn.random_poses(robot, 30, 5)
    Q = robot.igm_batch(P)
    ideal = robot.geometry.sensors
    assert readings_from_joints(ideal, Q) is Q and joints_from_readings(ideal, Q[:, :, :2]) is not None
    qa = Q[0, :, :2]
    assert joints_from_readings(ideal, qa) is qa
    np.testing.assert_array_equal(reading_rate_factors(ideal, Q), np.ones((30, 6)))
    model = _model()
    R = readings_from_joints(model, Q)  # what the wrapped igm_batch returns
    np.testing.assert_array_equal(R[:, :, 2], Q[:, :, 2])
    assert np.abs(R[:, :, :2] - Q[:, :, :2]).max() > 1e-6  # micrometres of sensor error
    back = joints_from_readings(model, R[:, :, :2])  # what the wrapped dgm_batch solves with
    assert np.abs(back - Q[:, :, :2]).max() <= 2 * INVERSE_TOL + 2e-18
    flat = joints_from_readings(model, R[:, :, :2].reshape(30, 6))
    np.testing.assert_array_equal(flat, back.reshape(30, 6))
    # the DGM of the true values is the pose (the DGM stops at 1e-15 m: 1e-12 in the pose)
    res = robot.dgm_batch(back, check_travel=False)
    np.testing.assert_allclose(res.poses, P, atol=1e-12)
    # the Jacobian's rows in readings: d q_r / d q = 1 / f'(q_r), against central differences
    fac = reading_rate_factors(model, Q)
    h = 1e-9
    fd = (model.readings(Q[:, :, :2] + h) - model.readings(Q[:, :, :2] - h)).reshape(30, 6) / (2 * h)
    np.testing.assert_allclose(fac, fd, rtol=0, atol=1e-6)  # rounding 2 INVERSE_TOL / 2h
