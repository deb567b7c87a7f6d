"""``octarm reproduce chapter4`` / ``chapter5`` in quick mode: figures written, numbers sane."""

from __future__ import annotations

import json

import numpy as np
import pytest

from octarm_gym.apps.reproduce import chapter4, chapter5
from octarm_gym.apps.reproduce.common import write_json


@pytest.mark.slow
def test_chapter4_quick(tmp_path) -> None:
    result = chapter4.run(tmp_path, quick=True)
    assert set(result["cases"]) == {"fig4_4", "fig4_5", "fig4_6", "fig4_7"}
    for name in result["figures"]:
        assert (tmp_path / name).stat().st_size > 10_000
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporaries
    for case in result["cases"].values():
        assert case["termination_reason"] is None
        assert case["max_tip_drift_m"] < 1e-6
        assert case["max_tip_drift_first_order_m"] > case["max_tip_drift_m"]
        assert max(v["range_fraction_of_limits"] for v in case["free_variables"].values()) > 0.01
        assert all(v == 0.0 for v in case["held_variables_max_change"].values())
    fig47 = result["cases"]["fig4_7"]
    assert fig47["solved_q0"]["tip_error_m"] < 1e-9  # the thesis's tip [0, 0.5274, -0.0921]
    np.testing.assert_allclose(fig47["tip_target"], [0.0, 0.5274, -0.0921], atol=1e-9)
    write_json(tmp_path / "summary.json", {"chapter4": result})  # strict JSON
    assert json.loads((tmp_path / "summary.json").read_text())["chapter4"]["figures"]


@pytest.mark.slow
def test_chapter5_quick(tmp_path) -> None:
    result = chapter5.run(tmp_path, quick=True)
    expected = {"fig5_1_master_error.png", "fig5_2_slave_error.png", "fig5_3_y_a.png",
                "fig5_4_beta.png", "fig5_decay.png", "fig5_control.png"}
    assert set(result["figures"]) == expected
    for name in expected:
        assert (tmp_path / name).stat().st_size > 10_000
    d = result["decay"]
    assert d["e1_rate_fitted_peaks"] == pytest.approx(d["e1_rate_predicted"], rel=0.01)
    assert d["e2_rate_fitted"] == pytest.approx(d["e2_rate_predicted"], rel=0.02)
    runs = result["runs"]
    assert runs["noisy"]["termination_reason"] is None and runs["noisy"]["min_beta"] > 0.5
    assert "s_min" in runs["thesis_subtask"]["termination_reason"]
    write_json(tmp_path / "summary.json", {"chapter5": result})
    assert json.loads((tmp_path / "summary.json").read_text())["chapter5"]["gains"]["k_n"] == 100
