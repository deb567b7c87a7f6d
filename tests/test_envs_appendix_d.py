"""``model="appendix_d"``: the planar envs on the thesis's printed Appendix D model where it is
defined (tracking along (3.24)/(3.25), dynamic self-motion), clear errors elsewhere, a
termination with the reason when a run leaves its domain; ``octarm reproduce chapter3 --model
appendix_d`` in a quick profile."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import yaml

import octarm_gym  # noqa: F401  (registers the ids)
from octarm_gym.model.appendix_d import AppendixDModel

TRACK = "OctArm/ConfigTracking-v0"


def test_plant_and_nominal_model_are_the_printed_model():
    env = gym.make(TRACK, model="appendix_d", trajectory="thesis_exp")
    u = env.unwrapped
    assert isinstance(u.nominal_model, AppendixDModel)
    assert isinstance(u._core._shared_plant, AppendixDModel)
    # holding the printed model's static force keeps the arm at rest: the plant is that model
    q = np.array([0.3, 3.0, 0.3, 3.0, 0.3, 3.0])  # (its static force is within tau_max here)
    tau = u.nominal_model.inverse_dynamics(q, np.zeros(6), np.zeros(6))
    assert np.all(np.abs(tau) < u.action_scale)
    env.reset(seed=0, options={"q": q, "qd": np.zeros(6)})
    for _ in range(5):
        _, _, terminated, _, _ = env.step((tau / u.action_scale).astype(np.float64))
    assert not terminated
    np.testing.assert_allclose(u.state["q"][0], q, atol=1e-9)
    mismatch = gym.make(TRACK, model="appendix_d", mismatch=True).unwrapped
    mismatch.reset(seed=1)
    assert isinstance(mismatch._core._plants[0], AppendixDModel)


def test_leaving_the_domain_terminates_with_the_reason():
    env = gym.make(TRACK, model="appendix_d")
    env.reset(seed=0, options={"q": [0.35, 0.13, 0.35, 2.0, 0.4, 3.0],
                               "qd": [0.0, -5.0, 0.0, 0.0, 0.0, 0.0]})
    obs, reward, terminated, _, info = env.step(np.zeros(6, np.float32))
    assert terminated
    assert info["termination_reason"].startswith("diverged: left the Appendix D model's domain")
    assert np.all(np.isfinite(obs)) and reward < 0


@pytest.mark.parametrize(("env_id", "kwargs", "match"), [
    (TRACK, {"trajectory": "sines"}, r"undefined near k = 0 .* trajectory 'sines' crosses"),
    ("OctArm/Teleop-v0", {}, r"model must be one of \['pcc'\]"),
    ("OctArm/Reach-v0", {}, r"model must be one of \['pcc'\]"),
    ("OctArm/SelfMotion-v0", {}, r"needs a planar dynamic level"),
    (TRACK, {"model": "maple"}, r"model must be one of \['pcc', 'appendix_d'\]"),
])
def test_where_it_is_not_defined_construction_fails_clearly(env_id, kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, **{"model": "appendix_d", **kwargs})


def test_dynamic_self_motion_runs_on_it():
    env = gym.make("OctArm/SelfMotion-v0", level="dynamic", model="appendix_d",
                   episode_seconds=0.05)
    obs, info = env.reset(seed=0)
    assert isinstance(env.unwrapped.nominal_model, AppendixDModel)
    assert np.all(np.abs(obs[1:6:2]) >= 0.1)
    _, _, terminated, truncated, _ = env.step(np.zeros(6, np.float32))
    assert env.observation_space.contains(obs)


def test_chapter3_reproduction_runs_on_appendix_d(tmp_path):
    from octarm_gym.apps.reproduce import chapter3
    from octarm_gym.config import load_yaml

    cfg = load_yaml(chapter3.CONFIG)
    cfg["scenarios"] = {"sim_exact": {**cfg["scenarios"]["sim_exact"], "quick_seconds": 0.02}}
    cfg["controllers"] = {k: cfg["controllers"][k] for k in ("pd", "smc_boundary_layer")}
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(cfg))
    summary = chapter3.run(tmp_path / "out", quick=True, config=path, model="appendix_d")
    assert summary["model"] == "appendix_d" and summary["quick"]
    runs = summary["runs"]["sim_exact"]
    assert set(runs) == {"pd", "smc_boundary_layer"}
    for numbers in runs.values():
        m = numbers["metrics"]
        assert m["steps"] >= 1 and (m["seconds"] == pytest.approx(0.02) or m["failed"])
        assert np.isfinite(m["rms_config_error"])
    for name in summary["figures"]:
        assert (tmp_path / "out" / name).stat().st_size > 1000
    json.dumps(summary, allow_nan=False)
    with pytest.raises(ValueError, match="model must be one of"):
        chapter3.run(tmp_path / "x", quick=True, config=path, model="maple")
