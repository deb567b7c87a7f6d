"""The compiled control period (``octarm_gym.model.control_period``) against the Python paths
it replaced, side by side on random episodes: pneumatic, ``PlantSide._pneumatic_reference``
(the allocation, the lag and one ``PlanarPCC.step`` per physics step from Python); torque,
``PlanarPCC.step`` of the plant(s) from Python."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401
from octarm_gym.envs.config import load_task_config
from octarm_gym.model.actuation import PneumaticActuation, PneumaticParams
from octarm_gym.model.control_period import ControlPeriod, supports
from octarm_gym.model.dynamics import STATUS_DEGENERATE, STATUS_NONFINITE, PlanarPCC

TOL = 1e-12
MISMATCH = {"time_constant": [0.5, 2.0], "force_gain": [0.6, 1.5], "mass": [0.8, 1.2],
            "kb": [0.8, 1.2]}


def _pair(env_id: str, num_envs: int, actuation: str = "pneumatic", **kwargs):
    """The same vector env twice: compiled period, and the Python reference."""
    envs = [gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                         actuation=actuation, **kwargs) for _ in range(2)]
    assert envs[0].unwrapped.core.control_period is not None
    envs[1].unwrapped.core.control_period = None  # -> the Python path
    return envs


def _close(a, b) -> bool:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return bool(np.all(np.abs(a - b) <= TOL * (1.0 + np.abs(b))))


def _run_side_by_side(envs, n_steps: int, seed: int, scale: float = 1.0) -> int:
    """Step both envs with the same random actions; assert equal states, pressures,
    observations, rewards, flags and applied forces. Returns the number of episode ends."""
    for env in envs:
        env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    ends = 0
    for _ in range(n_steps):
        a = (scale * rng.uniform(-1, 1, envs[0].action_space.shape)).astype(np.float32)
        (o0, r0, te0, tr0, i0), (o1, r1, te1, tr1, i1) = (env.step(a) for env in envs)
        c0, c1 = (env.unwrapped.core for env in envs)
        for x0, x1 in ((c0.q, c1.q), (c0.qd, c1.qd), (o0, o1), (r0, r1), (i0["tau"], i1["tau"])):
            assert _close(x0, x1)
        if c0.pneumatic is not None:
            assert _close(c0.pressure / 1e5, c1.pressure / 1e5)
        assert np.array_equal(te0, te1) and np.array_equal(tr0, tr1)
        assert list(i0["termination_reason"]) == list(i1["termination_reason"])
        ends += int(np.sum(te0 | tr0))
    return ends


@pytest.mark.parametrize("seed", [0, 1])
def test_tracking_episodes_match_the_python_reference(seed):
    # short episodes and strong random forces: truncations, terminations and autoresets
    # (the rows waiting for their reset are not advanced) happen within the run
    envs = _pair("OctArm/ConfigTracking-v0", 3, trajectory="sines", episode_seconds=0.4)
    assert _run_side_by_side(envs, 120, seed) >= 3


def test_mismatched_plants_and_actuator_factors_match_the_python_reference():
    envs = _pair("OctArm/ConfigTracking-v0", 4, mismatch=MISMATCH, episode_seconds=0.3)
    assert _run_side_by_side(envs, 80, 3) >= 4


@pytest.mark.parametrize("kwargs", [{}, {"mismatch": True}], ids=["shared", "mismatch"])
def test_the_torque_period_matches_planarpcc_step(kwargs):
    envs = _pair("OctArm/ConfigTracking-v0", 3, "torque", trajectory="sines",
                 episode_seconds=0.3, **kwargs)
    assert _run_side_by_side(envs, 80, 2) >= 3


@pytest.mark.parametrize("env_id,kwargs", [("OctArm/Teleop-v0", {}),
                                           ("OctArm/SelfMotion-v0", {"level": "dynamic"})])
def test_the_other_planar_pneumatic_tasks_match_the_python_reference(env_id, kwargs):
    _run_side_by_side(_pair(env_id, 2, episode_seconds=0.3, **kwargs), 40, 5, scale=0.5)


@pytest.mark.parametrize("actuation", ["pneumatic", "torque"])
def test_the_threaded_period_matches_the_python_reference(actuation):
    # 256 rows x 10 substeps: the period runs on all numba threads (if there are several)
    envs = _pair("OctArm/ConfigTracking-v0", 256, actuation, trajectory="sines")
    _run_side_by_side(envs, 4, 7)


@pytest.mark.parametrize("actuation", ["pneumatic", "torque"])
def test_a_step_calls_no_python_plant_step(monkeypatch, actuation):
    """The whole control period is one compiled call: no PlanarPCC.step from Python."""
    env = gym.make("OctArm/ConfigTracking-v0", actuation=actuation)
    env.reset(seed=0)

    def fail(*args, **kwargs):
        raise AssertionError("PlanarPCC.step called from Python")

    monkeypatch.setattr(PlanarPCC, "step", fail)
    env.step(np.full(6, 0.3, np.float32))


def test_the_appendix_d_plant_keeps_the_python_reference():
    env = gym.make("OctArm/ConfigTracking-v0", actuation="pneumatic", model="appendix_d",
                   trajectory="thesis_sim")
    assert env.unwrapped.core.control_period is None
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.full(6, 0.2, np.float32))
    assert np.all(np.isfinite(info["pressure"]))
    assert not supports(env.unwrapped.core.nominal_model)


def test_the_kernel_flags_and_freezes_bad_rows_as_the_reference():
    """Direct call: a non-finite row, a row that turns degenerate (from s2 < 0) and good rows, against
    ``PneumaticActuation.substeps`` over ``PlanarPCC.step``."""
    arm = PlanarPCC()
    params = PneumaticParams.from_dict(load_task_config("tracking")["pneumatic"], 3)
    act = PneumaticActuation(params, arm.params.tau_max)
    rng = np.random.default_rng(11)
    B = 5
    q = np.tile(arm.params.q_rest, (B, 1)) + rng.normal(0, 0.02, (B, 6))
    q[1, 0] = np.nan
    q[2, 2] = -0.05
    qd = rng.normal(0, 0.1, (B, 6))
    p = rng.uniform(0.1, 0.5, (B, 3, 3)) * 1e6
    tau = rng.uniform(-1, 1, (B, 6)) * arm.params.tau_max
    gain = rng.uniform(0.5, 1.5, (B, 3))
    lag = params.time_constant * rng.uniform(0.5, 2.0, (B, 3, 1))
    p_cmd = np.minimum(act.pressures(act.allocate(q, tau)) * gain[:, :, None], params.p_max)
    ref = act.substeps(lambda q, qd, t: arm.step(q, qd, t, 1e-3, 1), q, qd, p, p_cmd, 1e-3,
                       10, lag)
    Q, QD, P = q.copy(), qd.copy(), p.copy()
    applied, status = ControlPeriod(arm, B, act=act).run(Q, QD, tau, 1e-3, 10, pressure=P,
                                                         gain=gain, time_constant=lag)
    assert status.tolist() == ref[4].tolist()
    assert status[1] == STATUS_NONFINITE and status[2] == STATUS_DEGENERATE
    assert not np.any(status[[0, 3, 4]])
    for got, want in ((Q, ref[0]), (QD, ref[1]), (P, ref[2]), (applied, ref[3])):
        assert np.array_equal(np.isnan(got), np.isnan(want))
        ok = ~np.isnan(want)
        assert _close(got[ok], want[ok])
    assert np.array_equal(Q[1], q[1], equal_nan=True)  # the non-finite row is not advanced


@pytest.mark.parametrize("pneumatic", [True, False], ids=["pneumatic", "torque"])
def test_rows_left_out_are_not_advanced(pneumatic):
    arm = PlanarPCC()
    params = PneumaticParams.from_dict(load_task_config("tracking")["pneumatic"], 3)
    act = PneumaticActuation(params, arm.params.tau_max) if pneumatic else None
    B = 4
    q = np.tile(arm.params.q_rest, (B, 1))
    q[2, 1] = np.inf  # a waiting row may hold anything: not flagged, not touched
    qd = np.full((B, 6), 0.1)
    p = np.full((B, 3, 3), 2e5)
    tau = np.full((B, 6), 0.5) * arm.params.tau_max
    Q, QD, P = q.copy(), qd.copy(), p.copy()
    active = np.array([True, False, False, True])
    _, status = ControlPeriod(arm, B, act=act).run(Q, QD, tau, 1e-3, 10, active,
                                                   P if pneumatic else None)
    assert status.tolist() == [0, 0, 0, 0]
    for got, start in ((Q, q), (QD, qd), (P, p)):
        assert np.array_equal(got[1:3], start[1:3])
    assert not np.array_equal(Q[[0, 3]], q[[0, 3]]) and np.array_equal(Q[0], Q[3])
    if pneumatic:
        assert not np.array_equal(P[[0, 3]], p[[0, 3]])


def test_the_cached_kernels_go_stale_with_the_integrator_they_call():
    """numba's disk cache checks only each function's own file: the period's kernels carry
    the stamps of ``_pcc_closed_form.py`` (and the constants' modules) in their freshness
    stamp, so an edited integrator is compiled in, not the cached old one."""
    from octarm_gym.model import control_period as CP

    arm = PlanarPCC()
    q = np.tile(arm.params.q_rest, (1, 1))
    ControlPeriod(arm, 1).run(q, np.zeros_like(q), np.zeros_like(q), 1e-3, 2)  # cached now
    cache_file = CP._torque_serial._cache._cache_file
    assert cache_file._source_stamp[1] == CP.dependency_stamp()
    assert cache_file._load_index()  # the index on disk was written with these stamps
    own = cache_file._source_stamp
    cache_file._source_stamp = (own[0], ((0.0, 0),) * len(own[1]))  # an edited integrator
    try:
        assert cache_file._load_index() == {}
    finally:
        cache_file._source_stamp = own
