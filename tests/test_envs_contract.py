"""Registration, the INTERFACES.md contract (attributes, layouts, info keys) and kwarg validation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym
from octarm_gym.envs.tasks import ENV_IDS
from octarm_gym.registration import register_envs

IDS = sorted(ENV_IDS)
LAYOUTS = {
    ("OctArm/ConfigTracking-v0", None): [("q", 6), ("qd", 6), ("q_d", 6), ("qd_d", 6),
                                         ("qdd_d", 6)],
    ("OctArm/SelfMotion-v0", "dynamic"): [("q", 6), ("qd", 6), ("tip", 2), ("tip_target", 2),
                                          ("shape_goal", 6), ("goal_mask", 6)],
    ("OctArm/SelfMotion-v0", "kinematic"): [("q", 6), ("tip", 3), ("tip_target", 3),
                                            ("shape_goal", 6), ("goal_mask", 6)],
    ("OctArm/Teleop-v0", None): [("q", 6), ("qd", 6), ("x_master", 2), ("xd_master", 2),
                                 ("xdd_master", 2), ("x_slave", 2), ("e2", 2)],
    ("OctArm/Reach-v0", None): [("q", 6), ("qd", 6), ("tip", 2), ("target", 2),
                                ("obstacles", 3)],
}
COMMON_INFO = {"time", "tau", "tau_command", "action_clipped", "action_nonfinite",
               "termination_reason"}
TASK_INFO = {"tracking": {"config_error"}, "self_motion": {"tip_drift", "shape_error"},
             "teleop": {"e1", "e2", "beta", "y_a"}, "reach": {"tip_error", "clearance"}}


def test_registration_uses_string_entry_points_and_is_idempotent():
    register_envs()
    register_envs()
    for env_id in IDS:
        spec = gym.spec(env_id)
        assert isinstance(spec.entry_point, str) and spec.entry_point.startswith("octarm_gym.envs.")
        assert isinstance(spec.vector_entry_point, str)
    assert octarm_gym.register_envs is register_envs


def test_unknown_id_gives_gymnasium_error():
    with pytest.raises(gym.error.Error, match="doesn't exist"):
        gym.make("OctArm/NoSuchTask-v0")


@pytest.mark.parametrize(("env_id", "level"), list(LAYOUTS))
def test_observation_layout_attributes_and_info_keys(env_id, level):
    kwargs = {"level": level} if level else {}
    env = gym.make(env_id, **kwargs)
    u = env.unwrapped
    start = 0
    for name, size in LAYOUTS[(env_id, level)]:
        assert u.obs_slices[name] == slice(start, start + size), name
        start += size
    assert list(u.obs_slices) == [n for n, _ in LAYOUTS[(env_id, level)]]
    assert env.observation_space.shape == (start,)
    assert env.action_space.shape == (6,)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    assert u.control_dt == pytest.approx(0.01) and u.physics_dt == pytest.approx(1e-3)
    assert u.task in ("tracking", "self_motion", "teleop", "reach")
    if level == "kinematic":
        assert u.nominal_model is None and u.mode == "general"
        np.testing.assert_array_equal(u.action_scale, [0.1, 2.0, 0.5, 0.1, 2.0, 0.5])
    else:
        np.testing.assert_array_equal(u.action_scale, u.nominal_params.tau_max)
        assert u.nominal_model.params is u.nominal_params
    if u.task == "teleop":
        assert u.master_gains == {"k1": 3.0, "k2": 10.0}
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float64 and env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(0.1 * env.action_space.sample())
    assert set(info) == COMMON_INFO | TASK_INFO[u.task]
    assert isinstance(reward, float) and isinstance(terminated, bool)
    assert info["time"] == pytest.approx(0.01)
    assert info["tau"].shape == (6,) and info["termination_reason"] is None


def test_make_vec_vector_entry_point_builds_the_batched_env():
    from octarm_gym.envs.base import OctArmVectorEnv

    venv = gym.make_vec("OctArm/ConfigTracking-v0", num_envs=3,
                        vectorization_mode="vector_entry_point", trajectory="sines")
    assert isinstance(venv.unwrapped, OctArmVectorEnv)
    obs, info = venv.reset(seed=1)
    assert obs.shape == (3, 30)
    obs, rew, term, trunc, info = venv.step(venv.action_space.sample())
    assert rew.shape == (3,) and info["config_error"].shape == (3, 6)
    assert info["_config_error"].all()
    assert venv.unwrapped.obs_slices["q_d"] == slice(12, 18)


def test_control_hz_1000_and_episode_length():
    env = gym.make("OctArm/ConfigTracking-v0", control_hz=1000, episode_seconds=0.005)
    u = env.unwrapped
    assert u.control_dt == pytest.approx(1e-3) and u.n_substeps == 1 and u.max_steps == 5
    env.reset(seed=0)
    for i in range(5):
        _, _, terminated, truncated, info = env.step(np.zeros(6, np.float32))
        assert not terminated
        assert truncated == (i == 4)
    assert info["time"] == pytest.approx(0.005)


@pytest.mark.parametrize(("env_id", "kwargs", "match"), [
    ("OctArm/ConfigTracking-v0", {"trajectory": "circle"}, r"trajectory must be one of .*thesis_sim"),
    ("OctArm/Teleop-v0", {"trajectory": "thesis_sim"}, r"trajectory must be one of .*random"),
    ("OctArm/ConfigTracking-v0", {"episode_seconds": -1.0}, r"episode_seconds must be a positive"),
    ("OctArm/ConfigTracking-v0", {"episode_seconds": 0}, r"episode_seconds"),
    ("OctArm/SelfMotion-v0", {"mode": "cx"}, r"mode must be one of \['cc', 'cl', 'co', 'general'\]"),
    ("OctArm/SelfMotion-v0", {"level": "quantum"}, r"level must be one of"),
    ("OctArm/SelfMotion-v0", {"level": "dynamic", "mode": "cc"}, r"mode applies to level='kinematic'"),
    ("OctArm/SelfMotion-v0", {"actuation": "pneumatic"}, r"actuation needs level='dynamic'"),
    ("OctArm/SelfMotion-v0", {"mismatch": True}, r"mismatch needs level='dynamic'"),
    ("OctArm/SelfMotion-v0", {"trajectory": "thesis_sim"}, r"has no desired trajectory"),
    ("OctArm/ConfigTracking-v0", {"colour": "red"}, r"unknown keyword argument\(s\) \['colour'\]"),
    ("OctArm/ConfigTracking-v0", {"control_hz": 300}, r"control_hz must be a divisor of .*1000"),
    ("OctArm/ConfigTracking-v0", {"actuation": "hydraulic"},
     r"actuation must be one of \['torque', 'pneumatic'\]"),
    ("OctArm/ConfigTracking-v0", {"obs_delay_steps": -1}, r"obs_delay_steps must be an integer >= 0"),
    ("OctArm/ConfigTracking-v0", {"noise_snr_db": "loud"}, r"noise_snr_db"),
    ("OctArm/ConfigTracking-v0", {"mismatch": {"colour": [0.9, 1.1]}}, r"mismatch field must be one of"),
    ("OctArm/ConfigTracking-v0", {"mismatch": {"mass": [1.2, 0.8]}}, r"low <= high"),
    ("OctArm/ConfigTracking-v0", {"plant_scale": {"mass": -1}}, r"plant_scale\['mass'\]"),
    ("OctArm/ConfigTracking-v0", {"gravity": "down"}, r"gravity must be a bool or a pair"),
    ("OctArm/ConfigTracking-v0", {"config": {"reward": {"colour": 1}}},
     r"config: key 'reward.colour': unknown key; allowed keys are \['action_weight'"),
    ("OctArm/Teleop-v0", {"master_model": "magic"}, r"master_model must be one of"),
    ("OctArm/ConfigTracking-v0", {"render_mode": "ascii"}, r"render_mode must be one of"),
])
@pytest.mark.filterwarnings("ignore:.*render_mode='ascii'")
def test_bad_kwargs_raise_clear_errors_at_construction(env_id, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **kwargs)


def test_bad_reset_option_and_vector_seed_list():
    env = gym.make("OctArm/ConfigTracking-v0")
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(seed=0, options={"speed": 1})
    obs, _ = env.reset(seed=0, options={"q": [0.36, 1.0, 0.35, 2.0, 0.4, 3.0]})
    np.testing.assert_allclose(obs[:6], [0.36, 1.0, 0.35, 2.0, 0.4, 3.0])
    venv = gym.make_vec("OctArm/ConfigTracking-v0", num_envs=2,
                        vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="seeds"):
        venv.reset(seed=[1, 2, 3])
