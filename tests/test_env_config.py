"""The task configs as a schema: the packaged defaults validate and merge as plain YAML does;
a bad key or value of a file is one line naming that file, the line and the key (the
defaults file it came from, an override file, or ``config`` for a mapping)."""

from __future__ import annotations

import gymnasium as gym
import pytest
import yaml

import octarm_gym  # noqa: F401  (registers the env ids)
from octarm_gym.config import config_path
from octarm_gym.envs import config as C
from octarm_gym.envs.tasks import TASK_SPECS

TRACKING = "OctArm/ConfigTracking-v0"


@pytest.mark.parametrize("spec", TASK_SPECS, ids=[s.family for s in TASK_SPECS])
def test_the_packaged_defaults_validate_and_merge_as_yaml(spec):
    plain = {**yaml.safe_load(config_path(C.COMMON_FILE).read_text()),
             **yaml.safe_load(config_path(spec.yaml).read_text())}
    assert C.load_task_config(spec.family) == plain
    C.TaskSettings.model_validate(plain)


def test_an_override_file_names_its_line_and_key(tmp_path):
    path = tmp_path / "over.yaml"
    path.write_text("episode_seconds: 2.0\nreward:\n  error_scale: 0.1\n  errror_scale: 3\n")
    with pytest.raises(ValueError, match=rf"^{path}:4: key 'reward.errror_scale': unknown key; "
                                         r"did you mean 'error_scale'\?$"):
        gym.make(TRACKING, config=str(path))
    path.write_text("episode_seconds: 2.0\ncontrol_hz: 300\n")
    with pytest.raises(ValueError, match=rf"^{path}:2: key 'control_hz': must be a divisor of the "
                                         r"physics rate 1000 Hz, e\.g\. \[1000, .*\], got 300$"):
        gym.make(TRACKING, config=str(path))
    path.write_text("qd_max: {s: 1.0, k: -5}\n")
    with pytest.raises(ValueError, match=rf"^{path}:1: key 'qd_max.k': must be a positive "
                                         "number, got -5$"):
        gym.make(TRACKING, config=str(path))


def test_a_mapping_override_is_named_config():
    with pytest.raises(ValueError, match=r"^config: key 'obs_delay_steps': must be an integer "
                                         ">= 0, got -1$"):
        C.load_task_config("tracking", {"obs_delay_steps": -1})
    with pytest.raises(ValueError, match=r"^config: key 'mismatch_default': mismatch field must "
                                         r"be one of \['mass'.*got 'colour'$"):
        C.load_task_config("tracking", {"mismatch_default": {"colour": [0.9, 1.1]}})


def test_a_defaults_file_is_blamed_for_its_own_keys(tmp_path, monkeypatch):
    common = tmp_path / "common.yaml"
    common.write_text(config_path(C.COMMON_FILE).read_text().replace(
        "obs_delay_steps: 0 ", "obs_delay_steps: -2"))
    task = tmp_path / "tracking.yaml"
    task.write_text(config_path("tasks/tracking.yaml").read_text()
                    + "termination_penalty: lots\n")
    monkeypatch.setattr(C, "COMMON_FILE", str(common))
    monkeypatch.setitem(C.TASK_FILES, "tracking", str(task))
    n_task = len(task.read_text().splitlines())
    with pytest.raises(ValueError, match=rf"^{task}:{n_task}: key 'termination_penalty': must "
                                         "be 'auto' or a number >= 0, got 'lots'$"):
        gym.make(TRACKING)
    task.write_text(config_path("tasks/tracking.yaml").read_text())
    line = next(i for i, t in enumerate(common.read_text().splitlines(), 1)
                if t.startswith("obs_delay_steps"))
    with pytest.raises(ValueError, match=rf"^{common}:{line}: key 'obs_delay_steps'"):
        gym.make(TRACKING)
