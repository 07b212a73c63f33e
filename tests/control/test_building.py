"""BuildingSetup / Coupling (control/building.py): the checks name the field and the zone."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from semantic_mpc.control.bench import bench_setup
from semantic_mpc.control.building import BuildingSetup, Coupling
from semantic_mpc.errors import ValidationError


def _zones(n: int, **kw: object) -> tuple:
    return tuple(dataclasses.replace(bench_setup(n_c=24), zone=f"z{i}", **kw) for i in range(n))


def test_coupling_matrix_symmetric_zero_diagonal() -> None:
    b = BuildingSetup(building="B", zones=_zones(3), labels=("a", "b", "c"),
                      couplings=(Coupling(a=0, b=1, h=12.5, source="wall"),
                                 Coupling(a=2, b=1, h=3.0)), power_limit=6000.0)
    h = b.coupling_matrix()
    assert h.shape == (3, 3)
    np.testing.assert_array_equal(h, h.T)
    assert np.all(np.diag(h) == 0)
    assert h[0, 1] == 12.5 and h[1, 2] == 3.0 and h[0, 2] == 0
    assert b.index("c") == 2 and b.index("z1") == 1
    with pytest.raises(ValidationError, match="'nope'.*'a', 'b', 'c'"):
        b.index("nope")


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"a": 0, "b": 0, "h": 1.0}, r"Coupling\.b: .*itself"),
    ({"a": -1, "b": 0, "h": 1.0}, r"Coupling\.a"),
    ({"a": 0, "b": 1, "h": float("nan")}, r"Coupling\.h"),
    ({"a": 0, "b": 1, "h": -2.0}, r"Coupling\.h"),
])
def test_coupling_checks(kwargs: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        Coupling(**kwargs)


def test_building_checks_name_field_and_zone() -> None:
    zs = _zones(2)
    with pytest.raises(ValidationError, match=r"couplings\[0\]\.b: zone index 5"):
        BuildingSetup(building="B", zones=zs, labels=("a", "b"), couplings=(Coupling(a=0, b=5, h=1),))
    with pytest.raises(ValidationError, match=r"couplings\[1\]: .*already coupled"):
        BuildingSetup(building="B", zones=zs, labels=("a", "b"),
                      couplings=(Coupling(a=0, b=1, h=1), Coupling(a=1, b=0, h=2)))
    with pytest.raises(ValidationError, match=r"labels: 1 labels for 2 zones"):
        BuildingSetup(building="B", zones=zs, labels=("a",))
    with pytest.raises(ValidationError, match=r"labels\[1\]: label 'a'.*z0"):
        BuildingSetup(building="B", zones=zs, labels=("a", "a"))
    for bad in (0.0, -5.0, float("inf")):
        with pytest.raises(ValidationError, match=r"power_limit"):
            BuildingSetup(building="B", zones=zs, labels=("a", "b"), power_limit=bad)
    mixed = (zs[0], dataclasses.replace(zs[1], dt=600.0))
    with pytest.raises(ValidationError, match=r"zones\[1\]\.dt: zone 'b'"):
        BuildingSetup(building="B", zones=mixed, labels=("a", "b"))
    mixed = (zs[0], dataclasses.replace(zs[1], prediction_horizon=3600.0))
    with pytest.raises(ValidationError, match=r"zones\[1\]\.prediction_horizon: zone 'b'"):
        BuildingSetup(building="B", zones=mixed, labels=("a", "b"))
    with pytest.raises(ValidationError, match=r"zones: empty"):
        BuildingSetup(building="B", zones=(), labels=())
