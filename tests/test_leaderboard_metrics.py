"""octarm_gym.evaluation.metrics on hand-made episodes with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from octarm_gym.evaluation.metrics import (
    aggregate,
    bootstrap_ci,
    chattering_index,
    episode_metrics,
    error_signal,
    failure_kind,
    metric_names,
    summarize,
)

DT = 0.01


def tracking_infos(T: int, error: np.ndarray | float, tau: float = 2.0,
                   clipped_every: int = 0, reason: str | None = None) -> list[dict]:
    e = np.broadcast_to(np.asarray(error, dtype=float), (T, 6))
    infos = []
    for t in range(T):
        infos.append({"time": (t + 1) * DT, "tau": np.full(6, tau), "tau_command": np.full(6, tau),
                      "action_clipped": bool(clipped_every and t % clipped_every == 0),
                      "termination_reason": reason if t == T - 1 else None,
                      "config_error": e[t].copy()})
    return infos


def test_constant_error_tracking_metrics():
    T = 50
    infos = tracking_infos(T, 0.3, tau=2.0, clipped_every=5)
    m = episode_metrics("tracking", infos, np.full(T, -0.5), np.zeros((T, 6)), DT,
                        action_scale=np.full(6, 4.0))
    assert m["rms_config_error"] == pytest.approx(0.3)
    assert m["max_config_error"] == pytest.approx(0.3)
    assert m["rms_length_error"] == pytest.approx(0.3)
    assert m["rms_curvature_error"] == pytest.approx(0.3)
    assert m["return"] == pytest.approx(-25.0)
    assert m["steps"] == T and m["seconds"] == pytest.approx(0.5)
    assert m["control_effort"] == pytest.approx(2.0)
    assert m["control_effort_normalized"] == pytest.approx(0.5)
    assert m["saturation_rate"] == pytest.approx(0.2)
    assert m["chattering"] == 0.0
    assert m["failed"] is False and m["failure_reason"] is None
    assert set(metric_names("tracking")) <= set(m)


def test_length_and_curvature_errors_are_separated():
    # lengths (even indices) off by 0.01 m, curvatures (odd) by 1 /m; one spike of 3 /m
    e = np.tile([0.01, 1.0, 0.01, 1.0, 0.01, 1.0], (4, 1))
    e[2, 3] = -3.0
    infos = tracking_infos(4, e)
    m = episode_metrics("tracking", infos, np.zeros(4), np.zeros((4, 6)), DT)
    assert m["rms_length_error"] == pytest.approx(0.01)
    assert m["rms_curvature_error"] == pytest.approx(math.sqrt((11 * 1 + 9) / 12))
    assert m["max_config_error"] == pytest.approx(3.0)
    assert math.isnan(m["control_effort_normalized"])  # no action_scale given
    # the error curve is the per-step RMS over components; its RMS is rms_config_error
    sig = error_signal("tracking", infos)
    assert sig.shape == (4,)
    assert np.sqrt(np.mean(sig**2)) == pytest.approx(m["rms_config_error"])


def test_chattering_of_alternating_and_constant_signals():
    T = 100
    alt = np.where(np.arange(T) % 2 == 0, 1.0, -1.0)
    assert chattering_index(alt, DT) == pytest.approx(2 * (T - 1) / (T * DT))  # 198 /s
    # two components, one alternating and one constant: the mean over components halves it
    two = np.stack([alt, np.full(T, 0.7)], axis=1)
    assert chattering_index(two, DT) == pytest.approx(99.0)
    assert chattering_index(np.full((T, 3), 0.4), DT) == 0.0
    assert chattering_index(np.ones((1, 3)), DT) == 0.0
    # a ramp from -1 to 1 has total variation 2 whatever the number of steps
    assert chattering_index(np.linspace(-1, 1, T), DT) == pytest.approx(2 / (T * DT))


def test_self_motion_metrics():
    drift = [3.0, 4.0, 0.0, 5.0]
    infos = [{"time": (t + 1) * DT, "tau": np.zeros(6), "action_clipped": False,
              "termination_reason": None, "tip_drift": d, "shape_error": 0.1 * t}
             for t, d in enumerate(drift)]
    m = episode_metrics("self_motion", infos, np.zeros(4), np.zeros((4, 6)), DT, np.ones(6))
    assert m["rms_tip_drift"] == pytest.approx(math.sqrt((9 + 16 + 0 + 25) / 4))
    assert m["max_tip_drift"] == pytest.approx(5.0)
    assert m["final_shape_error"] == pytest.approx(0.3)
    assert m["control_effort"] == 0.0


def test_teleop_metrics():
    T = 10
    infos = [{"time": (t + 1) * DT, "tau": np.ones(6), "action_clipped": False,
              "termination_reason": None, "e1": np.array([3.0, 4.0]),
              "e2": np.array([0.0, -0.2]) * (t % 2), "beta": 1.0 - 0.05 * t, "y_a": 0.0}
             for t in range(T)]
    m = episode_metrics("teleop", infos, np.ones(T), np.zeros((T, 6)), DT, np.ones(6))
    assert m["rms_e1"] == pytest.approx(5.0)
    assert m["rms_e2"] == pytest.approx(0.2 / math.sqrt(2))
    assert m["min_beta"] == pytest.approx(0.55)
    assert m["return"] == pytest.approx(10.0)


def test_failure_from_termination_reason_or_exception():
    infos = tracking_infos(5, 0.1, reason="diverged: non-finite state")
    m = episode_metrics("tracking", infos, np.zeros(5), np.zeros((5, 6)), DT, terminated=True)
    assert m["failed"] is True and m["failure_reason"] == "diverged: non-finite state"
    assert failure_kind(m["failure_reason"]) == "diverged"
    # truncation (the time limit) is not a failure, even with a stale reason
    m = episode_metrics("tracking", infos, np.zeros(5), np.zeros((5, 6)), DT, terminated=False)
    assert m["failed"] is False
    # terminated without a reason (e.g. a goal reached) is not a failure
    ok = tracking_infos(5, 0.1)
    assert not episode_metrics("tracking", ok, np.zeros(5), np.zeros((5, 6)), DT,
                               terminated=True)["failed"]
    # an exception before the first step: status error (not an arm failure), metrics NaN
    m = episode_metrics("teleop", [], [], np.zeros((0, 6)), DT, error="RuntimeError: boom")
    assert m["status"] == "error" and m["error"] == "RuntimeError: boom"
    assert not m["failed"] and m["failure_reason"] is None
    assert m["steps"] == 0 and math.isnan(m["rms_e2"]) and math.isnan(m["chattering"])


def test_bad_inputs_are_named():
    infos = tracking_infos(3, 0.1)
    with pytest.raises(ValueError, match="unknown task family 'walking'"):
        episode_metrics("walking", infos, np.zeros(3), np.zeros((3, 6)), DT)
    with pytest.raises(ValueError, match="2 rewards for 3 info"):
        episode_metrics("tracking", infos, np.zeros(2), np.zeros((3, 6)), DT)
    del infos[1]["config_error"]
    with pytest.raises(KeyError, match="config_error"):
        episode_metrics("tracking", infos, np.zeros(3), np.zeros((3, 6)), DT)


def test_aggregate_mean_std_and_bootstrap_ci():
    few = aggregate([1.0, 2.0, 3.0, 4.0])
    assert few["mean"] == pytest.approx(2.5)
    assert few["std"] == pytest.approx(np.std([1, 2, 3, 4]))
    assert few["ci_low"] is None and few["ci_high"] is None and few["n"] == 4
    rng = np.random.default_rng(3)
    x = rng.normal(10.0, 2.0, size=40)
    agg = aggregate(x, confidence=0.95, n_resamples=1000, seed=0)
    assert agg["ci_low"] < agg["mean"] < agg["ci_high"]
    # about mean +- 1.96 sigma / sqrt(n) for a normal sample
    half = 1.96 * np.std(x) / math.sqrt(x.size)
    assert agg["ci_high"] - agg["ci_low"] == pytest.approx(2 * half, rel=0.25)
    # seeded: the same interval every time; another seed, another (close) interval
    assert aggregate(x, seed=0) == agg
    assert bootstrap_ci(x, seed=1) != (agg["ci_low"], agg["ci_high"])
    # a constant sample has a degenerate interval at the value
    c = aggregate(np.full(6, 0.25))
    assert c["ci_low"] == pytest.approx(0.25) and c["ci_high"] == pytest.approx(0.25)
    # non-finite values are left out and counted
    part = aggregate([1.0, math.nan, 3.0, math.inf])
    assert part["n"] == 2 and part["mean"] == pytest.approx(2.0)
    assert aggregate([])["mean"] is None


def test_summarize_failure_rate_and_kinds():
    eps = [{"failed": False, "failure_reason": None, "return": 1.0},
           {"failed": True, "failure_reason": "diverged: nan", "return": 3.0},
           {"failed": True, "failure_reason": "left limits: s2 < s_min", "return": math.nan},
           {"failed": True, "failure_reason": "left limits: k1 > k_max", "return": 5.0}]
    s = summarize(eps, ["return"])
    assert s["episodes"] == 4
    assert s["failure_rate"]["mean"] == pytest.approx(0.75)
    assert s["failures"] == {"diverged": 1, "left limits": 2}
    assert s["return"]["mean"] == pytest.approx(3.0) and s["return"]["n"] == 3
