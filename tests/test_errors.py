"""Bad input raises typed errors whose messages name the value, the limit and the unit."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from smarpod_pin import (
    GeometryFileError,
    LimitError,
    NonFiniteInputError,
    Pose,
    ShapeError,
    SmarPod,
    SmarPodError,
    UnknownOptionError,
)
from smarpod_pin.resources import nominal_geometry_path


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_pose(bad):
    with pytest.raises(NonFiniteInputError) as exc:
        Pose(x=0.0, rz=bad)
    assert exc.value.name == "rz" and "finite" in str(exc.value)
    assert isinstance(exc.value, SmarPodError) and isinstance(exc.value, ValueError)


def test_non_finite_batch(robot):
    P = np.zeros((4, 6))
    P[2, 3] = math.nan
    with pytest.raises(NonFiniteInputError, match=r"poses\[2, 3\]"):
        robot.igm_batch(P)


@pytest.mark.parametrize("shape", [(6,), (3, 5), (2, 3, 6)])
def test_wrong_shape_batch(robot, shape):
    with pytest.raises(ShapeError) as exc:
        robot.igm_batch(np.zeros(shape))
    assert exc.value.actual == shape and "(N, 6)" in str(exc.value)


def test_unknown_convention():
    with pytest.raises(UnknownOptionError) as exc:
        Pose(convention="zyx")
    assert exc.value.value == "zyx" and "thesis" in exc.value.valid


def test_unknown_pivot_mode(robot):
    with pytest.raises(UnknownOptionError, match="pivot_mode"):
        Pose(pivot_mode="moving")
    with pytest.raises(UnknownOptionError, match="convention"):
        robot.igm_batch(np.zeros((1, 6)), convention="euler")


def test_igm_takes_a_pose(robot):
    with pytest.raises(SmarPodError, match="Pose"):
        robot.igm(np.zeros(6))


def test_strict_igm_names_every_violated_limit(robot):
    pose = Pose.from_mm_deg(z=-4.0)  # radial -6.93 mm on every leg: beyond -6 mm
    assert len(robot.check_limits(robot.igm(pose))) == 3
    with pytest.raises(LimitError) as exc:
        robot.igm(pose, strict=True)
    v = exc.value.violations
    assert [x.leg for x in v] == ["A", "B", "C"]
    assert all(x.joint == "radial" and x.side == "lower" and x.unit == "m" for x in v)
    assert all(x.limit == -0.006 and x.value < -0.006 for x in v)
    assert "leg A radial" in str(exc.value) and "-0.006 m" in str(exc.value)


def test_tilt_limit(robot):
    viol = robot.check_limits(np.zeros((3, 3)), pose=Pose.from_mm_deg(rx=31.0))
    assert [(x.joint, x.unit) for x in viol] == [("rotule_tilt", "rad")]
    assert viol[0].limit == pytest.approx(math.radians(30.0))
    assert robot.check_limits(np.zeros((3, 3)), pose=Pose.from_mm_deg(rz=60.0)) == []


def _write(tmp_path, text):
    p = tmp_path / "geom.toml"
    p.write_text(text)
    return p


def test_malformed_geometry_files(tmp_path):
    good = nominal_geometry_path().read_text()
    cases = {
        "not valid TOML": good + "\n[oops\n",
        "missing key": good.replace("home_height =", "# home_height ="),
        "unit must be one of": good.replace('value = 15.96, unit = "mm"', 'value = 15.96, unit = "furlong"'),
        "outside its plausible range": good.replace("value = 15.96", "value = -15.96"),
        "list of 3 numbers": good.replace("[30.0, 150.0, 270.0]", "[30.0, 150.0]"),
        "must be numeric": good.replace("value = 16.71", 'value = "high"'),
        "must be a number": good.replace("value = 16.71", "value = [16.71, 1.0]"),
        "must be finite": good.replace("value = 16.71", "value = nan"),
        "schema": good.replace("schema = 2", "schema = 7"),
        "3 distinct": good.replace('["A", "B", "C"]', '["A", "A", "C"]'),
    }
    for needle, text in cases.items():
        with pytest.raises(GeometryFileError, match=needle) as exc:
            SmarPod.from_files(_write(tmp_path, text))
        assert exc.value.path.endswith("geom.toml")
    with pytest.raises(GeometryFileError, match="cannot read"):
        SmarPod.from_files(tmp_path / "absent.toml")


def test_malformed_urdf(tmp_path):
    from smarpod_pin.resources import leg_urdf_path

    good = leg_urdf_path().read_text()
    cases = {
        "does not parse": "<robot name='x'><link></robot>",
        "joint chain": good.replace('name="tangential"', 'name="tangent"'),
        "must be prismatic": good.replace('name="radial" type="prismatic"', 'name="radial" type="revolute"'),
        "missing link 'rotule'": good.replace('link="rotule"', 'link="ball"').replace(
            'link name="rotule"', 'link name="ball"'),
    }
    for needle, text in cases.items():
        p = tmp_path / "leg.urdf"
        p.write_text(text)
        with pytest.raises(GeometryFileError, match=needle):
            SmarPod.from_files(nominal_geometry_path(), urdf=p)
    with pytest.raises(GeometryFileError, match="not found"):
        SmarPod.from_files(nominal_geometry_path(), urdf=tmp_path / "none.urdf")


# -- every error pickles ---------------------------------------------------------------------------
def _all_error_classes() -> list[type]:
    """Every subclass of SmarPodError defined in the package (all its modules imported)."""
    import importlib
    import pkgutil

    import smarpod_pin

    for info in pkgutil.walk_packages(smarpod_pin.__path__, "smarpod_pin."):
        if not info.name.endswith("__main__"):  # runs the command line
            importlib.import_module(info.name)
    found, todo = [], [SmarPodError]
    while todo:
        cls = todo.pop()
        found.append(cls)
        todo += cls.__subclasses__()
    return sorted({c for c in found if c.__module__.startswith("smarpod_pin")}, key=lambda c: c.__qualname__)


def _example(cls: type) -> SmarPodError:
    """An instance of ``cls`` built with plausible values for its constructor's arguments."""
    import inspect

    from smarpod_pin import NoFeasibleAssemblyError

    if cls is NoFeasibleAssemblyError:  # takes the DGM's results
        robot = SmarPod.nominal()
        q = robot.igm(Pose.from_mm_deg(z=-1.0))[:, :2]
        return cls(q, robot.dgm_all(q))

    params = [p for p in list(inspect.signature(cls.__init__).parameters.values())[1:]
              if p.default is p.empty and p.kind is p.POSITIONAL_OR_KEYWORD]
    for value in ("x", 1.0, [1.0], np.zeros((3, 3))):
        try:
            return cls(*[value] * len(params))
        except Exception:
            continue
    signature = inspect.signature(cls.__init__)
    raise AssertionError(f"add a way to build {cls.__qualname__}{signature} to this test")


def _same(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b, equal_nan=True)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if dataclasses.is_dataclass(a) and type(a) is type(b):  # results holding arrays
        return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    return a == b or (isinstance(a, float) and math.isnan(a) and isinstance(b, float) and math.isnan(b))


@pytest.mark.parametrize("cls", _all_error_classes(), ids=lambda c: c.__qualname__)
def test_every_error_pickles_with_its_message_and_values(cls):
    """An error raised in a worker process (ProcessPoolExecutor, Dask) reaches the caller whole."""
    import pickle

    error = _example(cls)
    again = pickle.loads(pickle.dumps(error))
    assert type(again) is cls and str(again) == str(error) and again.args == error.args
    assert _same(vars(again), vars(error))
