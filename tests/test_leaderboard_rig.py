"""The leaderboard's ``rig`` scenario: each policy through the deploy stack against the
lockstep emulator (hardware/rig_env.py), with a hidden plant drawn per seed."""

from __future__ import annotations

import csv
import io
import json

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401  (registers the envs)
from octarm_gym.apps.leaderboard.config import load_config
from octarm_gym.apps.leaderboard.policies import PolicyEntry, default_registry
from octarm_gym.apps.leaderboard.report import collect_metadata, write_outputs
from octarm_gym.apps.leaderboard.runner import build_plan, run_episode, run_episodes
from octarm_gym.envs.tasks import BY_ID
from octarm_gym.evaluation.ranking import summarize_results
from octarm_gym.evaluation.rollout import rollout
from octarm_gym.hardware.rig_env import make_rig_env

TASK = "OctArm/ConfigTracking-v0"
KWARGS = {"trajectory": "sines", "episode_seconds": 0.3}


class Slam:
    """Full extension force on every section: the arm runs into its length limits."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        a = np.zeros(6)
        a[0::2] = 1.0
        return a, None


def _slam(env, **_):
    return Slam()


def _plan(registry=None, **select):
    registry = registry or default_registry()
    cfg = load_config(None, registry).select(registry, **select)
    return build_plan(cfg, registry)


def _rig_spec(plan, policy="computed_torque_pd"):
    return next(s for s in plan.specs if s.scenario == "rig" and s.policy == policy)


def test_rig_cell_is_deterministic_per_seed():
    plan = _plan(tasks=["tracking_sines"], scenarios=["rig"], policies=["computed_torque_pd"],
                 seeds=[3], episode_seconds=0.3)
    spec = _rig_spec(plan)
    assert spec.env_factory is not None
    a, b = run_episode(spec), run_episode(spec)
    assert a.metrics["status"] == "ok" and a.metrics["steps"] == 30
    assert a.metrics == b.metrics
    assert a.curve == b.curve


def test_a_slam_into_the_limits_is_a_safety_stop():
    entry = PolicyEntry("slam", _slam, tasks=("tracking",), kind="user")
    registry = default_registry([entry])
    plan = _plan(registry, tasks=["tracking_sines"], scenarios=["nominal", "rig"],
                 policies=["slam"], seeds=[0], episode_seconds=2.0)
    res = {s.scenario: run_episode(s) for s in plan.specs}
    rig = res["rig"].metrics
    assert rig["failed"] and rig["status"] == "failed"
    assert rig["failure_reason"].startswith("safety stop (hard_limit): ")
    assert rig["steps"] < 200  # stopped, not truncated
    # the simulator's own limits are not the supervisor's
    assert not str(res["nominal"].metrics["failure_reason"]).startswith("safety stop")


def test_hidden_plant_differs_per_seed_and_never_reaches_the_policy():
    sim = gym.make(TASK, **KWARGS).unwrapped
    nominal = sim.nominal_params
    masses = []
    for seed in (0, 1):
        env = make_rig_env(TASK, seed, KWARGS)
        try:
            obs, _ = env.reset(seed=seed)
            # what a policy sees: the nominal model, as the simulated task has it
            seen = env.unwrapped.nominal_model.params
            for name in ("mass", "ke", "kb"):
                np.testing.assert_array_equal(getattr(seen, name), getattr(nominal, name))
                np.testing.assert_array_equal(getattr(env.unwrapped.nominal_params, name),
                                              getattr(nominal, name))
            # the emulated plant (private to the rig env): not the nominal one
            plant = env._emu.rig.params
            assert not np.allclose(plant.mass, nominal.mass)
            assert not np.allclose(plant.ke, nominal.ke)
            masses.append(plant.mass.copy())
            # the episode is the simulated one of that seed: its trajectory, and the arm
            # starts at its q(0) (held by static pressures where they can hold it)
            sim_obs, _ = sim.reset(seed=seed)
            sl = sim.obs_slices
            np.testing.assert_array_equal(obs[sl["q_d"]], sim_obs[sl["q_d"]])
            np.testing.assert_array_equal(env._emu.rig.q0, sim.state["q"][0])
        finally:
            env.close()
    assert not np.allclose(masses[0], masses[1])


def test_rig_scenario_applies_only_to_rig_tasks():
    registry = default_registry()
    cfg = load_config(None, registry)
    for task, tc in cfg.tasks.items():
        if cfg.applies(task, "rig"):
            assert BY_ID[tc.env_id].rig
    assert not cfg.applies("reach", "rig") and not cfg.applies("spatial_tracking", "rig")
    assert cfg.applies("tracking_sines", "rig") and cfg.applies("teleop", "rig")
    assert cfg.applies("reach", "nominal")
    plan = _plan(registry, tasks=["tracking_sines", "reach"], scenarios=["nominal", "rig"],
                 policies=["zero"], seeds=[0, 1], episode_seconds=0.2)
    assert {(s.task, s.scenario) for s in plan.specs} == {
        ("tracking_sines", "nominal"), ("tracking_sines", "rig"), ("reach", "nominal")}
    assert ("reach", "rig") in plan.skipped_scenarios
    # the simulated cells are made by gymnasium.make, with the scenario's kwargs only
    assert all(s.env_factory is None and "rig" not in s.env_kwargs
               for s in plan.specs if s.scenario == "nominal")


def test_rig_cells_take_the_rig_settings_and_at_most_its_episodes():
    registry = default_registry()
    cfg = load_config(None, registry)
    cap = cfg.rig_options("rig")["episodes"]
    sel = cfg.select(registry, tasks=["tracking_sines"], scenarios=["nominal", "rig"],
                     policies=["sliding_mode_boundary_layer"], seeds=list(range(cap + 2)),
                     episode_seconds=0.2)
    plan = build_plan(sel, registry)
    by = {sc: [s for s in plan.specs if s.scenario == sc] for sc in ("nominal", "rig")}
    assert len(by["nominal"]) == cap + 2 and len(by["rig"]) == cap
    # the calibration's policy_defaults, as octarm deploy applies them
    from octarm_gym.hardware.calibration import load_calibration

    # the rig cell runs the calibration's policy_defaults (the boundary layer's factor 3 and
    # the plant-error feedback), the nominal cell the baseline's own YAML
    assert by["rig"][0].overrides == load_calibration().policy_overrides(
        "sliding_mode_boundary_layer")
    assert by["rig"][0].overrides["boundary_layer_factor"] == 3.0
    assert by["nominal"][0].overrides == {}


def test_rig_cells_in_every_output(tmp_path):
    plan = _plan(tasks=["tracking_sines"], scenarios=["nominal", "rig"], policies=["zero"],
                 seeds=[0], episode_seconds=0.2)
    outcome = run_episodes(plan.specs, workers=1, progress=False)
    rows = summarize_results(plan, outcome.results)
    meta = collect_metadata(plan, ["octarm", "leaderboard"], 1, 0.0, False,
                            len(outcome.results))
    write_outputs(tmp_path, plan, rows, outcome.results, meta)
    doc = json.loads((tmp_path / "leaderboard.json").read_text())
    assert {r["scenario"] for r in doc["summary"]} == {"nominal", "rig"}
    assert any(e["scenario"] == "rig" for e in doc["episodes"])
    csv_rows = list(csv.DictReader(io.StringIO((tmp_path / "leaderboard.csv").read_text())))
    assert {r["scenario"] for r in csv_rows} == {"nominal", "rig"}
    md = (tmp_path / "leaderboard.md").read_text()
    assert "|zero|tracking_sines|rig|" in md
    assert "Rows of `rig` run each policy through the OctArm's deploy stack" in md
    assert (tmp_path / "plots" / "bar_tracking_sines_rms_config_error.png").is_file()


def test_rig_env_refuses_simulator_kwargs():
    with pytest.raises(ValueError, match="describe the simulator"):
        make_rig_env(TASK, 0, {"actuation": "pneumatic"})
