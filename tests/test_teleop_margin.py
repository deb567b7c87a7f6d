"""The joint-limit margin of the teleoperation baseline (``LimitGuard``, ``guard_margin``): off by
default (the law of (5.13)-(5.37) bit for bit), and with it a noisy run stays inside the limits
the law without it leaves."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401  (registers the env ids)
from octarm_gym.agents.config import load_agent_config
from octarm_gym.baselines import make_baseline
from octarm_gym.baselines.registry import baseline_config
from octarm_gym.baselines.teleop import LimitGuard, guard_acceleration, slave_control
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.planar_kinematics import planar_jacobian

NOISE = 0.005  # white action noise, fraction of the action box
SEED = 1002  # a validation seed: on its random trajectory, with the noise drawn from
# default_rng(SEED + 777), the law without the margin leaves its limits within 0.4 s


def _env(seconds: float, **kwargs: str) -> gym.Env:
    return gym.make("OctArm/Teleop-v0", control_hz=1000, episode_seconds=seconds, **kwargs)


def test_the_default_is_the_law_without_the_guard_bit_for_bit() -> None:
    assert baseline_config("teleop_feedback_linearization")["guard_margin"] == 0.0
    env = _env(0.3)
    pol = make_baseline("teleop_feedback_linearization", env)
    model = env.unwrapped.nominal_model
    obs, _ = env.reset(seed=SEED)
    rng = np.random.default_rng(0)
    for _ in range(300):
        action, _ = pol.predict(obs, deterministic=True)
        o = np.asarray(obs)[None]
        ref = slave_control(model, *(pol.obs_part(o, k)[0] for k in
                                     ("q", "qd", "x_master", "xd_master", "xdd_master")),
                            pol.gains, limits=pol.limits, hold_dt=pol.control_dt, guard=None)
        assert np.array_equal(pol.last[0].tau, ref.tau)
        obs, _, term, trunc, _ = env.step(np.clip(action + NOISE * rng.standard_normal(6), -1, 1))
        assert not term


def test_the_guard_keeps_the_task_while_it_saturates_one_variable() -> None:
    model = PlanarPCC()
    p = model.params
    q = np.array([0.26, 1.0, 0.30, -2.0, 0.40, 3.0])  # s1 1 cm above s_min
    J = planar_jacobian(q)
    guard = LimitGuard(p.q_min, p.q_max, margin=0.1)
    low, high = guard.bounds(q, np.zeros(6))
    u0 = np.array([-5.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # pushes s1 further down
    v = J @ u0
    u = guard_acceleration(J, v, np.zeros(6), u0, low, high, p.q_max - p.q_min)
    assert np.all(u >= low - 1e-12) and np.all(u <= high + 1e-12)
    assert u[0] == pytest.approx(low[0]) and low[0] > 0  # the wall pulls s1 back up
    np.testing.assert_allclose(J @ u, v, atol=1e-10)  # (5.17) unchanged: others take the task
    # far from every limit the bounds are loose: the law's u2 untouched
    q_mid = 0.5 * (p.q_min + p.q_max)
    low, high = guard.bounds(q_mid, np.zeros(6))
    J = planar_jacobian(q_mid)
    u1 = np.array([0.5, -2.0, 0.3, 1.0, -0.4, 2.0])
    assert np.array_equal(guard_acceleration(J, J @ u1, np.zeros(6), u1, low, high,
                                             p.q_max - p.q_min), u1)


def _noisy_run(**overrides: float) -> tuple[bool, str | None]:
    env = _env(1.5, trajectory="random")
    pol = make_baseline("teleop_feedback_linearization", env, **overrides)
    obs, _ = env.reset(seed=SEED)
    rng = np.random.default_rng(SEED + 777)
    while True:
        action, _ = pol.predict(obs, deterministic=True)
        obs, _, term, trunc, info = env.step(np.clip(action + NOISE * rng.standard_normal(6),
                                                     -1, 1))
        if term or trunc:
            return bool(term), info.get("termination_reason")


def test_with_the_margin_a_noisy_run_stays_inside_the_limits_the_law_leaves() -> None:
    margin = baseline_config("teleop_feedback_linearization_margin")["guard_margin"]
    assert margin > 0
    term, reason = _noisy_run()
    assert term and reason.startswith("left limits")
    term, reason = _noisy_run(guard_margin=margin)
    assert not term, reason


def test_the_residual_teleop_agent_rides_on_the_margin_variant() -> None:
    residual = load_agent_config("ppo_residual_teleop").residual
    assert residual is not None
    assert residual.residual_to == "teleop_feedback_linearization_margin"


def test_an_invalid_margin_is_refused() -> None:
    env = _env(0.1)
    with pytest.raises(ValueError, match="guard_margin"):
        make_baseline("teleop_feedback_linearization", env, guard_margin=0.5)
    with pytest.raises(ValueError, match="guard_rate"):
        make_baseline("teleop_feedback_linearization", env, guard_rate=0.0)
