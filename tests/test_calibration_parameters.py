"""The calibration parameter vector: names, selection, vector <-> geometry."""

from __future__ import annotations

import numpy as np
import pytest

from smarpod_pin import Geometry, SmarPod
from smarpod_pin.calibration import ParameterSet, all_names
from smarpod_pin.calibration import synthetic as syn
from smarpod_pin.calibration.parameters import TYPICAL, all_units, deviation_vector, select
from smarpod_pin.exceptions import CalibrationError


def test_names_follow_the_deviation_vector():
    names = all_names()
    assert len(names) == 42 == len(set(names))
    assert names[:3] == ("A.zero_offset.x", "A.zero_offset.y", "A.zero_offset.z")
    assert names[3:9] == tuple(f"A.axis_tilt.{j}.{n}" for j in ("radial", "tangential", "passive")
                               for n in ("n1", "n2"))
    assert names[9:14] == ("A.scale.radial", "A.scale.tangential", "A.platform_point.x", "A.platform_point.y",
                           "A.platform_point.z")
    assert names[14].startswith("B.") and names[28].startswith("C.")
    units = all_units()
    assert units[:14] == ("m",) * 3 + ("rad",) * 6 + ("-",) * 2 + ("m",) * 3
    # the vector order is LegDeviation.as_vector's
    g = syn.perturbed_geometry(Geometry.nominal(), 4)
    v = deviation_vector(g)
    assert v[names.index("B.scale.tangential")] == g.deviations[1].scale[1]
    assert v[names.index("C.axis_tilt.passive.n2")] == g.deviations[2].axis_tilt[2][1]
    assert v[names.index("A.platform_point.z")] == g.deviations[0].platform_point[2]


def test_selection_and_geometry_round_trip():
    base = syn.perturbed_geometry(Geometry.nominal(), 2)
    ps = ParameterSet.make(base, estimate=("*.scale.*", "A.*"), fix=("A.axis_tilt.*",))
    assert ps.names == (
        "A.zero_offset.x", "A.zero_offset.y", "A.zero_offset.z", "A.scale.radial", "A.scale.tangential",
        "A.platform_point.x", "A.platform_point.y", "A.platform_point.z",
        "B.scale.radial", "B.scale.tangential", "C.scale.radial", "C.scale.tangential",
    )
    assert ps.typical.tolist() == [TYPICAL[u] for u in ps.units]
    theta = ps.values()
    np.testing.assert_array_equal(theta, deviation_vector(base)[ps.index])
    # writing new values changes exactly those entries, and the robot sees them
    new = theta + 1e-6
    g2 = ps.geometry(new, name="moved")
    d = deviation_vector(g2) - deviation_vector(base)
    assert np.count_nonzero(d) == len(ps)
    np.testing.assert_array_equal(ps.values(g2), new)
    assert g2.name == "moved"
    r1, r2 = SmarPod(base), SmarPod(g2)
    np.testing.assert_allclose(r2.maps.p0[0] - r1.maps.p0[0], 1e-6, atol=1e-20)
    assert ps.subset(("B.scale.radial",)).names == ("B.scale.radial",)


def test_parameter_errors():
    base = Geometry.nominal()
    with pytest.raises(CalibrationError, match=r"matches no parameter; names are A\.zero_offset\.x"):
        ParameterSet.make(base, estimate=("A.offset.*",))
    with pytest.raises(CalibrationError, match="no parameter left"):
        ParameterSet.make(base, estimate=("A.scale.*",), fix=("*.scale.*",))
    with pytest.raises(CalibrationError, match="unknown parameters"):
        ParameterSet.from_names(base, ("A.scale.radial", "D.scale.radial"))
    with pytest.raises(CalibrationError, match="repeated"):
        ParameterSet.from_names(base, ("A.scale.radial", "A.scale.radial"))
    ps = ParameterSet.make(base, estimate=("A.scale.*",))
    with pytest.raises(CalibrationError, match="not parameters of this set"):
        ps.subset(("B.scale.radial",))
    with pytest.raises(CalibrationError, match="lack the units"):
        ParameterSet.make(base, typical={"m": 1e-5})
    assert select(["*.n1"], all_names())[0] == "A.axis_tilt.radial.n1"
