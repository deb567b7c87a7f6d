"""What the leaderboard says besides the numbers: a policy that raises (status ``error``, not
an arm failure), non-finite actions (counted and warned), a run stopped by Ctrl-C (PARTIAL,
``latest`` kept), and a ``--config`` that is a folder. ``octarm reproduce`` stopped by Ctrl-C
keeps ``latest`` too."""

from __future__ import annotations

import csv
import json
import textwrap
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from leaderboard_fakes import ZeroPolicy, fake_config, fake_registry
from rich.console import Console

from octarm_gym.apps import cli
from octarm_gym.apps.commands import leaderboard as command
from octarm_gym.apps.commands import reproduce as reproduce_command
from octarm_gym.apps.leaderboard import report
from octarm_gym.apps.leaderboard.policies import PolicyEntry
from octarm_gym.apps.run_dirs import resolve_latest

USER_MODULE = '''
import numpy as np


class Raising:
    """Tracks nothing; raises at step 2, with a text that depends on the seed's parity."""

    def __init__(self, env):
        self.n, self.steps, self.seed = env.action_space.shape[0], 0, None

    def reset(self, seed=None):
        self.steps, self.seed = 0, seed

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.steps += 1
        if self.steps == 2:
            parity = "even" if self.seed % 2 == 0 else "odd"
            raise RuntimeError(f"boom [{parity}]")
        return np.zeros(self.n, dtype=np.float32), state


class AllNaN(Raising):
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.full(self.n, np.nan, dtype=np.float32), state


def make_raising(env):
    return Raising(env)


def make_nan(env):
    return AllNaN(env)
'''


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """``status_user_policies:make_raising`` / ``:make_nan`` importable (in-process runs)."""
    folder = tmp_path / "user"
    folder.mkdir()
    (folder / "status_user_policies.py").write_text(textwrap.dedent(USER_MODULE))
    monkeypatch.syspath_prepend(str(folder))
    return "status_user_policies"


def recording() -> Console:
    return Console(record=True, width=400, file=open("/dev/null", "w"))  # noqa: SIM115


def run_command(tmp_path: Path, data: dict, *argv: str, registry=None,
                console: Console | None = None) -> int:
    cfg_path = tmp_path / "lb.yaml"
    cfg_path.write_text(yaml.safe_dump(data, sort_keys=False))
    args = cli.build_parser().parse_args(
        ["leaderboard", "--config", str(cfg_path), "--no-progress", "--workers", "1", *argv])
    return command.run(args, registry=registry or fake_registry(),
                       console=console or recording())


def outputs(run: Path) -> tuple[dict, str, list[str]]:
    return (json.loads((run / "leaderboard.json").read_text()),
            (run / "leaderboard.md").read_text(),
            (run / "leaderboard.csv").read_text().splitlines())


# ------------------------------------------------------------------ a policy that raises
def test_a_raising_policy_is_an_error_row_not_an_arm_failure(tmp_path, user_module):
    root = tmp_path / "results"
    console = recording()
    code = run_command(tmp_path, fake_config(), "--out", str(root), "--tasks", "tracking_sines",
                       "--scenarios", "nominal", "--policies", "zero", "--seeds", "0", "1", "2",
                       "--policy", f"{user_module}:make_raising", console=console)
    assert code == 0
    shown = console.export_text()
    # one console line per distinct message (seeds 0 and 2 say "even", seed 1 "odd")
    lines = [line for line in shown.splitlines() if line.startswith("ERROR ")]
    assert lines == [
        "ERROR make_raising raised in 2 episode(s) (tracking_sines/nominal): "
        "RuntimeError: boom [even]",
        "ERROR make_raising raised in 1 episode(s) (tracking_sines/nominal): "
        "RuntimeError: boom [odd]"]
    assert "(0 failed, 3 raised: not ranked)" in shown
    doc, md, csv_lines = outputs(resolve_latest(root))
    rows = [(r["policy"], r["status"], r["rank"]) for r in doc["summary"]]
    assert rows == [("zero", "ok", 1), ("make_raising", "error", None)]  # after the ranked
    err = doc["summary"][1]
    assert err["errors"] == {"RuntimeError: boom [even]": 2, "RuntimeError: boom [odd]": 1}
    assert err["failures"] == {} and err["episodes"] == 0  # no arm failure; none aggregated
    eps = [e for e in doc["episodes"] if e["policy"] == "make_raising"]
    assert [(e["status"], e["failed"], e["failure_reason"]) for e in eps] == [
        ("error", False, None)] * 3
    assert all("RuntimeError" in e["traceback"] for e in eps)
    (md_row,) = [line for line in md.splitlines() if line.startswith("|make_raising")]
    assert md_row.startswith("|make_raising **ERROR**|tracking_sines|nominal|")
    assert md_row.endswith("|-|0 + 3 raised|")
    assert "- make_raising raised in 1 episode(s) (tracking_sines/nominal): " \
           "RuntimeError: boom [odd]" in md
    table = list(csv.DictReader(csv_lines))
    assert [r["status"] for r in table if r["policy"] == "make_raising"] == ["error"] * 3
    assert [r["status"] for r in table if r["policy"] == "zero"] == ["ok"] * 3
    # the bar charts mark the cell
    fig = report.bar_chart("tracking_sines", "return", doc["summary"], ["nominal"],
                           ["zero", "make_raising"])
    assert "ERROR: 3 raised" in [t.get_text() for t in fig.axes[0].texts]


# ------------------------------------------------------------------ non-finite actions
def real_tracking_config() -> dict:
    data = fake_config(
        tasks={"tracking_sines": {"env_id": "OctArm/ConfigTracking-v0",
                                  "kwargs": {"trajectory": "sines"},
                                  "rank_by": "rms_config_error"}},
        scenarios={"nominal": {}}, policies={"zero": {}}, episode_seconds=0.1, comparisons={})
    del data["quick"]
    return data


def test_nan_actions_score_like_zero_and_are_counted_and_warned(tmp_path, user_module):
    root = tmp_path / "results"
    console = recording()
    code = run_command(tmp_path, real_tracking_config(), "--out", str(root), "--seeds", "0", "1",
                       "--policy", f"{user_module}:make_nan", console=console)
    assert code == 0
    doc, md, csv_lines = outputs(resolve_latest(root))
    by = {r["policy"]: r for r in doc["summary"]}
    nan, zero = by["make_nan"], by["zero"]
    # the env's rule is kept: NaN is applied as 0, so the numbers are zero's
    for metric in ("return", "rms_config_error", "control_effort"):
        assert nan["metrics"][metric]["mean"] == zero["metrics"][metric]["mean"]
    steps = nan["steps"]
    assert steps > 0 and nan["nonfinite_actions"] == steps and zero["nonfinite_actions"] == 0
    table = list(csv.DictReader(csv_lines))
    per_episode = {r["policy"]: [] for r in table}
    for r in table:
        per_episode[r["policy"]].append(int(r["nonfinite_actions"]))
    assert per_episode["zero"] == [0, 0] and sum(per_episode["make_nan"]) == steps
    warning = (f"make_nan sent NaN or infinite actions in {steps} of {steps} steps "
               "(tracking_sines/nominal)")
    assert f"warning: {warning}" in console.export_text()
    assert f"- {warning}" in md
    assert "zero sent" not in md


# ------------------------------------------------------------------ Ctrl-C
class _Interrupts:
    """A policy that presses Ctrl-C at the first step of its ``after + 1``-th episode."""

    started = 0

    def __init__(self, env, after: int = 2) -> None:
        self.zero, self.after = ZeroPolicy(env), after

    def reset(self, seed=None) -> None:
        type(self).started += 1

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if type(self).started > self.after:
            raise KeyboardInterrupt
        return self.zero.predict(observation, state)


def test_an_interrupted_leaderboard_says_partial_everywhere_and_keeps_latest(tmp_path):
    registry = fake_registry()
    registry.register(PolicyEntry("stopper", lambda env, **kw: _Interrupts(env, **kw)))
    _Interrupts.started = 0
    root = tmp_path / "results"
    base = ["--out", str(root), "--scenarios", "nominal", "--seeds", "0", "1", "2"]
    assert run_command(tmp_path, fake_config(), *base, "--policies", "zero",
                       registry=registry) == 0
    complete = resolve_latest(root)
    console = recording()
    code = run_command(tmp_path, fake_config(), *base, "--policies", "zero", "stopper",
                       registry=registry, console=console)
    assert code == 130
    assert resolve_latest(root) == complete  # `latest`: the last complete run
    (partial_run,) = [p for p in root.iterdir() if p.name not in ("latest", complete.name)]
    # planned: 3 tasks x (zero + stopper) x 3 seeds; done: zero's 3 and stopper's first 2
    note = "PARTIAL: 5 of 18 planned episodes done"
    doc, md, csv_lines = outputs(partial_run)
    assert md.splitlines()[2].startswith(f"**{note}")
    assert "Planned: 3 episode(s) of 0.3 s per cell" in md
    assert "## tracking_sines" in md and "## teleop" not in md and "## self_motion" not in md
    assert "Not run (interrupted before their first episode): self_motion, teleop." in md
    assert list(doc)[:4] == ["status", "partial", "episodes_done", "episodes_planned"]
    assert (doc["status"], doc["episodes_done"], doc["episodes_planned"]) == ("PARTIAL", 5, 18)
    assert doc["partial"].startswith(note)
    assert csv_lines[0].startswith(f"# {note}") and len(csv_lines) == 2 + 5
    assert {r["task"] for r in doc["summary"]} == {"tracking_sines"}
    plots = {p.name for p in (partial_run / "plots").iterdir()}
    assert plots and not any("teleop" in p or "self_motion" in p for p in plots)
    shown = console.export_text().splitlines()
    first_after_start = next(i for i, line in enumerate(shown) if line.startswith("18 episodes"))
    assert shown[first_after_start + 1].startswith(note)
    assert any(line.startswith(note) and f"still points at {complete.name}" in line
               for line in shown)
    # a complete run says so, and moves `latest`
    assert run_command(tmp_path, fake_config(), *base, "--policies", "zero",
                       registry=registry) == 0
    newest = resolve_latest(root)
    doc, md, csv_lines = outputs(newest)
    assert newest not in (complete, partial_run) and doc["status"] == "COMPLETE"
    assert "PARTIAL" not in md and not csv_lines[0].startswith("#")


# ------------------------------------------------------------------ --config DIR
def test_config_that_is_a_folder_is_named_a_folder(tmp_path, capsys):
    code = cli.main(["leaderboard", "--config", str(tmp_path), "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert err == [f"octarm: error: --config {tmp_path} is a folder, not a leaderboard config "
                   "(a YAML file such as configs/leaderboard.yaml)"]
    assert not (tmp_path / "r").exists()


# ------------------------------------------------------------------ octarm reproduce
def _chapter(name: str, interrupt: bool = False) -> SimpleNamespace:
    def run(out_dir, quick=False, progress=None):
        if interrupt:
            raise KeyboardInterrupt
        (out_dir / f"fig{name[-1]}_fake.png").write_bytes(b"\x89PNG")
        return {"figures": [f"fig{name[-1]}_fake.png"]}

    return SimpleNamespace(count_episodes=lambda: 1, run=run)


def test_an_interrupted_reproduce_keeps_latest(tmp_path, monkeypatch, capsys):
    root = tmp_path / "repro"
    monkeypatch.setattr(reproduce_command, "_chapter_module", lambda ch: _chapter(ch))
    assert cli.main(["reproduce", "chapter3", "--out", str(root), "--no-progress"]) == 0
    complete = resolve_latest(root)
    monkeypatch.setattr(reproduce_command, "_chapter_module",
                        lambda ch: _chapter(ch, interrupt=ch == "chapter4"))
    assert cli.main(["reproduce", "all", "--out", str(root), "--no-progress"]) == 130
    assert resolve_latest(root) == complete
    (partial_run,) = [p for p in root.iterdir() if p.name not in ("latest", complete.name)]
    assert set(json.loads((partial_run / "summary.json").read_text())) == {"chapter3"}
    assert "PARTIAL: 1 of 3 chapter(s) done" in capsys.readouterr().err


def test_nan_count_reads_the_envs_flag():
    from octarm_gym.evaluation.metrics import episode_metrics

    infos = [{"tau": np.zeros(6), "config_error": np.zeros(6), "action_nonfinite": flag}
             for flag in (True, False, np.array([True]))]
    m = episode_metrics("tracking", infos, np.zeros(3), np.zeros((3, 6)), 0.01)
    assert m["nonfinite_actions"] == 2 and m["status"] == "ok"
