"""The task table (``envs/tasks.py``) is the one place that names a task: every task id string
appears in one non-test module, and every user of task lists reads the table."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
from test_layers import package_modules

import octarm_gym  # noqa: F401  (registers the envs)
from octarm_gym.envs.tasks import BY_FAMILY, ENV_IDS, RIG_IDS, TASK_SPECS, task_spec

ROOT = Path(__file__).resolve().parents[1]


def _code_strings(path: Path) -> list[str]:
    """The string constants of a module's code (docstrings left out: prose may name a task)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docs.add(id(body[0].value))
    return [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
            and isinstance(n.value, str) and id(n) not in docs]


def modules_naming(env_id: str) -> list[str]:
    return sorted(name for name, path in package_modules().items()
                  if any(env_id in s for s in _code_strings(path)))


def test_every_task_id_is_written_in_exactly_one_module() -> None:
    assert len(ENV_IDS) == 5
    for env_id in ENV_IDS:
        assert modules_naming(env_id) == ["octarm_gym.envs.tasks"], env_id


def test_the_check_sees_an_id_in_code_but_not_in_a_docstring(tmp_path: Path) -> None:
    src = tmp_path / "m.py"
    src.write_text('"""Runs OctArm/Reach-v0."""\nTASK = "OctArm/Reach-v0"\n')
    assert _code_strings(src) == ["OctArm/Reach-v0"]


def test_every_row_is_registered_and_builds_its_core() -> None:
    for spec in TASK_SPECS:
        env = gym.make(spec.id)
        core = env.unwrapped.core
        assert isinstance(core, spec.load_core())
        assert core.task == spec.family and core.env_id == spec.id
        assert gym.spec(spec.id).vector_entry_point == spec.vector_entry_point
        env.close()


def test_the_users_read_the_table() -> None:
    from octarm_gym.agents.config import ENV_FAMILIES, env_family
    from octarm_gym.apps.commands.deploy import TASK_IDS
    from octarm_gym.envs.config import TASK_FILES, TASKS
    from octarm_gym.evaluation.metrics import KEY_METRICS, TASK_METRICS, metric_names

    assert ENV_FAMILIES == {s.id: s.family for s in TASK_SPECS}
    assert env_family("OctArm/SpatialTracking-v0") == "spatial_tracking"
    assert TASK_IDS == RIG_IDS == tuple(s.id for s in TASK_SPECS if s.rig)
    assert TASKS == tuple(BY_FAMILY) and TASK_FILES["reach"] == "tasks/reach.yaml"
    for spec in TASK_SPECS:
        assert TASK_METRICS[spec.family] == spec.metrics
        assert KEY_METRICS[spec.family] == spec.key_metrics
        assert set(spec.key_metrics) <= set(metric_names(spec.family))


def test_task_spec_lookup() -> None:
    assert task_spec("teleop") is task_spec("OctArm/Teleop-v0")
    try:
        task_spec("OctArm/Nope-v0")
    except ValueError as exc:
        assert "OctArm/ConfigTracking-v0" in str(exc)
    else:  # pragma: no cover
        raise AssertionError("no ValueError")


def test_the_table_imports_no_env_gymnasium_or_model() -> None:
    """The utility layer reads the table: importing it loads nothing heavy."""
    code = ("import sys\nfor m in ('gymnasium', 'torch', 'stable_baselines3'):\n"
            "    sys.modules[m] = None\n"
            "import octarm_gym.envs.tasks\n"
            "print(sorted(m for m in sys.modules if m.startswith('octarm_gym.')))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(["octarm_gym.envs",
                                      "octarm_gym.envs.tasks", "octarm_gym.registration"])
