"""The nonlinear MPC baseline (``mpc``): its CasADi model against the compiled kernel, a short
tracking episode against the computed-torque PD, the action box, the solve-time record and
how the leaderboard reports it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from octarm_gym.baselines import make_baseline
from octarm_gym.baselines.mpc_model import PlanarModelCasadi
from octarm_gym.evaluation.metrics import episode_metrics, solve_time_metrics
from octarm_gym.evaluation.rollout import rollout
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.params import default_params


def _states(params, rng, count):
    """Random states inside the limits; every third with all sections straight (k = 0), every
    third with one straight section, and some with bend angles in the series branch."""
    for i in range(count):
        q = params.q_min + rng.uniform(size=params.n_dof) * (params.q_max - params.q_min)
        if i % 3 == 0:
            q[1::2] = 0.0
        elif i % 3 == 1:
            q[2 * (i % params.n_sections) + 1] = 0.0
        if i % 5 == 0:
            q[1::2] = rng.uniform(-0.1, 0.1, size=params.n_sections)  # |k s| < 0.05
        qd = rng.normal(size=params.n_dof) * np.tile([0.5, 20.0], params.n_sections)
        yield q, qd


@pytest.mark.parametrize("variant", ["default", "rotary_damped_gravity"])
@pytest.mark.parametrize("n_nodes", [2, 5])
def test_the_casadi_model_equals_the_compiled_kernel(variant, n_nodes):
    params = default_params()
    if variant != "default":
        params = params.replace(radius=np.array([0.05, 0.04, 0.03]),
                                damping_s=np.array([1.0, 2.0, 3.0]),
                                damping_k=np.array([0.01, 0.02, 0.03]),
                                gravity=np.array([1.5, -9.81]))
    model = PlanarModelCasadi(params, n_nodes)
    kernel = PlanarPCC(params, n_nodes=n_nodes)
    rng = np.random.default_rng(0)
    for q, qd in _states(params, rng, 30):
        terms = kernel.terms(q, qd)
        M, h = (np.asarray(x) for x in model.terms(q, qd))
        np.testing.assert_allclose(M, terms.M, rtol=0, atol=1e-12 * np.abs(terms.M).max())
        np.testing.assert_allclose(h.ravel(), terms.h, rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(terms.h).max()))
        qdd = rng.normal(size=params.n_dof)
        tau = kernel.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(np.asarray(model.inverse_dynamics(q, qd, qdd)).ravel(), tau,
                                   rtol=0, atol=1e-12 * max(1.0, np.abs(tau).max()))
        np.testing.assert_allclose(np.asarray(model.momentum(q, qd)).ravel(), terms.M @ qd,
                                   rtol=0, atol=1e-12 * max(1.0, np.abs(terms.M @ qd).max()))
        # M is ill-conditioned (the light curvature DOFs, cond ~ 1e5): the forward dynamics
        # is checked by its residual, which a stable solve keeps at ~eps
        qdd_m = np.asarray(model.forward_dynamics(q, qd, tau)).ravel()
        np.testing.assert_allclose(kernel.inverse_dynamics(q, qd, qdd_m), tau, rtol=0,
                                   atol=1e-12 * max(1.0, np.abs(tau).max()))


def _episode(name, seconds=1.0, seed=0, **kwargs):
    env = gym.make("OctArm/ConfigTracking-v0", trajectory="sines", episode_seconds=seconds,
                   **kwargs)
    policy = make_baseline(name, env)
    ro = rollout(env, policy, seed=seed)
    metrics = episode_metrics("tracking", ro.infos, ro.reward_list, ro.actions, ro.control_dt,
                              ro.action_scale, ro.terminated)
    return policy, ro, metrics


def test_mpc_tracks_better_than_the_pd_inside_the_action_box_and_records_its_solve_times():
    mpc, ro, m_mpc = _episode("mpc")
    _, _, m_pd = _episode("computed_torque_pd")
    assert not m_mpc["failed"] and m_mpc["steps"] == 100
    assert m_mpc["rms_config_error"] < 0.5 * m_pd["rms_config_error"]
    assert np.all(np.abs(ro.actions) <= 1.0)
    assert not any(info["action_clipped"] for info in ro.infos)
    times = ro.extra["solve_times"]
    assert times.shape == (100,) and np.all(times > 0)
    assert list(times) == list(mpc.solve_times)
    mpc.reset(seed=1)
    assert mpc.solve_times == []


def test_at_1_khz_the_mpc_solves_every_sample_time_and_holds_the_force_between():
    env = gym.make("OctArm/ConfigTracking-v0", trajectory="sines", control_hz=1000)
    mpc = make_baseline("mpc", env, horizon=2, sample_time=0.005)
    obs, _ = env.reset(seed=0)
    actions = []
    for _ in range(12):
        action, _ = mpc.predict(obs)
        actions.append(action)
        obs, *_ = env.step(action)
    assert mpc.hold == 5 and len(mpc.solve_times) == 3
    assert all(np.array_equal(actions[0], a) for a in actions[:5])
    assert all(np.array_equal(actions[5], a) for a in actions[5:10])
    assert np.any(mpc._disturbance[0] != 0)
    # a new episode mid-hold: solved at once, from a cold start (no disturbance estimate)
    mpc.predict(env.reset(seed=1)[0], episode_start=np.array([True]))
    assert len(mpc.solve_times) == 4 and not np.any(mpc._disturbance[0])


def test_bad_options_and_tasks_are_refused_before_the_solver_is_built():
    env = gym.make("OctArm/ConfigTracking-v0")
    for key, value, needle in [("horizon", 0, "horizon"), ("n_nodes", 1, "n_nodes"),
                               ("disturbance_gain", 2.0, "disturbance_gain"),
                               ("acc_weight", 0.0, "acc_weight"),
                               ("q_weight", [1.0, 2.0], "q_weight")]:
        with pytest.raises(ValueError, match=needle):
            make_baseline("mpc", env, **{key: value})
    with pytest.raises(ValueError, match="applies to the tasks"):
        make_baseline("mpc", gym.make("OctArm/SpatialTracking-v0"))


class _Timed:
    """A zero-force policy that says how long each of its steps took."""

    def __init__(self):
        self.solve_times: list[float] = []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.solve_times.append(0.001 * (len(self.solve_times) + 1))
        return np.zeros(6, dtype=np.float32), state


def test_a_policy_with_solve_times_gets_their_percentiles_in_the_cell_details():
    from octarm_gym.apps.leaderboard.report import solve_time_lines

    env = gym.make("OctArm/ConfigTracking-v0", episode_seconds=1.0)
    ro = rollout(env, _Timed(), seed=0, max_steps=100)
    stats = solve_time_metrics(ro.extra["solve_times"])
    assert stats["solve_time_p50"] == pytest.approx(50.5)   # ms: 1..100 ms
    assert stats["solve_time_p99"] == pytest.approx(99.01)
    assert np.isnan(solve_time_metrics([])["solve_time_p50"])
    assert "solve_times" not in rollout(env, make_baseline("zero", env), max_steps=3).extra
    row = {"policy": "mpc", "task": "tracking_sines", "scenario": "nominal",
           "metrics": {"solve_time_p50": {"mean": 12.0}, "solve_time_p99": {"mean": 31.0}}}
    untimed = {**row, "policy": "computed_torque_pd", "metrics": {}}
    assert solve_time_lines([row, untimed]) == [
        "mpc (tracking_sines/nominal): solve time per step p50 12 ms, p99 31 ms "
        "(mean over the episodes)"]
