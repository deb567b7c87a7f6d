"""Agent configs (configs/agents/*.yml, rl-zoo3's format): the shipped ones validate and
round-trip; a bad config fails before training, naming the key and the allowed values; the
CLI reports it as one line with exit code 2."""

from __future__ import annotations

import copy

import pytest
import yaml

from octarm_gym.agents.config import (
    agent_config_names,
    apply_overrides,
    load_agent_config,
    parse_agent_config,
    parse_literal,
)
from octarm_gym.agents.residual import combine_residual

TINY = {
    "OctArm/ConfigTracking-v0": {
        "n_envs": 2, "n_timesteps": 256, "policy": "MlpPolicy", "normalize": True,
        "n_steps": 64, "batch_size": 64, "learning_rate": "lin_1e-3",
        "policy_kwargs": "dict(net_arch=dict(pi=[16], vf=[16]), activation_fn=nn.ReLU)",
        "env_kwargs": {"episode_seconds": 0.5},
    },
    "octarm": {"algo": "ppo", "eval_freq": 0},
}


def test_every_shipped_config_validates_and_round_trips():
    names = agent_config_names()
    assert {"ppo_tracking", "ppo_self_motion_dynamic", "ppo_teleop", "ppo_residual_tracking",
            "sac_residual_tracking"} <= set(names)
    for name in names:
        cfg = load_agent_config(name)
        again = parse_agent_config(yaml.safe_load(cfg.to_yaml()), name=name)
        assert again.to_dict() == cfg.to_dict(), name
        assert again.differences(cfg) == []
        assert cfg.n_timesteps > 0 and cfg.algo in ("ppo", "sac", "td3")
        assert "learning_rate" in cfg.algo_kwargs()


def test_rl_zoo3_strings_are_read_as_literals():
    cfg = parse_agent_config(copy.deepcopy(TINY))
    pk = cfg.policy_kwargs()
    import torch.nn as nn

    assert pk == {"net_arch": {"pi": [16], "vf": [16]}, "activation_fn": nn.ReLU}
    lr = cfg.algo_kwargs()["learning_rate"]
    assert lr(1.0) == pytest.approx(1e-3) and lr(0.5) == pytest.approx(5e-4)
    assert cfg.normalize_kwargs == {}
    with pytest.raises(ValueError, match="not allowed"):
        parse_literal("__import__('os').system('true')", "policy_kwargs")
    with pytest.raises(ValueError, match="not allowed"):
        parse_literal("dict(net_arch=open('x'))", "policy_kwargs")


def _bad(path: list[str], value, remove: bool = False) -> dict:
    data = copy.deepcopy(TINY)
    node = data
    for p in path[:-1]:
        node = node[p]
    if remove:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


ENV = "OctArm/ConfigTracking-v0"
BAD = [
    (_bad([ENV, "n_stepz"], 64), ["n_stepz", "did you mean 'n_steps'"]),
    (_bad([ENV, "n_steps"], "many"), ["key 'OctArm/ConfigTracking-v0.n_steps': must be int, "
                                       "got 'many'"]),
    (_bad([ENV, "learning_rate"], "fast"), ["learning_rate", "lin_<number>"]),
    (_bad([ENV, "policy"], "CnnPolicy"), ["unknown policy 'CnnPolicy'", "MlpPolicy"]),
    (_bad([ENV, "policy_kwargs"], "dict(net_arhc=[8])"), ["net_arhc", "net_arch"]),
    (_bad([ENV, "policy_kwargs"], "dict(activation_fn=nn.Swish)"), ["nn.Swish"]),
    (_bad([ENV, "normalize"], {"norm_obz": True}), ["norm_obz", "norm_obs"]),
    (_bad([ENV, "noise_type"], "normal"), ["noise_type", "allowed keys"]),  # PPO: no noise
    (_bad([ENV, "n_timesteps"], None, remove=True), ["n_timesteps': missing"]),
    (_bad(["octarm", "algo"], "dqn"), ["unknown algorithm 'dqn'", "'ppo'", "'sac'"]),
    (_bad(["octarm", "eval_freq"], "often"), ["key 'octarm.eval_freq'", "valid integer"]),
    (_bad(["octarm", "evall_freq"], 5), ["'octarm.evall_freq'", "did you mean 'eval_freq'"]),
    (_bad([ENV, "env_wrapper"], [{"my.Wrapper": {}}]), ["unknown wrapper 'my.Wrapper'"]),
    (_bad([ENV, "env_wrapper"], [{"octarm_gym.agents.residual_env.ResidualAction":
                                  {"residual_to": "teleop_feedback_linearization",
                                   "residual_scale": 0.1}}]),
     ["teleop_feedback_linearization", "computed_torque_pd"]),
    (_bad([ENV, "env_wrapper"], [{"octarm_gym.agents.residual_env.ResidualAction":
                                  {"residual_to": "computed_torque_pd", "residual_scale": -1}}]),
     ["residual_scale must be a number > 0"]),
]


@pytest.mark.parametrize(("data", "words"), BAD, ids=[w[0] for _, w in BAD])
def test_a_bad_config_names_the_key_and_the_allowed_values(data, words):
    with pytest.raises(ValueError) as exc:
        parse_agent_config(data, source="bad.yml")
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


def test_a_bad_config_file_names_the_line_and_the_key(tmp_path):
    text = ("OctArm/ConfigTracking-v0:\n  n_timesteps: 100\n  env_wrapper:\n"
            "    - octarm_gym.agents.residual_env.ResidualAction:\n"
            "        residual_to: computed_torque_pd\n        residual_scale: 0\n"
            "octarm:\n  algo: ppo\n  seed: -1\n")
    (tmp_path / "bad.yml").write_text(text)
    with pytest.raises(ValueError, match=rf"^{tmp_path}/bad.yml:9: key 'octarm.seed': Input "
                                         "should be greater than or equal to 0, got -1$"):
        load_agent_config(tmp_path / "bad.yml")
    (tmp_path / "bad.yml").write_text(text.replace("seed: -1", "seed: 1"))
    with pytest.raises(ValueError, match=rf"^{tmp_path}/bad.yml:6: key 'OctArm/ConfigTracking-v0"
                                         r"\.env_wrapper\.0\.octarm_gym.*residual_scale': "
                                         "residual_scale must be a number > 0, got 0"):
        load_agent_config(tmp_path / "bad.yml")


PPO_TEXT = ("OctArm/ConfigTracking-v0:\n  n_timesteps: 100\n  gamma: 0.9\n"
            "  policy_kwargs: \"dict(net_arch=[8])\"\noctarm:\n  algo: ppo\n")
SAC_TEXT = ("OctArm/ConfigTracking-v0:\n  n_timesteps: 100\n  train_freq: [4, episode]\n"
            "octarm:\n  algo: sac\n")


@pytest.mark.parametrize(("text", "old", "new", "error"), [
    (PPO_TEXT, "gamma: 0.9", "gamma: .inf", r"3: key 'OctArm/ConfigTracking-v0\.gamma': must be "
                                              "float, got inf"),
    (PPO_TEXT, "[8])", "[8], ortho_init=1)", r"4: key 'OctArm/ConfigTracking-v0\.policy_kwargs"
                                             r"\.ortho_init': must be bool, got 1"),
    (SAC_TEXT, "episode", "hour", r"3: key 'OctArm/ConfigTracking-v0\.train_freq': unit must be "
                                  "'step' or 'episode', got 'hour'"),
], ids=["gamma", "policy_kwargs", "train_freq"])
def test_an_sb3_argument_error_names_the_line_and_the_key(tmp_path, text, old, new, error):
    path = tmp_path / "bad.yml"
    path.write_text(text)
    load_agent_config(path)  # valid as written
    path.write_text(text.replace(old, new))
    with pytest.raises(ValueError, match=rf"^{path}:{error}$"):
        load_agent_config(path)


def test_train_freq_pairs_reach_sb3_as_tuples(tmp_path):
    (tmp_path / "sac.yml").write_text(SAC_TEXT)
    assert load_agent_config(tmp_path / "sac.yml").algo_kwargs()["train_freq"] == (4, "episode")


def test_the_hyperparameter_schema_is_the_algorithm_signature():
    import inspect

    from stable_baselines3 import PPO, SAC

    from octarm_gym.agents.config import hyperparams_schema, policy_kwargs_schema

    for algo, cls in (("ppo", PPO), ("sac", SAC)):
        keys = set(hyperparams_schema(algo).model_fields)
        assert {"n_timesteps", "policy_kwargs", "env_wrapper"} <= keys
        assert set(inspect.signature(cls.__init__).parameters) - keys <= {
            "self", "policy", "env", "tensorboard_log", "verbose", "seed", "device",
            "_init_setup_model", "action_noise", "rollout_buffer_class",
            "replay_buffer_class", "stats_window_size"}
    assert "noise_type" not in hyperparams_schema("ppo").model_fields
    assert {"noise_type", "train_freq"} <= set(hyperparams_schema("sac").model_fields)
    assert {"net_arch", "activation_fn", "log_std_init"} <= set(
        policy_kwargs_schema("ppo").model_fields)


def test_a_config_needs_one_env_block_and_the_octarm_block():
    with pytest.raises(ValueError, match="exactly one env id"):
        parse_agent_config({"octarm": {"algo": "ppo"}, "Pendulum-v1": {"n_timesteps": 1}})
    with pytest.raises(ValueError, match="missing the 'octarm' block"):
        parse_agent_config({ENV: {"n_timesteps": 1}})


def test_overrides_reach_nested_keys_and_the_octarm_block():
    data = apply_overrides(TINY, ["n_timesteps=1e3", "env_kwargs.trajectory=steps",
                                  "policy_kwargs.net_arch=[8, 8]", "octarm.eval_freq=100"])
    cfg = parse_agent_config(data)
    assert cfg.n_timesteps == 1000 and cfg.env_kwargs["trajectory"] == "steps"
    assert cfg.policy_kwargs()["net_arch"] == [8, 8] and cfg.run["eval_freq"] == 100
    with pytest.raises(ValueError, match="expected key=value"):
        apply_overrides(TINY, ["n_timesteps"])


def test_combine_residual_adds_the_scaled_action_and_clips():
    out = combine_residual([[1.0, -1.0, 0.5]], [[0.5, -0.95, 0.0]], 0.2)
    assert out[0].tolist() == pytest.approx([0.7, -1.0, 0.1])


@pytest.mark.parametrize(("text", "words"), [
    ("OctArm/ConfigTracking-v0: {n_timesteps: 100, n_stepz: 3}\noctarm: {algo: ppo}\n",
     ["n_stepz"]),
    ("OctArm/ConfigTracking-v0: {n_timesteps: 100}\noctarm: {algo: dqn}\n", ["dqn", "ppo"]),
    ("OctArm/ConfigTracking-v0: [unclosed\n", ["invalid YAML"]),
])
def test_the_cli_reports_a_bad_config_in_one_line(tmp_path, capsys, text, words):
    from octarm_gym.apps.cli import main

    path = tmp_path / "bad.yml"
    path.write_text(text)
    assert main(["train", str(path), "--out", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("octarm: error:"), err
    for w in words:
        assert w in err[0]
    assert not (tmp_path / "runs").exists()  # nothing created before the config is valid


def test_the_cli_reports_a_missing_config_and_a_bad_set(tmp_path, capsys):
    from octarm_gym.apps.cli import main

    assert main(["train", "no_such_config"]) == 2
    assert "no_such_config" in capsys.readouterr().err
    assert main(["train", "ppo_tracking", "--set", "env_kwargs.trajectory=zigzag",
                 "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "zigzag" in err[0]


@pytest.mark.slow
@pytest.mark.training
def test_rl_zoo3_trains_a_shipped_config(tmp_path):
    """rl-zoo3 reads our file as is (the octarm block ignored), the residual included."""
    import subprocess
    import sys

    from octarm_gym.config import config_path

    conf = config_path("agents/ppo_residual_tracking.yml")
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--gym-packages", "octarm_gym", "--env",
           "OctArm/ConfigTracking-v0", "--algo", "ppo", "--conf-file", str(conf), "-n", "256",
           "-f", str(tmp_path), "--seed", "0", "--eval-freq", "-1",
           "-params", "n_envs:2", "n_steps:64", "batch_size:64"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "ResidualAction" in out.stdout  # rl-zoo3 printed the env_wrapper it applied
    saved = list(tmp_path.glob("ppo/OctArm-ConfigTracking-v0_*/OctArm-ConfigTracking-v0.zip"))
    assert len(saved) == 1
