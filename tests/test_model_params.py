"""Parameter containers of the model compare and hash by value (frozen dataclasses over arrays)."""

from __future__ import annotations

import numpy as np
import pytest

from octarm_gym.model.actuation import PneumaticParams
from octarm_gym.model.master_arm import MasterArmParams
from octarm_gym.model.params import PlanarParams, default_params


def test_planar_params_equality_and_hash_are_by_value():
    a, b = default_params(), default_params()
    assert a is not b
    assert a == b and not (a != b)
    assert hash(a) == hash(b)
    assert {a: "nominal"}[b] == "nominal" and len({a, b}) == 1
    heavier = a.scaled(mass=1.2)
    assert heavier != a and a != heavier
    assert a.scaled(mass=1.0) == a
    assert a.replace(gravity=[0.0, 9.81]) != a  # every field counts, gravity too
    assert a != "not params" and (a == 3) is False


def test_planar_params_equal_values_of_other_types_and_signed_zero_hash_alike():
    a = default_params()
    as_lists = PlanarParams(**{k: np.asarray(getattr(a, k)).tolist() for k in a.__dataclass_fields__})
    assert as_lists == a and hash(as_lists) == hash(a)
    z, mz = a.replace(gravity=[0.0, 0.0]), a.replace(gravity=[-0.0, 0.0])
    assert z == mz and hash(z) == hash(mz)


def test_planar_params_arrays_are_read_only():
    p = default_params()
    with pytest.raises(ValueError, match="read-only"):
        p.mass[0] = 1.0


def test_master_and_pneumatic_params_compare_by_value():
    m = MasterArmParams(0.6, 0.6, 1.0, 1.0, 0.3, 0.3, 0.03, 0.03)
    assert m == MasterArmParams(0.6, 0.6, 1, 1, 0.3, 0.3, 0.03, 0.03, damping=0.0)
    assert hash(m) == hash(m.replace()) and m != m.replace(l1=0.7)
    pp = PneumaticParams([0.05, 0.04], [1e-3, 9e-4], 6e5, 3e5, 0.05)
    assert pp == PneumaticParams(np.array([0.05, 0.04]), (1e-3, 9e-4), 6e5, 3e5, 0.05)
    assert hash(pp) == hash(PneumaticParams([0.05, 0.04], [1e-3, 9e-4], 6e5, 3e5, 0.05))
    assert pp != PneumaticParams([0.05, 0.04], [1e-3, 9e-4], 6e5, 3e5, 0.06)
    with pytest.raises(ValueError, match="read-only"):
        pp.radius[0] = 1.0
