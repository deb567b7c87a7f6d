"""Every shipped baseline that deploys on the rig runs 10 s on the lockstep emulator with
its default configuration (the baseline's YAML, then the calibration's ``policy_defaults``,
as ``octarm deploy`` applies them) without tripping a hard limit."""

from __future__ import annotations

import pytest
from hardware_helpers import TASK, lockstep, thesis_start

from octarm_gym.baselines import make_baseline
from octarm_gym.baselines.registry import BASELINES, baseline_tasks
from octarm_gym.envs.tasks import BY_ID, RIG_IDS
from octarm_gym.hardware.runner import run_policy

SECONDS = 10.0
# mpc does not model the regulators' pressure lag: it trips a hard limit within 0.5 s on the rig
# (README "Baselines"); it is ranked there, not deployed
CASES = [(tid, name) for tid in RIG_IDS for name in BASELINES
         if BY_ID[tid].family in baseline_tasks(name) and name != "mpc"]
FIXED = {"random": {"seed": 0}}  # the draws of an unseeded default, made repeatable


@pytest.mark.slow
@pytest.mark.parametrize("task,name", CASES)
def test_a_shipped_baseline_with_its_rig_defaults_runs_10_s_without_a_hard_limit_trip(
        task, name):
    start = thesis_start() if task == TASK else None
    with lockstep(initial_q=start, task=task) as (emu, env):
        pol = make_baseline(name, env, **env.cal.policy_overrides(name, FIXED.get(name)))
        res = run_policy(env, lambda obs: pol.predict(obs, deterministic=True)[0],
                         duration_s=SECONDS, preflight_s=0.2,
                         reset_policy=getattr(pol, "reset", None))
    assert res.counts.get("trip_hard_limit", 0) == 0, res.reason
    assert not res.terminated, res.reason
    assert res.steps == int(SECONDS * env.control_hz)


def test_the_rig_defaults_apply_under_the_users_set():
    from octarm_gym.hardware.calibration import load_calibration

    cal = load_calibration()
    smc = cal.policy_overrides("sliding_mode_boundary_layer")
    assert smc["boundary_layer_factor"] == 3.0 and smc["stiffness_feedback"][0] > 0
    assert cal.policy_overrides("sliding_mode_boundary_layer", {"boundary_layer_factor": 2}) \
        == {**smc, "boundary_layer_factor": 2}
    pd = cal.policy_overrides("computed_torque_pd")
    # the PD's rig default is computed_torque_pid's plant-error feedback
    from octarm_gym.baselines.registry import baseline_config

    pid = baseline_config("computed_torque_pid")
    assert pd == {k: pid[k] for k in ("stiffness_feedback", "integral_gain", "integral_limit")}
    assert cal.policy_overrides("computed_torque_pd", {"integral_gain": 0.0})["integral_gain"] \
        == 0.0
    assert cal.policy_overrides("random") == {"amplitude": 0.02}
    assert cal.policy_overrides("resolved_rate_self_motion") == {"kp": 200.0, "kv": 28.0}


def test_the_simulator_keeps_the_baselines_own_defaults():
    """The rig defaults live in the calibration only: the baselines' YAML is the
    leaderboard's (full-box random, the self-motion's 2500 / 100)."""
    from octarm_gym.baselines.registry import baseline_config

    assert baseline_config("random")["amplitude"] == 1.0
    assert (baseline_config("resolved_rate_self_motion")["kp"],
            baseline_config("resolved_rate_self_motion")["kv"]) == (2500.0, 100.0)


def test_random_amplitude_scales_the_same_draws_toward_0():
    import gymnasium as gym
    import numpy as np

    env = gym.make("OctArm/ConfigTracking-v0")
    obs, _ = env.reset(seed=0)
    full = make_baseline("random", env, seed=3)
    small = make_baseline("random", env, seed=3, amplitude=0.02)
    for _ in range(3):
        a, b = full.predict(obs)[0], small.predict(obs)[0]
        np.testing.assert_allclose(b, 0.02 * a, rtol=1e-6)  # float32 actions
        assert np.abs(a).max() > 0.1  # the full box, not already small
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(ValueError, match="amplitude must be a number in"):
            make_baseline("random", env, amplitude=bad)
