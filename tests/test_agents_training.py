"""Training runs: a ~1k-step run per task writes a loadable run directory; --resume continues
the step count (and SAC's replay buffer); Ctrl-C and SIGKILL lose at most one checkpoint
interval and leave a run directory that loads and resumes."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from agents_fakes import tiny_config

import octarm_gym  # noqa: F401
from octarm_gym.agents.policy import load_run_policy
from octarm_gym.agents.run_dir import REPLAY, RunDir
from octarm_gym.agents.train import train

TESTS = Path(__file__).resolve().parent


def _check_loadable(run_dir: Path, cfg) -> None:
    env = gym.make(cfg.env_id, **cfg.env_kwargs)
    policy = load_run_policy(run_dir, env)
    obs, _ = env.reset(seed=3)
    for step in range(5):
        action, _ = policy.predict(obs, episode_start=np.array([step == 0]))
        assert env.action_space.contains(action)
        obs, *_ = env.step(action)
    batch, _ = policy.predict(np.stack([obs, obs]))
    assert batch.shape == (2, env.action_space.shape[0])
    with pytest.raises(ValueError, match="observation must have shape"):
        policy.predict(obs[:-1])
    env.close()


@pytest.mark.parametrize(("task", "algo", "residual"), [
    ("tracking", "ppo", False), ("self_motion_dynamic", "ppo", False),
    ("self_motion_kinematic", "ppo", False), ("teleop", "ppo", False), ("tracking", "sac", True)])
def test_a_short_run_writes_a_loadable_run_directory(tmp_path, task, algo, residual):
    cfg = tiny_config(task, algo, steps=1024, residual=residual, eval_freq=512,
                      eval_episodes=2, tensorboard=task == "tracking")
    result = train(cfg, tmp_path / "run", progress=False)
    run = RunDir(result.run_dir)
    assert result.status == "finished" and result.steps >= 1024
    info = run.read_info()
    assert info["status"] == "finished" and info["steps"] == result.steps
    assert info["interface"]["task"] == cfg.family
    for name in ("config.yml", "model.zip", "metrics.csv", "evaluations.csv", "run.json",
                 "training_curve.png"):
        assert (run.path / name).is_file(), name
    assert (run.path / "vecnormalize.pkl").is_file()
    assert (run.best / "model.zip").is_file()
    if task == "tracking":
        assert any(run.tensorboard.iterdir())
    steps = [s for s, _ in run.checkpoint_dirs()]
    assert steps[-1] == result.steps and len(steps) <= 2
    assert [int(r.split(",")[0]) for r in run.evaluations.read_text().splitlines()[1:]] \
        == [512, 1024]
    _check_loadable(run.path, cfg)


def test_resume_continues_the_step_count_and_the_replay_buffer(tmp_path):
    cfg = tiny_config("tracking", "sac", steps=512, checkpoint_freq=256)
    first = train(cfg, tmp_path / "run", progress=False)
    run = RunDir(first.run_dir)
    with open(run.latest_checkpoint()[1] / REPLAY, "rb") as fh:
        saved = pickle.load(fh)
    assert saved.size() * saved.n_envs == 512
    more = tiny_config("tracking", "sac", steps=1024, checkpoint_freq=256)
    second = train(more, run.path, resume=True, progress=False)
    assert (second.steps, second.session_steps) == (1024, 512)
    with open(run.latest_checkpoint()[1] / REPLAY, "rb") as fh:
        assert pickle.load(fh).size() * saved.n_envs == 1024  # the old transitions kept
    info = run.read_info()
    assert info["resumed_from"] == 512 and info["steps"] == 1024
    logged = [int(r.split(",")[0]) for r in run.metrics.read_text().splitlines()[1:]]
    assert logged == sorted(logged) and logged[-1] <= 1024
    # a resume may extend the budget, nothing else
    changed = tiny_config("tracking", "sac", steps=2048)
    changed.hyperparams["batch_size"] = 32
    with pytest.raises(ValueError, match="batch_size"):
        train(changed, run.path, resume=True, progress=False)
    with pytest.raises(ValueError, match="holds a run already"):
        train(more, run.path, progress=False)


pytestmark = [pytest.mark.slow, pytest.mark.training]

_SCRIPT = """
import sys
from agents_fakes import tiny_config
from octarm_gym.agents.train import train

cfg = tiny_config("tracking", "ppo", steps=10**7, checkpoint_freq=256)
train(cfg, sys.argv[1], progress=False)
"""


def _start(run_dir: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), os.environ.get(
        "PYTHONPATH", "")])}
    return subprocess.Popen([sys.executable, "-c", _SCRIPT, str(run_dir)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_checkpoints(run: RunDir, proc: subprocess.Popen, n: int) -> None:
    deadline = time.monotonic() + 120  # a guard against a hung child, not a timing check
    while len(run.checkpoint_dirs()) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no checkpoint written"
        time.sleep(0.05)


@pytest.mark.parametrize("sig", ["SIGINT", "SIGKILL"])
def test_a_killed_run_keeps_its_checkpoints_and_resumes(tmp_path, sig):
    run = RunDir(tmp_path / "run")
    proc = _start(run.path)
    try:
        _wait_for_checkpoints(run, proc, 2)
        os.kill(proc.pid, getattr(signal, sig))
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    step, _ = run.latest_checkpoint()
    info = json.loads(run.info.read_text())
    if sig == "SIGINT":  # stopped at the next step, with a checkpoint of that step
        assert info["status"] == "interrupted" and info["steps"] == step
    else:  # SIGKILL: the newest complete checkpoint, at most one interval behind
        assert info["status"] == "running" and step >= 512
    assert not list(run.checkpoints.glob("step_*/.*"))  # no half-written file in a checkpoint
    cfg = tiny_config("tracking", "ppo", steps=step + 256, checkpoint_freq=256)
    resumed = train(cfg, run.path, resume=True, progress=False)
    assert resumed.status == "finished" and resumed.steps >= step + 256
    assert resumed.session_steps == resumed.steps - step
    _check_loadable(run.path, cfg)
