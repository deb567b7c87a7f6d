"""The actuator-aware baselines: the bounded lead on the nominal pressure lag
(baselines/actuator.py), shared by every force-commanding baseline through BaselinePolicy."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401  (registers the env ids)
from octarm_gym.baselines import make_baseline
from octarm_gym.baselines.actuator import LagCompensator, nominal_time_constant
from octarm_gym.baselines.registry import baseline_config
from octarm_gym.config import load_yaml
from octarm_gym.evaluation.rollout import rollout

LAG_COMP = {"computed_torque_pd_lag_comp": "computed_torque_pd",
            "sliding_mode_boundary_layer_lag_comp": "sliding_mode_boundary_layer"}


def _env(**kwargs):
    return gym.make("OctArm/ConfigTracking-v0", trajectory="sines", **kwargs)


def _rms(name: str, seed: int, seconds: float, **kwargs) -> float:
    env = _env(episode_seconds=seconds, **kwargs)
    try:
        ro = rollout(env, make_baseline(name, env), seed=seed)
    finally:
        env.close()
    assert not ro.terminated, ro.infos[-1].get("termination_reason")
    return float(np.sqrt(np.mean(ro.stack("config_error") ** 2)))


# ---------------------------------------------------------------------------- the filter
def _filter(T=0.05, dt=0.01, bound=4.0, limit=1e9):
    return LagCompensator(T, dt, bound, np.full(2, float(limit)))


def test_a_constant_ask_passes_unchanged():
    comp = _filter()
    tau = np.array([[3.0, -2.0]])
    for _ in range(20):
        assert np.allclose(comp(tau), tau)


def test_the_nominal_lag_driven_by_the_command_delivers_the_faster_lag_of_the_ask():
    T, dt, bound = 0.05, 0.01, 4.0
    comp = _filter(T, dt, bound)
    e, e_f = math.exp(-dt / T), math.exp(-dt * bound / T)
    rng = np.random.default_rng(0)
    asks = rng.normal(size=(50, 1, 2))
    f = g = asks[0].copy()
    for tau in asks:
        u = comp(tau)
        f = e * f + (1 - e) * u          # the plant's lag under the command
        g = e_f * g + (1 - e_f) * tau    # the ask through T / lead_bound
        assert np.allclose(f, g)


def test_a_step_moves_the_command_by_at_most_lead_bound_times_the_step():
    for bound in (1.0, 2.0, 4.0):
        comp = _filter(bound=bound)
        comp(np.zeros((1, 2)))
        jump = comp(np.ones((1, 2)))
        assert np.all(jump <= bound + 1e-12) and np.all(jump >= 1.0 - 1e-12)
    assert np.allclose(_filter(bound=1.0)(np.ones((1, 2))), 1.0)  # bound 1: no lead


def test_the_lag_model_sees_the_limited_command_so_saturation_winds_nothing_up():
    comp = _filter(limit=1.0)
    comp(np.zeros((1, 2)))
    for _ in range(200):
        comp(np.full((1, 2), 0.9))      # at steady state the ask is inside the limits
    assert np.allclose(comp(np.full((1, 2), 0.9)), 0.9)


def test_episode_start_restarts_only_its_rows():
    comp = _filter()
    comp(np.zeros((2, 2)))
    comp.reset(np.array([True, False]))
    u = comp(np.ones((2, 2)))
    assert np.allclose(u[0], 1.0) and np.all(u[1] > 1.0)


def test_bad_lead_bounds_are_refused_by_name():
    env = _env(actuation="pneumatic")
    with pytest.raises(ValueError, match="lead_bound"):
        make_baseline("computed_torque_pd_lag_comp", env, lead_bound=0.5)
    with pytest.raises(ValueError, match="actuator_aware"):
        make_baseline("computed_torque_pd", env, actuator_aware="yes")
    env.close()


# ---------------------------------------------------------------------------- the envs' lag
def test_the_lag_is_the_nominal_actuators_zero_on_ideal_forces():
    nominal = load_yaml("tasks/common.yaml")["pneumatic"]["time_constant"]
    env = _env(actuation="pneumatic")
    assert nominal_time_constant(env) == nominal > 0
    env.close()
    env = _env()
    assert nominal_time_constant(env) == 0.0
    assert make_baseline("computed_torque_pd_lag_comp", env).lag_compensator is None
    env.close()


def test_on_the_rig_the_lag_is_the_calibrations_not_the_hidden_plants():
    from octarm_gym.hardware.rig_env import make_rig_env

    env = make_rig_env("OctArm/ConfigTracking-v0", seed=0, hidden={"time_constant": 0.09})
    try:
        nominal = load_yaml("tasks/common.yaml")["pneumatic"]["time_constant"]
        assert nominal_time_constant(env) == nominal != 0.09
        pol = make_baseline("computed_torque_pd_lag_comp", env)
        assert pol.lag_compensator is not None
        assert pol.lag_compensator.time_constant == nominal
    finally:
        env.close()


@pytest.mark.parametrize("name,env_id", [
    ("computed_torque_pd", "OctArm/ConfigTracking-v0"), ("sliding_mode", "OctArm/ConfigTracking-v0"),
    ("computed_torque_pd", "OctArm/SpatialTracking-v0"),
    ("teleop_feedback_linearization", "OctArm/Teleop-v0"), ("resolved_rate_reach", "OctArm/Reach-v0")])
def test_every_force_commanding_baseline_takes_the_option(name, env_id):
    env = gym.make(env_id, actuation="pneumatic")
    try:
        assert make_baseline(name, env).lag_compensator is None        # off by default
        pol = make_baseline(name, env, actuator_aware=True)
        assert pol.lag_compensator is not None
        obs, _ = env.reset(seed=0)
        plain = make_baseline(name, env)
        # the first decision starts the lead at steady state: the plain command
        assert np.array_equal(pol.predict(obs)[0], plain.predict(obs)[0])
    finally:
        env.close()


# ---------------------------------------------------------------------------- the variants
@pytest.mark.parametrize("name,parent", LAG_COMP.items())
def test_a_lag_comp_variant_is_its_parent_with_the_option_on(name, parent):
    child, base = baseline_config(name), baseline_config(parent)
    assert base["actuator_aware"] is False and child.pop("actuator_aware") is True
    base.pop("actuator_aware")
    assert child == base


def test_the_leaderboard_ranks_both_variants():
    policies = load_yaml("leaderboard.yaml")["policies"]
    for name, parent in LAG_COMP.items():
        assert name in policies and parent in policies


@pytest.mark.parametrize("name,parent", LAG_COMP.items())
def test_with_no_lag_the_compensated_controller_is_the_plain_one_exactly(name, parent):
    runs = []
    for n in (name, parent):
        env = _env(episode_seconds=1.0)
        ro = rollout(env, make_baseline(n, env), seed=3)
        env.close()
        runs.append(ro.actions)
    assert np.array_equal(runs[0], runs[1])


def test_under_pneumatic_actuation_the_compensated_pd_tracks_sines_better():
    # every episode lasts (no failure), and the mean RMS error drops (measured: 0.759 ->
    # 0.681 over seeds 0-5; seed 5 alone is worse, 0.612 -> 0.737)
    seeds, seconds = range(6), 10.0
    plain = [_rms("computed_torque_pd", s, seconds, actuation="pneumatic") for s in seeds]
    comp = [_rms("computed_torque_pd_lag_comp", s, seconds, actuation="pneumatic")
            for s in seeds]
    assert np.mean(comp) < 0.95 * np.mean(plain), (comp, plain)
    assert sum(c < p for c, p in zip(comp, plain)) >= 4, (comp, plain)
