"""``octarm leaderboard compare RUN_A RUN_B`` on small real runs (one task, two baselines, two
scenarios, seeds 0 1, 0.5 s episodes): a changed override of ``computed_torque_pd`` moves its
cells beyond their intervals and no cell of ``sliding_mode``; an extra policy gives cells "only
in B"; failures gained or lost, PARTIAL runs, cells without intervals; and the user errors
(one line, exit code 2, nothing written)."""

from __future__ import annotations

import copy
import json
import shutil
from html.parser import HTMLParser
from pathlib import Path

import pytest
import yaml
from rich.console import Console

from octarm_gym.apps import cli
from octarm_gym.apps.commands import leaderboard as command
from octarm_gym.apps.leaderboard import compare as lb_compare
from octarm_gym.apps.run_dirs import resolve_latest

CHANGED, UNCHANGED, EXTRA = "computed_torque_pd", "sliding_mode", "zero"
SCENARIOS = ("nominal", "noise")


def config(**policies) -> dict:
    """A quick-like leaderboard config; intervals from 2 episodes (the default needs 5)."""
    return {
        "seeds": [0, 1], "episodes": 2, "episode_seconds": 0.5, "curve_points": 20,
        "bootstrap": {"confidence": 0.95, "resamples": 200, "seed": 0, "min_episodes": 2},
        "tasks": {"tracking_sines": {"env_id": "OctArm/ConfigTracking-v0",
                                     "kwargs": {"trajectory": "sines"},
                                     "rank_by": "rms_config_error"}},
        "scenarios": {"nominal": {}, "noise": {"noise_snr_db": 40}},
        "policies": {CHANGED: {"overrides": {}}, UNCHANGED: {"overrides": {}}, **policies},
    }


def leaderboard(tmp: Path, name: str, cfg: dict) -> Path:
    """Run ``octarm leaderboard`` on ``cfg`` into ``tmp/name/<stamp>``; that run folder."""
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    args = cli.build_parser().parse_args(
        ["leaderboard", "--config", str(path), "--no-progress", "--workers", "1",
         "--out", str(tmp / name)])
    console = Console(file=open("/dev/null", "w"), width=200)  # noqa: SIM115
    assert command.run(args, console=console) == 0
    return resolve_latest(tmp / name)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    """A: the config; B: computed_torque_pd with kp 2000 (its default: 10-500 per DOF);
    C: A plus the zero policy."""
    tmp = tmp_path_factory.mktemp("compare")
    return {"A": leaderboard(tmp, "a", config()),
            "B": leaderboard(tmp, "b", config(**{CHANGED: {"overrides": {"kp": 2000.0}}})),
            "C": leaderboard(tmp, "c", config(**{EXTRA: {"overrides": {}}}))}


def compare(a: Path, b: Path, *extra: str) -> tuple[int, str, str]:
    """``octarm leaderboard compare a b ...`` through :func:`cli.main`: (code, out, err)."""
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main(["leaderboard", "compare", str(a), str(b), *extra])
    return code, out.getvalue(), err.getvalue()


class Tables(HTMLParser):
    """compare.html's tables: kind -> the data-policy of each body row."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[str, list[str]] = {}
        self._kind: str | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._kind = a.get("data-kind")
            self.tables[self._kind] = []
        elif tag == "tr" and self._kind and "data-policy" in a:
            self.tables[self._kind].append(a["data-policy"])

    def handle_endtag(self, tag):
        if tag == "table":
            self._kind = None


def test_the_changed_override_moves_only_that_policys_cells(runs, tmp_path):
    code, out, err = compare(runs["A"], runs["B"].parent / "latest", "--out", str(tmp_path))
    assert code == 0, err
    c = lb_compare.compare_runs(lb_compare.load_run(runs["A"]), lb_compare.load_run(runs["B"]))
    assert c.common == 4 and not c.only_a and not c.only_b and not c.warnings
    assert {ch.cell for ch in c.changed} == {("tracking_sines", s, CHANGED) for s in SCENARIOS}
    assert {ch.verdict for ch in c.changed} == {"better"}  # a stiffer PD tracks closer
    assert not c.unjudged  # every cell has intervals; sliding_mode's are identical
    md = (tmp_path / "compare.md").read_text()
    assert "## Changed beyond the confidence intervals (2)" in out  # printed too
    assert f"|tracking_sines|nominal|{CHANGED}|rms_config_error|" in md
    assert f"|{UNCHANGED}|" not in md and "## Changed beyond the confidence intervals (2)" in md
    page = Tables()
    page.feed((tmp_path / "compare.html").read_text())
    assert page.tables == {"change": [CHANGED, CHANGED]}  # the other sections say None


def test_default_output_is_run_bs_folder_and_a_run_against_itself_is_unchanged(runs):
    code, out, _ = compare(runs["B"], runs["B"].parent / "latest")
    assert code == 0
    assert (runs["B"] / "compare.md").is_file() and (runs["B"] / "compare.html").is_file()
    assert "4 common cell(s): 0 changed beyond their intervals, 0 moved without an interval, " \
           "4 unchanged; 0 only in A, 0 only in B." in out


def test_an_extra_policy_gives_cells_only_in_b(runs, tmp_path):
    code, out, _ = compare(runs["A"], runs["C"], "--out", str(tmp_path))
    assert code == 0
    c = lb_compare.compare_runs(lb_compare.load_run(runs["A"]), lb_compare.load_run(runs["C"]))
    assert c.only_b == [("tracking_sines", s, EXTRA) for s in SCENARIOS] and not c.only_a
    assert not c.changed and not c.unjudged and c.common == 4
    md = (tmp_path / "compare.md").read_text()
    assert f"|only in B|tracking_sines|nominal|{EXTRA}|" in md
    swapped = lb_compare.compare_runs(lb_compare.load_run(runs["C"]),
                                      lb_compare.load_run(runs["A"]))
    assert swapped.only_a == c.only_b and not swapped.only_b


def _edited(run: Path, tmp: Path, edit) -> Path:
    """A copy of ``run`` whose leaderboard.json ``edit(doc)`` changed."""
    folder = tmp / f"edited_{run.name}"
    shutil.copytree(run, folder)
    doc = json.loads((folder / "leaderboard.json").read_text())
    edit(doc)
    (folder / "leaderboard.json").write_text(json.dumps(doc))
    return folder


def _row(doc: dict, scenario: str, policy: str) -> dict:
    return next(r for r in doc["summary"] if r["scenario"] == scenario and r["policy"] == policy)


def _failed(doc: dict, scenario: str, policy: str) -> int:
    return round(_row(doc, scenario, policy)["metrics"]["failure_rate"]["mean"] * 2)


def test_failures_gained_and_lost_per_policy(runs, tmp_path):
    a = lb_compare.load_run(runs["A"])
    pd_before, sm_before = _failed(a.doc, "nominal", CHANGED), _failed(a.doc, "noise", UNCHANGED)
    assert pd_before < 2 and sm_before > 0  # sliding mode fails in these short episodes

    def edit(doc):  # one more failure of the PD, none of sliding mode on noise
        _row(doc, "nominal", CHANGED)["metrics"]["failure_rate"]["mean"] = (pd_before + 1) / 2
        _row(doc, "noise", UNCHANGED)["metrics"]["failure_rate"]["mean"] = 0.0

    c = lb_compare.compare_runs(a, lb_compare.load_run(_edited(runs["A"], tmp_path, edit)))
    got = {f.policy: f for f in c.failures}
    assert set(got) == {CHANGED, UNCHANGED}
    assert got[CHANGED].failed[1] - got[CHANGED].failed[0] == 1
    assert got[UNCHANGED].failed[1] - got[UNCHANGED].failed[0] == -sm_before
    assert [k for k, _, _ in got[UNCHANGED].cells] == [("tracking_sines", "noise", UNCHANGED)]
    md = lb_compare.markdown(c)
    assert "gained 1 failure(s)" in md and f"lost {sm_before} failure(s)" in md
    assert f"tracking_sines/noise {sm_before}/2 -> 0/2" in md


def test_a_failure_moved_between_cells_is_listed_though_the_total_is_the_same(runs, tmp_path):
    def rates(nominal, noise):
        def edit(doc):
            _row(doc, "nominal", UNCHANGED)["metrics"]["failure_rate"]["mean"] = nominal
            _row(doc, "noise", UNCHANGED)["metrics"]["failure_rate"]["mean"] = noise
        return edit

    a = lb_compare.load_run(_edited(runs["A"], tmp_path / "x", rates(0.5, 0.0)))
    b = lb_compare.load_run(_edited(runs["A"], tmp_path / "y", rates(0.0, 0.5)))
    (f,) = lb_compare.compare_runs(a, b).failures
    assert f.policy == UNCHANGED and f.failed == (1, 1) and len(f.cells) == 2
    assert "the same failures" in lb_compare.markdown(lb_compare.compare_runs(a, b))


def test_cells_without_intervals_are_listed_apart(runs, tmp_path):
    def edit(doc):  # as if B had fewer episodes than min_episodes: no intervals
        for r in doc["summary"]:
            r["metrics"]["rms_config_error"].update(ci_low=None, ci_high=None)

    c = lb_compare.compare_runs(lb_compare.load_run(runs["A"]),
                                lb_compare.load_run(_edited(runs["B"], tmp_path, edit)))
    assert not c.changed
    assert {ch.cell for ch in c.unjudged} == {("tracking_sines", s, CHANGED) for s in SCENARIOS}


def test_a_partial_run_is_compared_with_a_warning_line(runs, tmp_path):
    note = "PARTIAL: 6 of 8 planned episodes done (the run was interrupted)"
    partial = _edited(runs["B"], tmp_path, lambda doc: doc.update(status="PARTIAL",
                                                                  partial=note))
    code, out, err = compare(runs["A"], partial, "--out", str(tmp_path / "cmp"))
    assert code == 0 and err == ""
    assert f"warning: RUN_B is {note}; its cells cover the episodes that ran" in out.splitlines()


@pytest.mark.parametrize("bad", ["missing", "a_file", "no_json", "bad_json", "dangling"])
def test_bad_runs_are_one_line_errors_before_any_work(runs, tmp_path, bad):
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "no_json").mkdir()
    (tmp_path / "bad_json").mkdir()
    (tmp_path / "bad_json" / "leaderboard.json").write_text("{not json")
    (tmp_path / "dangling").symlink_to(tmp_path / "gone")
    for a, b in ((tmp_path / bad, runs["B"]), (runs["A"], tmp_path / bad)):
        code, out, err = compare(a, b, "--out", str(tmp_path / "cmp"))
        assert code == 2 and out == ""
        assert err.startswith("octarm: error: ") and err.count("\n") == 1, err
        assert str(tmp_path / bad) in err
        assert not (tmp_path / "cmp").exists()  # nothing written


def test_an_out_that_is_a_file_is_a_one_line_error(runs, tmp_path):
    (tmp_path / "afile").write_text("x")
    code, out, err = compare(runs["A"], runs["B"], "--out", str(tmp_path / "afile"))
    assert code == 2 and out == "" and err.startswith("octarm: error: --out ")
    assert err.count("\n") == 1


def test_the_leaderboard_options_parse_as_before():
    parser = cli.build_parser()
    args = parser.parse_args(["leaderboard", "--quick", "--policies", "zero", "random"])
    assert args.leaderboard_action is None and args.quick and args.policies == ["zero", "random"]
    args = parser.parse_args(["leaderboard", "compare", "x", "y"])
    assert (args.leaderboard_action, args.run_a, args.run_b, args.compare_out) == \
        ("compare", "x", "y", None)


def test_every_string_of_the_page_is_escaped(runs):
    a = lb_compare.load_run(runs["A"])
    doc = copy.deepcopy(a.doc)
    for r in doc["summary"]:
        r["policy"] = "<b>" + r["policy"]
    c = lb_compare.compare_runs(a, lb_compare.LeaderboardRun("x", a.folder, doc))
    page = lb_compare.page(c)
    assert "<b>" not in page and "&lt;b&gt;computed_torque_pd" in page
