"""The agents trained for the rig: the actuator mismatch they train on, the validation seeds
that choose their checkpoints, and each shipped one deployed twice on the emulator."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import yaml
from agents_fakes import tiny_config

import octarm_gym  # noqa: F401  (registers the envs)
from octarm_gym.agents.zoo import shipped_run
from octarm_gym.apps.cli import main
from octarm_gym.apps.leaderboard.config import load_config
from octarm_gym.apps.leaderboard.policies import default_registry
from octarm_gym.config import load_yaml
from octarm_gym.hardware.emulator import Emulator, EmulatorConfig

TRACKING = "OctArm/ConfigTracking-v0"
# shipped agent -> (task id, deploy kwargs, emulator overrides)
RIG_AGENTS = {
    "ppo_residual_tracking_rig": (TRACKING, ["--trajectory", "sines"],
                                  {"initial": "start", "trajectory": "sines"}),
    "ppo_self_motion_dynamic_rig": ("OctArm/SelfMotion-v0", ["--task-set", "level=dynamic"],
                                    {"initial": "rest"}),
}


# ---------------------------------------------------------------- the actuator mismatch
def _pressure_after_steps(mismatch, steps=3):
    env = gym.make(TRACKING, trajectory="sines", actuation="pneumatic", mismatch=mismatch)
    env.reset(seed=0)
    for _ in range(steps):
        env.step(np.full(6, 0.3, dtype=np.float32))
    return env.unwrapped._core.pressure[0].copy(), env.unwrapped._core.actuator_factors


def test_a_slower_lag_and_a_regulator_gain_change_the_simulated_pressures():
    nominal, _ = _pressure_after_steps({"mass": [1.0, 1.0]})
    slow, factors = _pressure_after_steps({"mass": [1.0, 1.0], "time_constant": [2.0, 2.0]})
    assert np.allclose(factors["time_constant"], 2.0)
    p_bias = 3.0e5  # configs/tasks/common.yaml
    # a lag twice as long: the pressures moved less far from the bias in the same time
    assert np.all(np.abs(slow - p_bias) <= np.abs(nominal - p_bias) + 1e-6)
    assert np.abs(slow - p_bias).sum() < 0.9 * np.abs(nominal - p_bias).sum()
    strong, factors = _pressure_after_steps({"mass": [1.0, 1.0], "force_gain": [1.1, 1.1]},
                                            steps=50)  # settled (10 lags)
    settled, _ = _pressure_after_steps({"mass": [1.0, 1.0]}, steps=50)
    assert np.allclose(factors["force_gain"], 1.1)
    assert np.all(strong >= settled)  # the regulators deliver 1.1 x what is asked (<= p_max)
    assert np.any(strong > 1.05 * settled)
    assert np.all(strong <= 6.0e5 + 1e-6)


def test_the_actuator_factors_are_drawn_per_episode_within_their_ranges():
    env = gym.make(TRACKING, actuation="pneumatic",
                   mismatch={"time_constant": [0.8, 1.6], "force_gain": [0.95, 1.05]})
    draws = []
    for seed in range(3):
        env.reset(seed=seed)
        f = env.unwrapped._core.actuator_factors
        draws.append(f["time_constant"][0].copy())
        assert np.all((f["time_constant"] >= 0.8) & (f["time_constant"] <= 1.6))
        assert np.all((f["force_gain"] >= 0.95) & (f["force_gain"] <= 1.05))
    assert not np.allclose(draws[0], draws[1])


def test_the_actuator_factors_need_pneumatic_actuation():
    with pytest.raises(ValueError, match="actuation='pneumatic'"):
        gym.make(TRACKING, mismatch={"time_constant": [0.8, 1.6]})


# ---------------------------------------------------------------- validation seeds
def test_the_validation_seeds_are_disjoint_from_the_test_seeds(tmp_path):
    lb = load_config(None, default_registry())
    assert lb.validation_seeds and not set(lb.validation_seeds) & set(lb.seeds)
    data = load_yaml("leaderboard.yaml")
    data["validation_seeds"] = [3, 1000]
    path = tmp_path / "lb.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match="disjoint"):
        load_config(path, default_registry())


def test_the_training_evaluation_runs_the_validation_seeds(tmp_path):
    from octarm_gym.apps.leaderboard.training_eval import LeaderboardEvaluator

    lb = load_config(None, default_registry())
    cfg = tiny_config("tracking", "ppo", eval_task="tracking_sines", eval_episodes=2,
                      eval_episode_seconds=0.5)
    cache = tmp_path / "reference.json"  # the baselines' scores, so none run here
    key = {"task": "tracking_sines", "scenario": "nominal",
           "seeds": list(lb.validation_seeds[:2]), "episode_seconds": 0.5}
    cache.write_text(json.dumps({"key": key, "policy": "computed_torque_pd",
                                 "scores": {"rms_config_error": 0.1}}))
    ev = LeaderboardEvaluator(cfg, cache=cache, workers=1)
    assert ev.selection.episode_seeds == lb.validation_seeds[:2]
    assert ev.reference_name == "computed_torque_pd"  # the cache matched: the same key


# ---------------------------------------------------------------- deployed on the emulator
@pytest.mark.parametrize("name", sorted(RIG_AGENTS))
def test_a_shipped_rig_agent_deploys_twice_on_one_emulator_without_a_hard_limit(
        name, tmp_path, capsys):
    task, extra, emulator = RIG_AGENTS[name]
    cfg = EmulatorConfig.load(hidden={"seed": 1}, **emulator)  # a hidden plant
    with Emulator(cfg, lockstep_hz=100) as emu:
        for run in range(2):
            args = ["deploy", "--policy", str(shipped_run(name)), "--task", task, "--target",
                    emu.uri, "--lockstep", "--duration", "3", "--preflight", "0.3",
                    "--no-progress", "--out", str(tmp_path), *extra]
            assert main(args + (["--arm"] if run else [])) == 0, capsys.readouterr().err
            out = capsys.readouterr().out
            assert "stopped by the safety supervisor" not in out, out
    runs = sorted(p for p in tmp_path.iterdir() if p.is_dir() and p.name != "latest")
    assert len(runs) == 2
    for run_dir in runs:
        summary = json.loads((run_dir / "summary.json").read_text())
        # the pre-flight passed (a refused one exits 2 before the run) and ran in full
        assert summary["preflight_steps"] == 30 and summary["steps"] == 300, summary
        assert summary["safety"].get("trip_hard_limit", 0) == 0, summary
        assert not summary["terminated"], summary["reason"]
