"""How the one integrator is compiled: each kernel module's integrator is its own module-level
code (numba's cache keyed on that file, no stamps in names), and the row loop runs without
reference counting (which made the planar step 40 % slower)."""

from __future__ import annotations

import inspect
import re

import numba
import numpy as np
import pytest

from octarm_gym.model import _pcc_closed_form as CF
from octarm_gym.model import _pcc_kernels as K
from octarm_gym.model import _spatial_closed_form as SCF
from octarm_gym.model import _spatial_kernels as S
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.integrator import NO_APPLIED, NO_LOADS
from octarm_gym.model.spatial_dynamics import SpatialPCC


@pytest.mark.parametrize("module", [CF, K, S, SCF], ids=lambda m: m.__name__.rsplit(".", 1)[-1])
def test_each_integrator_is_module_level_code_of_its_kernel_module(module):
    for name in ("integrate_rows", "integrate_parallel"):
        fn = getattr(module, name).py_func
        assert (fn.__module__, fn.__qualname__) == (module.__name__, name)
        # numba's cache locates and stamps a function by this file
        assert inspect.getsourcefile(fn) == module.__file__


@pytest.mark.parametrize(("n_nodes", "module"), [(None, SCF), (4, S)])
def test_the_spatial_model_integrates_with_its_kernel_modules_integrator(n_nodes, module):
    arm = SpatialPCC(n_nodes=n_nodes)
    assert arm._integrators == (module.integrate_rows, module.integrate_parallel,
                                module.workspace)


def _own_body(llvm: str, name: str) -> str:
    """The LLVM body of the compiled function ``name`` (not its wrappers or callees)."""
    heads = [m for m in re.finditer(r"^define [^\n]*", llvm, re.M)
             if f"{len(name)}{name}B" in m.group(0) and "cpython" not in m.group(0)
             and "cfunc" not in m.group(0)]
    assert len(heads) == 1, [h.group(0)[:120] for h in heads]
    start = heads[0].start()
    return llvm[start:llvm.index("\n}\n", start)]


def test_the_planar_row_loop_has_no_reference_counting():
    """Compiled afresh (no cache): the closed-form row loop, with the acceleration and the stage
    arithmetic inlined, does not touch a reference count (the inlined functions' arrays would
    otherwise cost an atomic increment and decrement each, at every stage)."""
    kernel = CF.integrate_rows
    options = {k: v for k, v in kernel.targetoptions.items() if k != "nopython"}
    fresh = numba.njit(**options)(kernel.py_func)
    arm = PlanarPCC()
    B, n = 3, arm.n_dof
    Q = np.tile(np.array([0.35, 1.0, 0.35, 2.0, 0.4, 3.0]), (B, 1))
    Z = np.zeros((B, n))
    status = np.zeros(B, dtype=np.int64)
    fresh(Q, Z.copy(), Z, NO_LOADS, arm._pk, 1e-3, 2, 0, status, NO_APPLIED, 0, B,
          CF.workspace(n), np.empty((6, n)))
    assert not status.any() and np.isfinite(Q).all()
    body = _own_body(fresh.inspect_llvm(fresh.signatures[0]), "integrate_rows")
    assert "call" in body and "sweep" in body  # the body of the loop, with its model call
    assert "NRT_incref" not in body and "NRT_decref" not in body
