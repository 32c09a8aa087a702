"""Measurement files: round trip, and malformed files rejected naming file, field and value."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from smarpod_pin import Geometry, InvalidInputError, SmarPod
from smarpod_pin.calibration import MeasurementSet, load_measurements, save_measurements
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.measurements import PoseMeasurements
from smarpod_pin.exceptions import MeasurementFileError


@pytest.fixture(scope="module")
def mset():
    robot = SmarPod(syn.perturbed_geometry(Geometry.nominal(), 3))
    P = syn.random_poses(robot, 5, 1)
    rng = np.random.default_rng(2)
    T = rng.uniform(-5e-3, 5e-3, (5, 3))
    bar = syn.simulate_distances(robot, P, T, np.tile([0.0, 0.0, -0.02], (5, 1)), seed=3)
    trk = syn.simulate_distances(robot, P, T, T, poses_b=P[::-1], seed=4)
    dist = MeasurementSet(distances=bar).merged(MeasurementSet(distances=trk)).distances
    return MeasurementSet(
        poses=syn.simulate_poses(robot, P, seed=5),
        joint_displacements=syn.simulate_joint_displacements(robot, *syn.interferometer_rows(P[:2]), seed=6),
        distances=dist,
    )


def _same(a, b):
    for f in a.__dataclass_fields__:
        x, y = getattr(a, f), getattr(b, f)
        if isinstance(x, np.ndarray):  # mm/deg in the file, converted exactly: bit for bit
            np.testing.assert_array_equal(x, y)
        else:
            assert x == y


def test_round_trip(mset, tmp_path):
    p = save_measurements(tmp_path / "m.json", mset)
    back = load_measurements(p)
    for a, b in zip(mset.blocks(), back.blocks()):
        _same(a, b)
    assert back.source == str(p)
    assert len(back) == len(mset) == 5 + 10 + 10


def _write(tmp_path, data, name="bad.json"):
    p = tmp_path / name
    p.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return p


@pytest.fixture()
def good(mset):
    from smarpod_pin.calibration.measurements import to_json

    return json.loads(to_json(mset))


def _edit(doc, path, value=None, delete=False):
    d = copy.deepcopy(doc)
    obj = d
    for k in path[:-1]:
        obj = obj[k]
    if delete:
        del obj[path[-1]]
    else:
        obj[path[-1]] = value
    return d


@pytest.mark.parametrize(
    ("path", "value", "field", "needle"),
    [
        (("format",), "other", "format", "must be 'smarpod-pin calibration measurements'"),
        (("schema",), 2, "schema", "must be 1"),
        (("convention",), "zyx", "convention", "thesis, smaract"),
        (("poses", "rows", 1, "q_active_mm", 2), "abc", "poses.rows[1].q_active_mm[2]", '"abc"'),
        (("poses", "rows", 0, "q_active_mm"), [0, 0, 0], "poses.rows[0].q_active_mm", "list of 6 numbers"),
        (("poses", "rows", 3, "pose_mm_deg", 5), None, "poses.rows[3].pose_mm_deg[5]",
         "finite number, got null"),
        (("poses", "sigma_translation_um"), -1.0, "poses.sigma_translation_um", "positive, got -1.0"),
        (("poses", "rows", 2, "sigma_rotation_urad"), 0, "poses.rows[2].sigma_rotation_urad",
         "positive, got 0"),
        (("poses", "rows", 2, "pose_mm"), [0] * 6, "poses.rows[2].pose_mm", "unknown field 'pose_mm'"),
        (("joint_displacements", "rows", 1, "joint"), "A.rotule", "joint_displacements.rows[1].joint",
         '"A.rotule"'),
        (("joint_displacements", "rows", 0, "displacement_mm"), True,
         "joint_displacements.rows[0].displacement_mm",
         "finite number, got true"),
        (("distances", "rows", 4, "distance_mm"), -2.0, "distances.rows[4].distance_mm",
         "positive, got -2.0"),
        (("distances", "rows", 0, "b"), {"base_point_mm": [0, 0]}, "distances.rows[0].b.base_point_mm",
         "list of 3 numbers"),
        (("distances", "rows"), {"a": 1}, "distances.rows", "list of rows"),
    ],
)
def test_malformed_fields_are_named(good, tmp_path, path, value, field, needle):
    p = _write(tmp_path, _edit(good, path, value))
    with pytest.raises(MeasurementFileError) as exc:
        load_measurements(p)
    e = exc.value
    assert e.path == str(p) and e.field == field
    msg = str(e)
    assert msg.startswith(f"{p}: {field}: ") and needle in msg


@pytest.mark.parametrize(
    ("path", "field"),
    [(("poses", "rows", 0, "pose_mm_deg"), "poses.rows[0].pose_mm_deg"),
     (("poses", "sigma_actuator_nm"), "poses.sigma_actuator_nm"),
     (("convention",), "convention")],
)
def test_missing_fields_are_named(good, tmp_path, path, field):
    p = _write(tmp_path, _edit(good, path, delete=True))
    with pytest.raises(MeasurementFileError, match="missing field") as exc:
        load_measurements(p)
    assert exc.value.field == field


def test_syntax_errors_give_line_and_column(good, tmp_path):
    text = json.dumps(good, indent=1).splitlines()
    text[3] = text[3].rstrip(",")  # drop a comma on line 4
    p = _write(tmp_path, "\n".join(text))
    with pytest.raises(MeasurementFileError, match=r"line \d+, column \d+: not valid JSON"):
        load_measurements(p)
    p = _write(tmp_path, '{"format": NaN}')
    with pytest.raises(MeasurementFileError, match="NaN is not a number"):
        load_measurements(p)


def test_other_file_errors(good, tmp_path):
    with pytest.raises(MeasurementFileError, match="cannot read file"):
        load_measurements(tmp_path / "missing.json")
    empty = {k: good[k] for k in ("format", "schema", "convention")}
    with pytest.raises(MeasurementFileError, match="no measurement rows"):
        load_measurements(_write(tmp_path, empty))
    both_base = _edit(good, ("distances", "rows", 0, "a"), {"base_point_mm": [1, 2, 3]})
    both_base["distances"]["rows"][0]["b"] = {"base_point_mm": [0, 0, 0]}
    with pytest.raises(MeasurementFileError, match="both ends are base points"):
        load_measurements(_write(tmp_path, both_base))
    with pytest.raises(MeasurementFileError, match="must be an object"):
        load_measurements(_write(tmp_path, [1, 2]))


def test_base_point_first_is_swapped(good, tmp_path):
    d = copy.deepcopy(good)
    row = d["distances"]["rows"][0]
    row["a"], row["b"] = row["b"], row["a"]
    back = load_measurements(_write(tmp_path, d))
    ref = load_measurements(_write(tmp_path, good, "good.json"))
    np.testing.assert_array_equal(back.distances.point_a, ref.distances.point_a)
    assert not back.distances.b_on_platform[0]


def test_containers_validate():
    with pytest.raises(InvalidInputError, match="q_active"):
        PoseMeasurements(np.zeros((2, 6)), np.zeros((2, 6)), 1e-6, 1e-5, 1e-9)
    with pytest.raises(InvalidInputError, match=r"sigma_rotation\[1\] must be positive"):
        PoseMeasurements(np.zeros((2, 3, 2)), np.zeros((2, 6)), 1e-6, np.array([1e-5, -1.0]), 1e-9)
    with pytest.raises(InvalidInputError, match="poses"):
        PoseMeasurements(np.zeros((2, 3, 2)), np.full((2, 6), np.nan), 1e-6, 1e-5, 1e-9)


def test_bench_fields_round_trip_and_are_checked(good, tmp_path):
    """frame, estimate_cosine_error with run labels, estimate_targets with target labels."""
    d = copy.deepcopy(good)
    d["poses"]["frame"] = "instrument"
    d["joint_displacements"]["estimate_cosine_error"] = True
    d["joint_displacements"]["rows"][0]["run"] = "beam 1"
    d["distances"]["estimate_targets"] = True
    for row in d["distances"]["rows"]:
        row["a"]["target"] = "T1"
        row["a"]["platform_point_mm"] = [1.0, 2.0, 5.0]
    m = load_measurements(_write(tmp_path, d))
    assert m.poses.frame == "instrument" and m.joint_displacements.estimate_cosine_error
    assert m.joint_displacements.run[0] == "beam 1" and m.joint_displacements.run[1] == "A.tangential"
    assert m.distances.estimate_targets and set(m.distances.target_a) == {"T1"}
    assert list(m.distances.targets()) == ["T1", *dict.fromkeys(t for t in m.distances.target_b if t)]
    p2 = save_measurements(tmp_path / "again.json", m)
    back = load_measurements(p2)
    for a, b in zip(m.blocks(), back.blocks()):
        _same(a, b)
    # unlabelled targets are labelled by their coordinates (equal points: one target)
    assert load_measurements(_write(tmp_path, good, "g.json")).distances.target_a[0].endswith("mm")
    bad = copy.deepcopy(d)
    bad["poses"]["frame"] = "instrumnet"
    with pytest.raises(MeasurementFileError, match="did you mean 'instrument'") as exc:
        load_measurements(_write(tmp_path, bad))
    assert exc.value.field == "poses.frame"
    bad = copy.deepcopy(d)
    bad["distances"]["rows"][1]["a"]["platform_point_mm"] = [1.0, 2.0, 6.0]
    with pytest.raises(MeasurementFileError, match="target 'T1' is given at two points"):
        load_measurements(_write(tmp_path, bad))
    bad = copy.deepcopy(d)
    bad["joint_displacements"]["estimate_cosine_error"] = "yes"
    with pytest.raises(MeasurementFileError, match="must be true or false"):
        load_measurements(_write(tmp_path, bad))
    a, b = MeasurementSet(poses=m.poses), MeasurementSet(poses=good_poses(good, tmp_path))
    with pytest.raises(InvalidInputError, match="cannot merge poses with frame 'instrument' and 'robot'"):
        a.merged(b)


def good_poses(good, tmp_path):
    return load_measurements(_write(tmp_path, good, "good_poses.json")).poses
