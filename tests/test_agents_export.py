"""Exported policies: the ONNX file's actions equal the stable-baselines3 model's
deterministic actions (normalization folded in) to 1e-5 on 1000 observations, the ONNX
policy loads with onnxruntime alone (torch unimportable), TorchScript matches too."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from agents_fakes import tiny_config

import octarm_gym  # noqa: F401
from octarm_gym.agents.export import export_policy
from octarm_gym.agents.onnx_policy import OnnxPolicy
from octarm_gym.agents.policy import load_run_policy
from octarm_gym.agents.train import train

pytestmark = [pytest.mark.slow, pytest.mark.training]


@pytest.fixture(scope="module", params=[("ppo", False), ("sac", True)], ids=["ppo", "sac-residual"])
def run(request, tmp_path_factory):
    algo, residual = request.param
    cfg = tiny_config("tracking", algo, steps=1024, residual=residual)
    return train(cfg, tmp_path_factory.mktemp(algo) / "run", progress=False).run_dir, cfg


def _observations(env, policy, n=1000):
    """Observations around the normalization statistics (what the network sees varies)."""
    rng = np.random.default_rng(0)
    rms = policy.normalizer.obs_rms
    obs = rms.mean + np.sqrt(rms.var) * rng.standard_normal((n, rms.mean.shape[0])) * 2
    return np.clip(obs, env.observation_space.low, env.observation_space.high)


def _sb3_actions(sb3, obs):
    """The SB3 model's own deterministic actions on the normalized observations (not through
    our policy wrapper), before any residual."""
    raw, _ = sb3.model.predict(sb3.normalizer.normalize_obs(obs).astype(np.float32),
                               deterministic=True)
    return raw


def _exported(run, fmt: str):
    """The run exported as ``fmt``: the file, the task's env, the run's SB3 policy and
    observations around its normalization statistics."""
    run_dir, cfg = run
    env = gym.make(cfg.env_id, **cfg.env_kwargs)
    sb3 = load_run_policy(run_dir, env)
    return export_policy(run_dir, fmt), env, sb3, _observations(env, sb3)


def test_onnx_actions_equal_the_sb3_deterministic_actions(run):
    cfg = run[1]
    path, env, sb3, obs = _exported(run, "onnx")
    onnx = OnnxPolicy(path, env)
    raw = _sb3_actions(sb3, obs)
    if sb3.residual is not None:
        raw = sb3.residual.combine(raw, sb3.residual.base_action(obs))
    got, _ = onnx.predict(obs)
    assert got.shape == (1000, 6)
    assert np.max(np.abs(got - raw)) <= 1e-5
    assert np.std(got, axis=0).min() > 1e-4  # the actions vary: a real comparison
    assert onnx.metadata["env_id"] == cfg.env_id
    assert (onnx.metadata["residual"] is None) == (cfg.residual is None)
    single, _ = onnx.predict(obs[0])
    assert np.allclose(single, got[0], atol=1e-6)


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # torch 2.13 deprecates torch.jit
def test_torchscript_actions_equal_the_sb3_deterministic_actions(run):
    import torch

    path, env, sb3, obs = _exported(run, "torchscript")
    got = torch.jit.load(str(path))(torch.as_tensor(obs)).numpy()
    assert np.max(np.abs(got - _sb3_actions(sb3, obs))) <= 1e-5


def test_the_onnx_policy_needs_no_torch(run):
    run_dir, cfg = run
    path = export_policy(run_dir, "onnx", out=run_dir / "no_torch.onnx")
    code = (
        "import sys\n"
        "for m in ('torch', 'stable_baselines3'):\n"
        "    sys.modules[m] = None\n"
        "import gymnasium as gym, numpy as np, octarm_gym\n"
        "from octarm_gym.agents import load_policy\n"
        f"env = gym.make({cfg.env_id!r}, **{cfg.env_kwargs!r})\n"
        f"p = load_policy({str(path)!r}, env)\n"
        "obs, _ = env.reset(seed=0)\n"
        "a, _ = p.predict(obs)\n"
        "print(env.action_space.contains(a), type(p).__name__)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "OnnxPolicy"]


def test_the_export_command_checks_its_file(run, capsys):
    from octarm_gym.apps.cli import main

    run_dir, _ = run
    assert main(["export", str(run_dir), "--format", "onnx", "--out",
                 str(run_dir / "cli.onnx")]) == 0
    assert "(ok)" in capsys.readouterr().out
    assert main(["export", str(run_dir), "--checkpoint", "step_7"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "step_7" in err[0]


def test_an_onnx_policy_refuses_an_env_it_does_not_fit(run):
    run_dir, _ = run
    path = export_policy(run_dir, "onnx", out=run_dir / "fit.onnx")
    with pytest.raises(ValueError, match="control_dt"):
        OnnxPolicy(path, gym.make("OctArm/ConfigTracking-v0", control_hz=1000))
    with pytest.raises(ValueError, match="task"):
        OnnxPolicy(path, gym.make("OctArm/Teleop-v0"))


def test_a_shipped_run_loads_and_acts_as_the_run(run, tmp_path):
    from octarm_gym.agents.run_dir import RunDir

    run_dir, cfg = run
    shipped = RunDir(run_dir).ship(tmp_path / "shipped")
    assert not (shipped / "checkpoints").exists()
    assert sum(f.stat().st_size for f in shipped.iterdir()) < 2_000_000
    env = gym.make(cfg.env_id, **cfg.env_kwargs)
    original, copy = load_run_policy(run_dir, env), load_run_policy(shipped, env)
    obs = _observations(env, original, 50)
    assert np.array_equal(original.predict(obs)[0], copy.predict(obs)[0])


def test_a_chosen_checkpoint_ships_as_the_policy_and_is_recorded(run, tmp_path):
    import json

    from octarm_gym.agents.run_dir import RunDir

    run_dir, cfg = run
    rd = RunDir(run_dir)
    step, folder = rd.checkpoint_dirs()[0]
    shipped = rd.ship(tmp_path / "shipped", checkpoint=folder.name)
    assert json.loads((shipped / "run.json").read_text())["shipped"] == {
        "checkpoint": folder.name, "step": step}
    env = gym.make(cfg.env_id, **cfg.env_kwargs)
    at_step = load_run_policy(run_dir, env, checkpoint=folder.name)
    obs = _observations(env, at_step, 50)
    assert np.array_equal(at_step.predict(obs)[0],
                          load_run_policy(shipped, env).predict(obs)[0])
    with pytest.raises(ValueError, match="no best"):  # trained without evaluations
        rd.ship(tmp_path / "best", checkpoint="best")


def test_best_step_is_the_step_of_the_last_evaluation_marked_best(tmp_path):
    """Read back from ``evaluations.csv`` as training writes it (``_EvalLog``)."""
    from octarm_gym.agents.callbacks import Evaluation
    from octarm_gym.agents.run_dir import RunDir
    from octarm_gym.agents.train import _EvalLog

    run = RunDir(tmp_path / "run")
    run.path.mkdir()
    assert run.best_step() is None  # no evaluations yet
    log = _EvalLog(run, None, save_best=lambda: None)
    for step, rank, best in ((100, 0.5, True), (200, 0.7, False), (300, 0.4, True),
                             (400, 0.6, False)):
        log(step, Evaluation({"return": -rank}, (rank,), ""), best)
    assert run.best_step() == 300
