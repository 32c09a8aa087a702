"""The virtual controller's configuration without code: no file, the example file, bad files.

A configuration file (``SMARPOD_PIN_CONFIG``) sets the robot, the scene, the time scale and the
model code of each locator, and which locators exist; ``smarpod_pin.virtual.configure`` still
overrides it from Python, key by key. A bad file is answered with an error code and a message
naming the file, the key or line and what is wrong, printed once on stderr; nothing crashes.
"""

from __future__ import annotations

import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

import smarpod_pin.virtual as virtual
import smarpod_pin.virtual.smarpod as smarpod
from smarpod_pin import ConfigFileError, Geometry, GeometryFileError, Pose, Scene, SmarPod
from smarpod_pin.virtual import ENV_VAR, read_config
from smarpod_pin.virtual.smarpod import Error, ErrorCode

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
EXAMPLE = EXAMPLES / "virtual_controller.toml"


@pytest.fixture(autouse=True)
def _clean(monkeypatch):
    """No configuration file, no binding, no open handle before and after each test."""
    monkeypatch.delenv(ENV_VAR, raising=False)
    virtual.unconfigure()
    virtual.use_config(None)
    before = set(virtual.handles())
    yield
    for h in set(virtual.handles()) - before:
        smarpod.Close(h)
    virtual.unconfigure()
    virtual.use_config(None)


def _code(excinfo) -> ErrorCode:
    return ErrorCode(excinfo.value.code)


def _files(tmp_path: Path) -> Path:
    """The example's geometry and scene files copied into ``tmp_path / "data"``."""
    data = tmp_path / "data"
    data.mkdir()
    shutil.copy(EXAMPLES / "calibrated_geometry.toml", data / "robot.toml")
    shutil.copy(EXAMPLES / "sem_scene.toml", data / "scene.toml")
    return data


def _write(tmp_path: Path, text: str, name: str = "config.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# -- no configuration -----------------------------------------------------------------------------
def test_without_configuration_every_well_formed_locator_opens_the_nominal_robot():
    nominal = SmarPod.nominal()
    assert smarpod.FindSystems().splitlines() == ["sim:"]
    for loc in ("sim:", "usb:ix:0", "network:192.168.1.200:5000", "usb:id:3118167233"):
        h = smarpod.Open(10001, loc)
        dev = virtual.device(h)
        assert dev.robot.geometry.name == nominal.geometry.name and len(dev.scene) == 0
        assert virtual.clock(h).time_scale == 1.0  # real time
        assert smarpod.GetSystemLocator(h) == loc
    assert smarpod.Open(4242, "usb:ix:0") >= 0  # any model code
    assert virtual.current_config().path is None


# -- the example file -----------------------------------------------------------------------------
def test_the_example_file_loads_and_sets_each_locator(monkeypatch):
    cfg = read_config(EXAMPLE)
    assert cfg.listed == ("usb:ix:0", "sim:nominal")
    assert pickle.loads(pickle.dumps(cfg)).listed == cfg.listed  # a public object pickles
    monkeypatch.setenv(ENV_VAR, str(EXAMPLE))
    assert smarpod.FindSystems().splitlines() == ["usb:ix:0", "sim:nominal"]
    assert 10001 in smarpod.GetModels()

    calibrated = SmarPod.from_files(EXAMPLES / "calibrated_geometry.toml")
    scene = Scene.from_file(EXAMPLES / "sem_scene.toml")
    h = smarpod.Open(10001, "usb:ix:0")
    dev = virtual.device(h)
    assert dev.robot.geometry.name == "simulated bench robot, calibrated"
    assert dev.scene == scene and virtual.clock(h).time_scale == 1.0
    pose = Pose.from_mm_deg(x=0.3, z=-0.2, rz=1.5)
    np.testing.assert_array_equal(dev.robot.igm(pose), calibrated.igm(pose))  # the calibrated robot answers
    assert not np.array_equal(dev.robot.igm(pose), SmarPod.nominal().igm(pose))
    assert virtual.device(smarpod.Open(10001, "usb:ix:0")).robot is dev.robot  # built once, shared

    with pytest.raises(Error) as ei:
        smarpod.Open(1, "usb:ix:0")  # not its model code
    assert _code(ei) == ErrorCode.SYSTEM_CONFIGURATION

    h2 = smarpod.Open(1, "sim:nominal")  # any model code
    dev2 = virtual.device(h2)
    assert dev2.robot.geometry.name == Geometry.nominal().name and len(dev2.scene) == 0
    assert virtual.clock(h2).time_scale == 0.1

    for other in ("sim:", "usb:ix:1"):  # not listed: no such system
        with pytest.raises(Error) as ei:
            smarpod.Open(10001, other)
        assert _code(ei) == ErrorCode.NO_SYSTEMS_FOUND and "usb:ix:0" in ei.value.message
    with pytest.raises(Error) as ei:
        smarpod.ConfigureController(10001, "usb:ix:1")
    assert _code(ei) == ErrorCode.NO_SYSTEMS_FOUND
    with pytest.raises(Error) as ei:
        smarpod.Open(10001, "usb ix 0")  # not a locator at all
    assert _code(ei) == ErrorCode.INVALID_SYSTEM_LOCATOR


def test_model_names_follow_the_codes_open_takes(tmp_path, monkeypatch):
    path = _write(tmp_path, 'schema = 1\n[defaults]\nmodel = 10001\n[locators."usb:ix:0"]\n'
                            '[locators."usb:ix:1"]\nmodel = 10002\n')
    monkeypatch.setenv(ENV_VAR, str(path))
    assert smarpod.GetModels() == [10001, 10002, virtual.VIRTUAL_MODEL]
    assert "usb:ix:1" in smarpod.GetModelName(10002) and "115.25" in smarpod.GetModelName(10001)
    with pytest.raises(Error) as ei:
        smarpod.GetModelName(7)  # every locator wants its own code: 7 opens nothing
    assert _code(ei) == ErrorCode.HARDWARE_MODEL_UNKNOWN
    with pytest.raises(Error) as ei:
        smarpod.Open(7, "usb:ix:0")
    assert _code(ei) == ErrorCode.SYSTEM_CONFIGURATION


def test_paths_are_relative_to_the_file_and_defaults_merge_key_by_key(tmp_path, monkeypatch):
    _files(tmp_path)
    path = _write(tmp_path, 'schema = 1\n[defaults]\ngeometry = "data/robot.toml"\ntime_scale = 0.5\n'
                            '[locators."usb:ix:0"]\nscene = "data/scene.toml"\n[locators."usb:ix:1"]\n'
                            'time_scale = 0\n')
    monkeypatch.chdir(EXAMPLES.parent / "docs")  # any folder but the file's
    monkeypatch.setenv(ENV_VAR, str(path))
    a, b = smarpod.Open(1, "usb:ix:0"), smarpod.Open(1, "usb:ix:1")
    assert virtual.device(a).robot.geometry.name == "simulated bench robot, calibrated"
    assert len(virtual.device(a).scene) == 4 and virtual.clock(a).time_scale == 0.5
    assert virtual.device(b).robot.geometry.name == "simulated bench robot, calibrated"
    assert len(virtual.device(b).scene) == 0 and virtual.clock(b).time_scale == 0.0


def test_python_configuration_overrides_the_file_key_by_key(tmp_path, monkeypatch, robot):
    monkeypatch.setenv(ENV_VAR, str(EXAMPLE))
    virtual.configure("usb:ix:0", time_scale=0)  # the file's robot and scene stay
    h = smarpod.Open(10001, "usb:ix:0")
    assert virtual.device(h).robot.geometry.name == "simulated bench robot, calibrated"
    assert len(virtual.device(h).scene) == 4 and virtual.clock(h).time_scale == 0.0

    virtual.configure("usb:ix:0", scene=Scene())  # the file's robot, without its scene
    h = smarpod.Open(10001, "usb:ix:0")
    assert virtual.device(h).robot.geometry.name == "simulated bench robot, calibrated"
    assert len(virtual.device(h).scene) == 0 and virtual.clock(h).time_scale == 1.0

    virtual.configure("usb:ix:0", robot=robot, model=5)  # a robot given: with its own (empty) scene
    h = smarpod.Open(5, "usb:ix:0")
    assert virtual.device(h).robot is robot

    virtual.configure("usb:ix:7")  # not in the file: it exists now, listed after the file's
    assert smarpod.FindSystems().splitlines() == ["usb:ix:0", "sim:nominal", "usb:ix:7"]
    h = smarpod.Open(10001, "usb:ix:7")  # the file's defaults
    assert len(virtual.device(h).scene) == 4
    virtual.unconfigure()
    with pytest.raises(Error) as ei:
        smarpod.Open(10001, "usb:ix:7")
    assert _code(ei) == ErrorCode.NO_SYSTEMS_FOUND


def test_use_config_overrides_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(ENV_VAR, str(EXAMPLE))
    other = _write(tmp_path, 'schema = 1\n[locators."usb:ix:3"]\n')
    cfg = virtual.use_config(other)
    assert cfg.listed == ("usb:ix:3",) and smarpod.FindSystems() == "usb:ix:3"
    virtual.use_config(None)
    assert smarpod.FindSystems().splitlines() == ["usb:ix:0", "sim:nominal"]
    with pytest.raises(ConfigFileError):
        virtual.use_config(tmp_path / "missing.toml")  # a typed error; nothing changes
    assert smarpod.FindSystems().splitlines() == ["usb:ix:0", "sim:nominal"]


# -- bad files ------------------------------------------------------------------------------------
BAD = [
    ("schema = 1\n[defaults]\ntimescale = 1.0\n", "defaults.timescale",
     "unknown key 'timescale' (did you mean 'time_scale'?); expected one of: geometry, scene, time_scale, "
     "model"),
    ("schema = 1\nlocator = 3\n", "locator", "expected one of: schema, defaults, locators"),
    ("[defaults]\n", "schema", "expected schema = 1"),
    ("schema = 2\n", "schema", "expected schema = 1"),
    ("schema = 1\n[defaults]\ntime_scale = true\n", "defaults.time_scale", "must be a number"),
    ("schema = 1\n[defaults]\ntime_scale = -1.0\n", "defaults.time_scale", "must be in [0, 1000]"),
    ("schema = 1\n[defaults]\ntime_scale = inf\n", "defaults.time_scale", "must be in [0, 1000]"),
    ("schema = 1\n[defaults]\nmodel = 10001.0\n", "defaults.model", "must be an integer model code"),
    ("schema = 1\n[defaults]\nmodel = -1\n", "defaults.model", "must be in [0, 4294967295]"),
    ("schema = 1\n[defaults]\ngeometry = 3\n", "defaults.geometry", "must be a file path"),
    ("schema = 1\n[defaults]\ngeometry = \"missing.toml\"\n", "defaults.geometry", "missing.toml"),
    ('schema = 1\n[locators."usb:ix:0"]\nscene = "data/robot.toml"\n', 'locators."usb:ix:0".scene',
     "bad scene file"),
    ('schema = 1\n[locators."usb:ix:0"]\ngeometry = "data/scene.toml"\n', 'locators."usb:ix:0".geometry',
     "bad geometry file"),
    ('schema = 1\n[locators."usb ix"]\n', 'locators."usb ix"', "is not a locator"),
    ("schema = 1\n[locators]\n", "locators", "lists no locator"),
    ("schema = 1\nlocators = [\"usb:ix:0\"]\n", "locators", "must be a table of locator tables"),
    ("schema = 1\ndefaults = 3\n", "defaults", "must be a table [defaults]"),
    ('schema = 1\n[locators]\n"usb:ix:0" = 3\n', 'locators."usb:ix:0"', 'must be a table'),
    ("schema = 1\n[defaults\n", "", "line 2"),  # a TOML syntax error: the line
    ("schema = 1\n[defaults]\nmodel = 1\nmodel = 2\n", "", "line 4"),
]


@pytest.mark.parametrize(("text", "key", "reason"), BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_a_bad_file_names_the_file_the_key_and_what_is_wrong(tmp_path, text, key, reason):
    _files(tmp_path)
    path = _write(tmp_path, text)
    with pytest.raises(ConfigFileError) as ei:
        read_config(path)
    err = ei.value
    assert isinstance(err, GeometryFileError) and err.path == str(path) and err.key == key
    assert reason in err.reason, err.reason


def test_not_utf8_and_missing_files(tmp_path):
    path = tmp_path / "config.toml"
    path.write_bytes(b"schema = 1\n# caf\xe9\n")
    with pytest.raises(ConfigFileError, match=r"not UTF-8.*line 2"):
        read_config(path)
    with pytest.raises(ConfigFileError, match="cannot read configuration file"):
        read_config(tmp_path / "absent.toml")


def test_a_nested_geometry_error_names_both_files(tmp_path):
    data = _files(tmp_path)
    text = (data / "robot.toml").read_text().replace("[assembly]", "[assembly]\nbogus = 1", 1)
    (data / "robot.toml").write_text(text)
    path = _write(tmp_path, 'schema = 1\n[defaults]\ngeometry = "data/robot.toml"\n')
    with pytest.raises(ConfigFileError) as ei:
        read_config(path)
    message = str(ei.value)
    assert str(path) in message and "defaults.geometry" in message
    assert "robot.toml" in message and "assembly.bogus" in message


def test_a_bad_file_is_an_error_code_printed_once_never_a_crash(tmp_path, monkeypatch, capfd):
    path = _write(tmp_path, "schema = 1\n[defaults]\ntime_scale = -2\n")
    monkeypatch.setenv(ENV_VAR, str(path))
    for _ in range(3):
        for call, args in ((smarpod.Open, (10001, "usb:ix:0")), (smarpod.FindSystems, ()),
                           (smarpod.GetModels, ()), (smarpod.ConfigureController, (1, "usb:ix:0"))):
            with pytest.raises(Error) as ei:
                call(*args)
            assert _code(ei) == ErrorCode.SYSTEM_CONFIGURATION, call
            assert str(path) in ei.value.message and "defaults.time_scale" in ei.value.message
    err = capfd.readouterr().err
    assert err.count("defaults.time_scale") == 1 and str(path) in err  # printed once
    assert "defaults.time_scale" in virtual.config_error()
    assert not virtual.handles()

    path.write_text("schema = 1\n[defaults]\ntime_scale = 0\n")  # fixed: read again while it was bad
    h = smarpod.Open(10001, "usb:ix:0")
    assert virtual.clock(h).time_scale == 0.0 and virtual.config_error() == ""
    assert capfd.readouterr().err == ""


def test_a_scene_body_with_a_robot_name_is_refused_with_the_file(tmp_path):
    _write(tmp_path, 'schema = 1\n[[body]]\nname = "base_plate"\nframe = "base"\nshape = "sphere"\n'
                     'radius_mm = 1.0\nxyz_mm = [0.0, 0.0, 80.0]\n', "clash.toml")
    path = _write(tmp_path, 'schema = 1\n[defaults]\nscene = "clash.toml"\n')
    with pytest.raises(ConfigFileError, match=r"defaults\.scene.*clash\.toml.*base_plate"):
        read_config(path)


def test_a_robot_that_cannot_be_built_is_an_error_code_at_open(tmp_path, monkeypatch):
    """Every file check passed, yet the build fails (here: made to): Open answers, nothing escapes."""
    import smarpod_pin.virtual.registry as registry

    _files(tmp_path)
    path = _write(tmp_path, 'schema = 1\n[defaults]\ngeometry = "data/robot.toml"\n'
                            'scene = "data/scene.toml"\n')
    monkeypatch.setenv(ENV_VAR, str(path))

    def fails(*args, **kwargs):
        raise RuntimeError("the assembly did not close")

    monkeypatch.setattr(registry, "SmarPod", fails)
    with pytest.raises(Error) as ei:
        smarpod.Open(10001, "usb:ix:0")
    assert _code(ei) == ErrorCode.SYSTEM_CONFIGURATION and not virtual.handles()
    message = ei.value.message
    assert str(path) in message and "defaults.geometry and defaults.scene" in message
    assert "RuntimeError: the assembly did not close" in message
