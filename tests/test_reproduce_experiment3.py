"""``octarm reproduce experiment3``: the thesis's Section 3.4 experiment on the emulated rig,
its per-section numbers, and verdicts that follow the numbers."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from octarm_gym.apps import cli
from octarm_gym.apps.reproduce import experiment3 as exp3
from octarm_gym.apps.run_dirs import resolve_latest


def _numbers(t_conv: float, err: float, volts: float, failed: bool = False) -> dict:
    sec = {"final_rms_length_error": err, "final_rms_curvature_error": 10 * err,
           "rms_voltage_about_bias": volts}
    return {"failed": failed, "reason": "safety stop" if failed else None, "seconds": 8.0,
            "convergence_time": t_conv, "sections": {s: dict(sec) for s in exp3.SECTIONS}}


def _verdicts(pd, smc, significant=0.2):
    return {c: v["verdict"] for c, v in exp3.verdicts(pd, smc, significant, 2.0).items()}


def test_the_verdicts_follow_the_numbers_and_flip_with_them():
    better, worse = _numbers(1.0, 0.01, 0.5), _numbers(2.0, 0.02, 1.0)
    assert _verdicts(worse, better) == dict.fromkeys(exp3.CLAIMS, "HELD")      # (pd, smc)
    assert _verdicts(better, worse) == dict.fromkeys(exp3.CLAIMS, "REFUTED")
    # "significantly": 10 % lower voltages do not hold at a 20 % threshold
    slightly = copy.deepcopy(worse)
    for s in exp3.SECTIONS:
        slightly["sections"][s]["rms_voltage_about_bias"] = 0.9
    assert _verdicts(worse, slightly, 0.2)["lower_voltages"] == "REFUTED"
    assert _verdicts(worse, slightly, 0.05)["lower_voltages"] == "HELD"
    # a sliding mode the supervisor stopped fails every claim
    stopped = _numbers(0.0, 0.0, 0.0, failed=True)
    assert _verdicts(worse, stopped) == dict.fromkeys(exp3.CLAIMS, "REFUTED")
    # a stopped PD is slower, but the other claims are still the numbers'
    assert _verdicts(_numbers(0.5, 0.001, 0.1, failed=True), worse) == {
        "converges_faster": "HELD", "oscillates_less": "REFUTED", "lower_voltages": "REFUTED"}
    # converging means inside the band for the last final_window of the run
    late = _numbers(7.0, 0.01, 0.5)
    assert _verdicts(worse, late)["converges_faster"] == "REFUTED"


def test_convergence_time_is_the_last_excursion_above_the_band():
    t = np.arange(5.0)
    e = np.array([[1.0, 0.0], [0.5, 0.0], [0.1, 0.6], [0.1, 0.1], [0.0, 0.0]])
    assert exp3.convergence_time(t, e, np.array([1.0, 1.0]), 0.25) == 2.0
    assert exp3.convergence_time(t, e * 0.1, np.array([1.0, 1.0]), 0.25) == 0.0


def test_section_numbers_group_the_nine_voltages_by_section():
    t = np.linspace(0.0, 1.0, 11)
    v = np.tile(np.array([1.0] * 3 + [2.0] * 3 + [3.0] * 3), (11, 1))
    series = {"t": t, "e": np.zeros((11, 6)), "v": v, "bias": np.full(9, 1.0)}
    out = exp3.section_numbers(series, 0.5)
    assert [out[s]["rms_voltage"] for s in exp3.SECTIONS] == pytest.approx([1.0, 2.0, 3.0])
    assert [out[s]["rms_voltage_about_bias"] for s in exp3.SECTIONS] == pytest.approx(
        [0.0, 1.0, 2.0])


@pytest.mark.slow
def test_quick_experiment3_runs_on_the_rig_and_writes_its_summary(tmp_path):
    root = tmp_path / "results"
    assert cli.main(["reproduce", "experiment3", "--quick", "--out", str(root),
                     "--no-progress"]) == 0
    run_dir = resolve_latest(root)
    summary = json.loads((run_dir / "summary.json").read_text())["experiment3"]
    assert summary["quick"] is True and summary["control_hz"] == 1000
    for label in ("pd", "smc"):
        run = summary["runs"][label]
        assert run["seconds"] > 0
        for sec in exp3.SECTIONS:
            nums = run["sections"][sec]
            assert nums["rms_voltage"] > 0 and np.isfinite(nums["rms_length_error"])
            assert np.isfinite(nums["rms_curvature_error"])
    study = exp3.load_study()
    assert set(summary["verdicts"]) == {f"{a}_vs_{b}" for a, b in study["compare"].items()}
    for smc, pd in study["compare"].items():
        judged = summary["verdicts"][f"{smc}_vs_{pd}"]
        assert set(judged) == set(exp3.CLAIMS)
        # the verdicts are the function of the summary's own numbers
        again = exp3.verdicts(summary["runs"][pd], summary["runs"][smc],
                              study["significant_fraction"], study["final_window"])
        assert {c: v["verdict"] for c, v in judged.items()} == \
            {c: v["verdict"] for c, v in again.items()}
    for name in summary["figures"]:
        assert (run_dir / name).stat().st_size > 0
