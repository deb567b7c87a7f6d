"""``leaderboard.html``: one sortable table per task and scenario with one row per policy,
failed and ERROR rows marked, a learned row's kind, a <details> per policy, nothing fetched
from the network; and the same page rendered by headless Chromium when one is installed."""

from __future__ import annotations

import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest
import yaml
from leaderboard_fakes import fake_config, fake_registry
from rich.console import Console

from octarm_gym.agents.zoo import shipped_run
from octarm_gym.apps import cli
from octarm_gym.apps.commands import leaderboard as command
from octarm_gym.apps.leaderboard import html as lb_html
from octarm_gym.apps.leaderboard.config import parse_config
from octarm_gym.apps.leaderboard.report import collect_metadata, write_outputs
from octarm_gym.apps.leaderboard.runner import build_plan, run_episodes
from octarm_gym.apps.run_dirs import resolve_latest
from octarm_gym.evaluation.ranking import summarize_results

TASKS = ("tracking_sines", "teleop")
SCENARIOS = ("nominal", "noise")
POLICIES = ("p_control", "runaway", "flaky")


class Page(HTMLParser):
    """The page's board tables (task, scenario) -> their body rows (class, policy, marks),
    its <details> policies, and every src/href."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[tuple[str, str], list[dict[str, str]]] = {}
        self.details: list[str] = []
        self.links: list[str] = []
        self._table: tuple[str, str] | None = None
        self._row: dict[str, str] | None = None
        self._in_body = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href"):
            if a.get(key):
                self.links.append(a[key])
        if tag == "table" and "board" in (a.get("class") or "").split():
            self._table = (a["data-task"], a["data-scenario"])
            self.tables[self._table] = []
        elif tag == "tbody" and self._table:
            self._in_body = True
        elif tag == "tr" and self._table and self._in_body:
            self._row = {"class": a.get("class") or "", "policy": a.get("data-policy"),
                         "text": ""}
            self.tables[self._table].append(self._row)
        elif tag == "details" and a.get("data-policy"):
            self.details.append(a["data-policy"])

    def handle_endtag(self, tag):
        if tag == "table":
            self._table, self._in_body = None, False
        elif tag == "tr":
            self._row = None

    def handle_data(self, data):
        if self._row is not None:
            self._row["text"] += data


def parse(text: str) -> Page:
    page = Page()
    page.feed(text)
    return page


@pytest.fixture(scope="module")
def board(tmp_path_factory):
    """Two fake tasks x two scenarios; p_control fine, runaway leaves the limits (failed),
    flaky raises on seed 1 (ERROR)."""
    registry = fake_registry(extra=True)
    cfg = parse_config(fake_config(episode_seconds=1.6), registry).select(
        registry, tasks=list(TASKS), scenarios=list(SCENARIOS), policies=list(POLICIES),
        seeds=[0, 1])
    plan = build_plan(cfg, registry)
    outcome = run_episodes(plan.specs, workers=1, progress=False)
    rows = summarize_results(plan, outcome.results)
    meta = collect_metadata(plan, ["octarm", "leaderboard"], 1, 0.0, False,
                            len(outcome.results))
    out = tmp_path_factory.mktemp("board")
    write_outputs(out, plan, rows, outcome.results, meta)
    assert lb_html.write_html(out, plan, rows, outcome.results, meta) == out / "leaderboard.html"
    return out, plan, rows, outcome.results, meta


@pytest.fixture(scope="module")
def run_dir(board) -> Path:
    return board[0]


def test_one_sortable_table_per_task_and_scenario_with_one_row_per_policy(run_dir):
    page = parse((run_dir / "leaderboard.html").read_text())
    assert set(page.tables) == {(t, s) for t in TASKS for s in SCENARIOS}
    for rows in page.tables.values():
        assert sorted(r["policy"] for r in rows) == sorted(POLICIES)
    assert sorted(page.details) == sorted(POLICIES)  # a per-policy view each


def test_failed_and_error_rows_are_marked(run_dir):
    page = parse((run_dir / "leaderboard.html").read_text())
    for rows in page.tables.values():
        by = {r["policy"]: r for r in rows}
        assert by["runaway"]["class"] == "failed" and "2/2 failed" in by["runaway"]["text"]
        assert by["flaky"]["class"] == "error" and "ERROR: 1 raised" in by["flaky"]["text"]
        assert by["p_control"]["class"] == "" and "failed" not in by["p_control"]["text"]


def test_page_is_self_contained_with_the_plots_inlined(run_dir):
    text = (run_dir / "leaderboard.html").read_text()
    page = parse(text)
    assert not [u for u in page.links if u.startswith(("http://", "https://", "//"))]
    images = [u for u in page.links if u.startswith("data:image/png;base64,")]
    plots = sorted((run_dir / "plots").glob("*.png"))
    assert plots and len(images) == len(plots)  # every bar chart and curve plot
    assert "<script src" not in text and "<link" not in text


def test_the_leaderboard_command_writes_the_page_beside_the_other_files(tmp_path):
    cfg_path = tmp_path / "lb.yaml"
    cfg_path.write_text(yaml.safe_dump(fake_config(), sort_keys=False))
    args = cli.build_parser().parse_args(
        ["leaderboard", "--config", str(cfg_path), "--no-progress", "--quick", "--tasks",
         "teleop", "--policies", "zero", "p_control", "--out", str(tmp_path / "results")])
    console = Console(file=open("/dev/null", "w"), width=200)  # noqa: SIM115
    assert command.run(args, registry=fake_registry(), console=console) == 0
    out = resolve_latest(tmp_path / "results")
    for name in ("leaderboard.md", "leaderboard.json", "leaderboard.csv"):
        assert (out / name).stat().st_size > 0
    page = parse((out / "leaderboard.html").read_text())
    assert set(page.tables) == {("teleop", "nominal"), ("teleop", "noise")}  # quick: 2
    for rows in page.tables.values():
        assert sorted(r["policy"] for r in rows) == ["p_control", "zero"]


def test_learned_rows_name_residual_target_and_actuation():
    runs = {n: str(shipped_run(n)) for n in ("ppo_residual_tracking_rig", "ppo_tracking")}
    meta = {"config": {"trained": list(runs.values())},
            "policies": {n: {"kind": "trained", "description": ""} for n in runs}
            | {"zero": {"kind": "floor", "description": ""}}}
    kinds = lb_html.policy_kinds(meta)
    assert kinds["zero"] == "floor"
    assert kinds["ppo_residual_tracking_rig"] == (
        "learned: PPO, residual to computed_torque_pid (scale 0.2), pneumatic actuation")
    assert kinds["ppo_tracking"] == "learned: PPO, direct action (not residual), torque actuation"


def test_a_partial_run_says_so_at_the_top(board):
    out, plan, rows, results, meta = board
    text = lb_html.page(out, plan, rows, results[:-1],
                        {**meta, "complete": False, "episodes_done": len(results) - 1})
    assert f"PARTIAL: {len(results) - 1} of {len(results)} planned episodes" in text
    assert "PARTIAL" not in (out / "leaderboard.html").read_text()


def test_every_string_is_escaped():
    page = lb_html.policy_view("<b>x</b>", "a & b", [], {})
    assert "<b>x</b>" not in page and "&lt;b&gt;x&lt;/b&gt;" in page and "a &amp; b" in page


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _run_chromium(browser: str, profile: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={profile}", *args],
        capture_output=True, text=True, timeout=60)  # a hang guard only


@pytest.mark.skipif(_chromium() is None, reason="no chromium (or chromium-browser) on PATH: "
                    "the real-browser test of leaderboard.html needs one")
def test_chromium_renders_every_table_and_a_non_blank_page(run_dir, tmp_path):
    from matplotlib import image

    browser = _chromium()
    url = (run_dir / "leaderboard.html").resolve().as_uri()
    dom = _run_chromium(browser, tmp_path / "profile1", "--dump-dom", url)
    assert dom.returncode == 0, dom.stderr[-2000:]
    page = parse(dom.stdout)
    assert set(page.tables) == {(t, s) for t in TASKS for s in SCENARIOS}
    for rows in page.tables.values():
        assert len(rows) == len(POLICIES)
    shot = tmp_path / "shot.png"
    res = _run_chromium(browser, tmp_path / "profile2", f"--screenshot={shot}",
                        "--window-size=1200,900", url)
    assert res.returncode == 0 and shot.is_file(), res.stderr[-2000:]
    pixels = image.imread(str(shot))
    assert pixels.shape[:2] == (900, 1200)
    colours = {tuple(p) for p in pixels.reshape(-1, pixels.shape[-1])[::7]}
    assert len(colours) > 1
