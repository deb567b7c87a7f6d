"""The leaderboard config: validation, selection, the shipped configs/leaderboard.yaml."""

from __future__ import annotations

import functools

import pytest
from leaderboard_fakes import ZeroPolicy, _make, fake_config, fake_registry

from octarm_gym.apps.leaderboard.config import load_config, parse_config
from octarm_gym.apps.leaderboard.policies import PolicyEntry, PolicyRegistry
from octarm_gym.baselines import BASELINES as BASELINE_NAMES
from octarm_gym.config import load_yaml


@pytest.fixture
def registry():
    return fake_registry()


def test_fake_config_parses_and_selects(registry):
    cfg = parse_config(fake_config(), registry)
    assert list(cfg.tasks) == ["tracking_sines", "self_motion", "teleop"]
    assert list(cfg.scenarios) == ["nominal", "mismatch", "noise", "pneumatic"]
    assert cfg.policies["p_control"] == {"gain": 5.0} and cfg.policies["tracking_only"] == {}
    assert cfg.episode_seeds == (0, 1)
    sel = cfg.select(registry, tasks=["teleop"], policies=["random", "zero"],
                     scenarios=["noise"], seeds=[7, 8, 9])
    assert list(sel.tasks) == ["teleop"] and list(sel.policies) == ["random", "zero"]
    assert list(sel.scenarios) == ["noise"]
    assert sel.episode_seeds == (7, 8, 9)  # --seeds alone: one episode per seed
    assert cfg.select(registry, episodes=1).episode_seeds == (0,)
    assert cfg.select(registry, episode_seconds=0.1).episode_seconds == 0.1


def test_quick_profile_then_explicit_options(registry):
    cfg = parse_config(fake_config(), registry)
    q = cfg.select(registry, quick=True)
    assert q.episode_seeds == (0,) and q.episode_seconds == 0.2
    assert list(q.scenarios) == ["nominal", "noise"]
    assert list(q.tasks) == list(cfg.tasks)
    q2 = cfg.select(registry, quick=True, seeds=[3, 4], scenarios=["pneumatic"])
    assert q2.episode_seeds == (3, 4) and list(q2.scenarios) == ["pneumatic"]


@pytest.mark.parametrize("kind, kwargs, valid", [
    ("task", {"tasks": ["tracking_sines", "walking"]}, "'tracking_sines', 'self_motion', "
                                                        "'teleop'"),
    ("scenario", {"scenarios": ["windy"]}, "'nominal', 'mismatch', 'noise', 'pneumatic'"),
    ("policy", {"policies": ["ppo"]}, "'p_control', 'tracking_only', 'zero', 'random'"),
])
def test_unknown_names_list_the_valid_ones(registry, kind, kwargs, valid):
    cfg = parse_config(fake_config(), registry)
    with pytest.raises(ValueError, match=f"unknown {kind}") as exc:
        cfg.select(registry, **kwargs)
    assert valid in str(exc.value)


def test_invalid_configs_fail_at_load(registry):
    with pytest.raises(ValueError, match=r"key 'episdoes': unknown key; did you mean 'episodes'\?"):
        parse_config(fake_config(episdoes=3), registry)
    bad = fake_config()
    bad["policies"]["ppo"] = {}
    with pytest.raises(ValueError, match="unknown policy 'ppo'; valid policies are"):
        parse_config(bad, registry)
    bad = fake_config()
    bad["tasks"]["teleop"]["rank_by"] = "speed"
    with pytest.raises(ValueError, match="rank_by': unknown metric 'speed'"):
        parse_config(bad, registry)
    bad = fake_config()
    bad["tasks"]["teleop"]["env"] = "x"
    with pytest.raises(ValueError, match=r"key 'tasks.teleop.env': unknown key; did you mean 'env_id'\?"):
        parse_config(bad, registry)
    with pytest.raises(ValueError, match="3 episodes need at least 3 seeds"):
        parse_config(fake_config(seeds=[0, 1], episodes=3), registry)
    with pytest.raises(ValueError, match="seeds must be distinct"):
        parse_config(fake_config(seeds=[0, 0]), registry)
    with pytest.raises(ValueError, match="quick profile: unknown scenario"):
        parse_config(fake_config(quick={"scenarios": ["windy"]}), registry)
    with pytest.raises(ValueError, match=r"key 'quick.workers': unknown key"):
        parse_config(fake_config(quick={"workers": 2}), registry)
    with pytest.raises(ValueError, match="episode_seconds must be a finite number > 0"):
        parse_config(fake_config(episode_seconds=0), registry)
    bad = fake_config()
    bad["comparisons"]["p_vs_zero"]["policies"] = ["zero", "ppo"]
    with pytest.raises(ValueError, match="unknown policy .*'ppo'.*valid policies are"):
        parse_config(bad, registry)
    bad["comparisons"]["p_vs_zero"] = {"task": "tracking_sines", "policies": ["zero"]}
    with pytest.raises(ValueError, match="key 'comparisons.p_vs_zero.scenarios': missing"):
        parse_config(bad, registry)
    with pytest.raises(ValueError, match="leaderboard config not found"):
        load_config("/nonexistent/leaderboard.yaml", registry)


def test_a_bad_config_file_names_the_file_line_and_key(registry, tmp_path):
    path = tmp_path / "lb.yaml"
    path.write_text("tasks:\n  teleop:\n    env_id: OctArm/Teleop-v0\n    rank_by: speed\n"
                    "scenarios: {nominal: {}}\npolicies: {zero: {}}\nseeds: [0]\n")
    with pytest.raises(ValueError, match=rf"^{path}:4: key 'tasks.teleop.rank_by': "
                                         "unknown metric 'speed'"):
        load_config(path, registry)


def test_registry_accepts_extra_entries(registry):
    registry.register(PolicyEntry("trained_run", functools.partial(_make, ZeroPolicy),
                                  tasks=("tracking",), kind="trained"))
    assert registry.names()[-1] == "trained_run"
    assert registry.get("trained_run").applies_to("tracking")
    assert not registry.get("trained_run").applies_to("teleop")
    with pytest.raises(ValueError, match="already registered"):
        registry.register(PolicyEntry("zero", functools.partial(_make, ZeroPolicy)))
    with pytest.raises(ValueError, match="unknown policy 'nope'; valid policies are"):
        registry.get("nope")


def test_shipped_config_is_valid():
    names = PolicyRegistry(PolicyEntry(n, functools.partial(_make, ZeroPolicy))
                           for n in BASELINE_NAMES)
    cfg = load_config(None, names)  # the packaged configs/leaderboard.yaml
    assert {"nominal", "mismatch", "noise", "pneumatic"} <= set(cfg.scenarios)
    assert cfg.scenarios["noise"] == {"noise_snr_db": 40}
    assert cfg.scenarios["pneumatic"] == {"actuation": "pneumatic"}
    assert all(lo < 1 < hi for lo, hi in cfg.scenarios["mismatch"]["mismatch"].values())
    assert set(cfg.policies) == set(BASELINE_NAMES)
    assert cfg.episodes >= 5  # enough for bootstrap intervals in the full run
    quick = cfg.select(names, quick=True)
    assert quick.episodes <= 2 and quick.episode_seconds <= 3
    assert load_yaml("leaderboard.yaml")["seeds"][: cfg.episodes] == list(cfg.episode_seeds)
    (thesis,) = cfg.comparisons
    assert thesis.task == "tracking_thesis" and thesis.scenarios == ("nominal", "mismatch")
    assert {"sliding_mode", "computed_torque_pd"} <= set(thesis.policies)
