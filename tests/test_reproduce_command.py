"""``octarm reproduce``: output folders (one per run, ``latest``, ``--force``), progress, and
the seeding of stochastic policies. The chapters are fakes here except in the seeding test."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from octarm_gym.apps import cli
from octarm_gym.apps.commands import reproduce as command
from octarm_gym.apps.run_dirs import resolve_latest


def fake_chapter(name: str, episodes: int = 2) -> SimpleNamespace:
    def run(out_dir, quick=False, progress=None):
        figure = f"fig{name[-1]}_fake.png"
        (out_dir / figure).write_bytes(b"\x89PNG")
        for i in range(episodes):
            if progress is not None:
                progress(f"case{i}")
        return {"quick": quick, "figures": [figure]}

    return SimpleNamespace(count_episodes=lambda: episodes, run=run)


@pytest.fixture
def chapters(monkeypatch):
    monkeypatch.setattr(command, "_chapter_module", lambda ch: fake_chapter(ch))


def summary(run_dir):
    return json.loads((run_dir / "summary.json").read_text())


def test_every_run_has_its_own_folder_and_never_merges(tmp_path, chapters, capsys):
    root = tmp_path / "results"
    assert cli.main(["reproduce", "chapter4", "--out", str(root), "--no-progress"]) == 0
    first = resolve_latest(root)
    assert first.parent == root and set(summary(first)) == {"chapter4"}
    first_bytes = (first / "summary.json").read_bytes()
    assert cli.main(["reproduce", "chapter5", "--out", str(root), "--no-progress"]) == 0
    second = resolve_latest(root)
    assert second != first and set(summary(second)) == {"chapter5"}  # nothing merged in
    assert (first / "summary.json").read_bytes() == first_bytes
    assert not (root / "summary.json").exists()
    # --force into a run folder: re-run chapters replace their keys, the others stay
    assert cli.main(["reproduce", "chapter3", "--quick", "--force", "--out",
                     str(root / "latest"), "--no-progress"]) == 0
    assert resolve_latest(root) == second
    assert set(summary(second)) == {"chapter3", "chapter5"}
    assert summary(second)["chapter3"]["quick"] is True
    assert sorted(p.name for p in root.iterdir()) == sorted([first.name, second.name, "latest"])
    printed = capsys.readouterr().out
    assert f"summary: {root / 'latest' / 'summary.json'}" in printed


def test_default_root_is_results_reproduce(tmp_path, chapters, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["reproduce", "chapter4", "--no-progress"]) == 0
    assert set(summary(resolve_latest(tmp_path / "results" / "reproduce"))) == {"chapter4"}


def test_progress_counts_the_episodes_of_every_chapter(tmp_path, chapters, capsys):
    assert cli.main(["reproduce", "all", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "6/6" in err and "chapter5 case1" in err  # 3 chapters x 2 episodes, the last one
    assert cli.main(["reproduce", "all", "--out", str(tmp_path), "--no-progress"]) == 0
    assert "6/6" not in capsys.readouterr().err


def test_stochastic_policies_are_seeded_as_on_the_leaderboard():
    from octarm_gym.apps.reproduce import chapter3

    cfg = chapter3.load_study()
    scenario = cfg["scenarios"]["sim_exact"]
    runs = [chapter3.run_case(cfg, scenario, {"baseline": "random"}, 0.02)[0]
            for _ in range(2)]
    assert runs[0].steps == 20
    np.testing.assert_array_equal(runs[0].actions, runs[1].actions)  # the seed of the config
    assert np.ptp(runs[0].actions) > 0.5  # and they are random actions


@pytest.mark.parametrize("chapter, old, new, where", [
    ("chapter3", "seed: 0 ", "sed: 0 ", ":8: key 'sed': unknown key; did you mean 'seed'?"),
    ("chapter3", "{baseline: sliding_mode, overrides: {}}", "{overrides: {}}",
     ":18: key 'controllers.smc.baseline': missing"),
    ("chapter4", "snapshots: 6", "snapshots: 4", ":10: key 'snapshots': snapshots must be 6"),
    ("chapter4", "    tip: [", "    q0: [0, 0, 0, 0, 0, 0]\n    tip: [",
     ":34: key 'cases.fig4_7': needs exactly one of 'q0' or 'tip'"),
    ("chapter5", "figure_run: noisy", "figure_run: loud",
     ":29: key 'figure_run': figure_run 'loud' is not one of the runs"),
    ("chapter5", "seconds: 20.0", "seconds: -1", ":17: key 'runs.noisy.seconds': Input should"),
])
def test_a_bad_study_config_names_file_line_and_key(tmp_path, chapter, old, new, where):
    import importlib

    from octarm_gym.config import config_path

    mod = importlib.import_module(f"octarm_gym.apps.reproduce.{chapter}")
    text = config_path(f"reproduce/{chapter}.yaml").read_text()
    assert old in text
    path = tmp_path / "study.yaml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(ValueError) as info:
        mod.load_study(path)
    assert str(info.value).startswith(f"{path}{where}"), info.value
