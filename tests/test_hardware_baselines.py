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
# known to trip, and rightly stopped by the supervisor: no rig default makes them safe yet
RANDOM = "full-scale uniform random forces leave the hard box within 0.3 s"
TRIPS = {
    **{(tid, "random"): RANDOM for tid in RIG_IDS},
    ("OctArm/SelfMotion-v0", "resolved_rate_self_motion"): "the dynamic self-motion drives s2 "
                                                           "past the rig's hard limit (0.48 m) "
                                                           "within 1 s",
}
CASES = [pytest.param(tid, name, marks=pytest.mark.xfail(reason=TRIPS[tid, name], strict=True))
         if (tid, name) in TRIPS else (tid, name)
         for tid in RIG_IDS for name in BASELINES if BY_ID[tid].family in baseline_tasks(name)]


@pytest.mark.slow
@pytest.mark.parametrize("task,name", CASES)
def test_a_shipped_baseline_with_its_rig_defaults_runs_10_s_without_a_hard_limit_trip(
        task, name):
    start = thesis_start() if task == TASK else None
    with lockstep(initial_q=start, task=task) as (emu, env):
        pol = make_baseline(name, env, **env.cal.policy_overrides(name))
        res = run_policy(env, lambda obs: pol.predict(obs, deterministic=True)[0],
                         duration_s=SECONDS, preflight_s=0.2,
                         reset_policy=getattr(pol, "reset", None))
    assert res.counts.get("trip_hard_limit", 0) == 0, res.reason
    assert not res.terminated, res.reason
    assert res.steps == int(SECONDS * env.control_hz)


def test_the_rig_defaults_apply_under_the_users_set():
    from octarm_gym.hardware.calibration import load_calibration

    cal = load_calibration()
    assert cal.policy_overrides("sliding_mode_boundary_layer") == {"boundary_layer_factor": 3.0}
    assert cal.policy_overrides("sliding_mode_boundary_layer", {"boundary_layer_factor": 2}) \
        == {"boundary_layer_factor": 2}
    assert cal.policy_overrides("computed_torque_pd") == {}
