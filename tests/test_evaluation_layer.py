"""The evaluation layer below its users, the training job outside the CLI, one number
formatter, the typed policy interfaces and the one ``predict`` of the loaded agents."""

from __future__ import annotations

import ast
from types import SimpleNamespace

import numpy as np
import pytest
from test_layers import LAYERS, imports_of, package_modules

import octarm_gym.apps.leaderboard.report as report
from octarm_gym.agents.onnx_policy import OnnxPolicy
from octarm_gym.agents.policy import AgentPolicy, TrainedPolicy
from octarm_gym.envs.interfaces import Policy
from octarm_gym.evaluation.numbers import format_number

MODULES = package_modules()


def _imports(name: str) -> set[str]:
    return imports_of(name, MODULES[name])


def test_evaluation_sits_between_envs_and_baselines() -> None:
    assert LAYERS["envs"] < LAYERS["evaluation"] < LAYERS["baselines"] < LAYERS["agents"]
    evaluation = [n for n in MODULES if n.startswith("octarm_gym.evaluation.")]
    assert {"octarm_gym.evaluation.metrics", "octarm_gym.evaluation.rollout",
            "octarm_gym.evaluation.ranking", "octarm_gym.evaluation.seed_spread"} <= set(evaluation)
    for name in evaluation:
        above = [m for m in _imports(name)
                 if m.split(".")[1] in ("baselines", "agents", "hardware", "apps")]
        assert not above, (name, above)


@pytest.mark.parametrize("user", [
    "octarm_gym.apps.leaderboard.runner", "octarm_gym.apps.leaderboard.training_eval",
    "octarm_gym.apps.reproduce.chapter3", "octarm_gym.apps.commands.deploy",
    "octarm_gym.apps.commands.tune", "octarm_gym.apps.commands.evaluate"])
def test_the_users_score_with_the_evaluation_layer(user: str) -> None:
    found = _imports(user)
    assert any(m.startswith("octarm_gym.evaluation") for m in found), user
    assert not any(m in ("octarm_gym.apps.leaderboard.metrics", "octarm_gym.apps.rollout")
                   for m in found)


def test_no_module_imports_the_train_command() -> None:
    """The training job lives in apps/training_job.py; only the CLI loads the command."""
    users = [n for n in MODULES if "octarm_gym.apps.commands.train" in _imports(n)]
    assert users == []
    assert "octarm_gym.apps.training_job" in _imports("octarm_gym.apps.commands.tune")


def test_the_report_formats_numbers_with_the_one_formatter() -> None:
    assert not hasattr(report, "_g3")
    assert report.format_number is format_number
    assert format_number(1.23456) == "1.235" and format_number(float("nan")) == "-"


def test_the_leaderboard_registry_uses_the_policy_protocol() -> None:
    import octarm_gym.apps.leaderboard.policies as policies

    assert policies.Policy is Policy  # no second protocol of its own


SIGNATURE_MODULES = [
    "octarm_gym.evaluation.rollout", "octarm_gym.agents.policy", "octarm_gym.agents.onnx_policy",
    "octarm_gym.agents.interface", "octarm_gym.agents.residual", "octarm_gym.baselines.registry",
    "octarm_gym.baselines.floor", "octarm_gym.apps.leaderboard.policies",
    "octarm_gym.apps.leaderboard.user_policies"]


@pytest.mark.parametrize("name", SIGNATURE_MODULES)
def test_env_and_policy_parameters_are_typed(name: str) -> None:
    tree = ast.parse(MODULES[name].read_text())
    loose = [f"{fn.name}({a.arg})" for fn in ast.walk(tree)
             if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
             for a in fn.args.args + fn.args.kwonlyargs
             if a.arg in ("env", "policy", "policy_env") and a.annotation is not None
             and ast.unparse(a.annotation) == "Any"]
    assert loose == [], name


def test_loaded_agents_share_one_predict() -> None:
    assert TrainedPolicy.predict is AgentPolicy.predict
    assert OnnxPolicy.predict is AgentPolicy.predict
    assert "predict" not in vars(TrainedPolicy) and "predict" not in vars(OnnxPolicy)


class _Model:
    """A stand-in for an SB3 model: action = the first two observation entries, halved."""

    observation_space = SimpleNamespace(shape=(4,))
    action_space = SimpleNamespace(dtype=np.float32)

    def predict(self, x: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        assert x.dtype == np.float32 and x.ndim == 2
        return x[:, :2] * 0.5, None


class _Residual:
    """Base action 0.25, combined as base + agent (what the residual controller returns)."""

    def __init__(self) -> None:
        self.resets = 0
        self.starts: list = []

    def base_action(self, batch: np.ndarray, starts: np.ndarray | None) -> np.ndarray:
        self.starts.append(starts)
        return np.full((batch.shape[0], 2), 0.25)

    def combine(self, agent: np.ndarray, base: np.ndarray) -> np.ndarray:
        return agent + base

    def reset(self) -> None:
        self.resets += 1


def test_agent_predict_checks_the_observation_and_adds_the_residual() -> None:
    res = _Residual()
    pol = TrainedPolicy(_Model(), residual=res)  # type: ignore[arg-type]
    assert isinstance(pol, Policy)
    action, state = pol.predict(np.array([1.0, 2.0, 3.0, 4.0]), state="s")
    assert state == "s" and action.dtype == np.float32
    np.testing.assert_allclose(action, [0.75, 1.25])
    batch, _ = pol.predict(np.ones((3, 4)), episode_start=[True, False, True])
    assert batch.shape == (3, 2)
    np.testing.assert_array_equal(res.starts[-1], [True, False, True])
    with pytest.raises(ValueError, match=r"observation must have shape \(4,\) or \(batch, 4\)"):
        pol.predict(np.ones(5))
    pol.reset()
    assert res.resets == 1
