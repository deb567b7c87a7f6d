"""The self-motion baseline of thesis Chapter 4: resolved rate (4.5)-(4.9), the cases (4.10),
(4.12), (4.14) and the general combination (4.20), kinematic and dynamic levels."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401  (registers the env ids)
from octarm_gym.baselines import make_baseline
from octarm_gym.baselines.self_motion import (
    CASE_COLUMN,
    general_null_space,
    planar_self_motion_velocity,
    resolved_rate,
    spatial_free_columns,
    spatial_self_motion_velocity,
)
from octarm_gym.model.planar_kinematics import planar_jacobian, planar_tip
from octarm_gym.model.spatial_kinematics import spatial_jacobian, spatial_tip

Q_SPATIAL = np.array([0.4128, 5.0, np.pi / 2, 0.3631, 2.0, 0.3])  # near Figure 4.7's shape
FIXED = {"cc": [2, 4, 5], "cl": [2, 3, 5], "co": [5], "general": []}


def _episode(env, policy, seed: int = 0):
    """Run one episode; returns q (T+1, 6), tip drift (T,), the initial shape error and the
    last info."""
    u = env.unwrapped
    obs, _ = env.reset(seed=seed)
    policy.reset()
    q0, goal, mask = (obs[u.obs_slices[k]] for k in ("q", "shape_goal", "goal_mask"))
    e0 = (q0 - goal) / (u.q_max - u.q_min)
    shape0 = float(np.sqrt(np.sum(mask * e0**2) / max(mask.sum(), 1.0)))
    qs, drifts, info = [q0.copy()], [], {}
    done = False
    while not done:
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        qs.append(obs[u.obs_slices["q"]].copy())
        drifts.append(info["tip_drift"])
        done = terminated or truncated
    return np.array(qs), np.array(drifts), shape0, info


def _moved(env, qs: np.ndarray) -> np.ndarray:
    """Range of each variable over the episode, as a fraction of its limits' range."""
    u = env.unwrapped
    return (qs.max(axis=0) - qs.min(axis=0)) / (u.q_max - u.q_min)


# ------------------------------------------------------------------ the algebra
def test_case_null_spaces_are_self_motions_and_span_the_general_one() -> None:
    J = spatial_jacobian(Q_SPATIAL)
    rng = np.random.default_rng(0)
    eps = rng.normal(size=6)
    psis = []
    for case in ("cc", "cl", "co"):
        cols = np.array([i for i in range(6) if i != CASE_COLUMN[case]])
        _, psi = resolved_rate(J[:, cols], np.zeros(3), eps[cols])
        full = np.zeros(6)
        full[cols] = psi
        assert full[CASE_COLUMN[case]] == 0.0  # (4.16)-(4.18): padded with a zero
        assert np.abs(J @ full).max() < 1e-12  # in N(J)
        psis.append(full)
    # Theorem 3: the three constrained self-motions span the 3-dimensional null space of J
    assert np.linalg.matrix_rank(np.array(psis), tol=1e-8) == 3
    np.testing.assert_allclose(general_null_space(J, eps, (0.5, -1.0, 2.0)),
                               0.5 * psis[0] - psis[1] + 2.0 * psis[2], atol=1e-12)
    # the particular solution reproduces the commanded tip velocity (4.5)
    xdot = np.array([0.01, -0.02, 0.005])
    qd = spatial_self_motion_velocity(Q_SPATIAL, spatial_tip(Q_SPATIAL) + xdot / 10.0, "general",
                                      eps, gain=10.0)
    np.testing.assert_allclose(J @ qd, xdot, atol=1e-12)


@pytest.mark.parametrize("mode", ["cc", "cl", "co", "general"])
def test_cases_leave_their_fixed_columns_alone(mode) -> None:
    q = Q_SPATIAL.copy()
    if mode in ("cc", "cl"):
        q[[2, 5]] = 0.0
    eps = np.arange(1.0, 7.0)
    qd = spatial_self_motion_velocity(q, spatial_tip(q), mode, eps)
    np.testing.assert_array_equal(qd[FIXED[mode]], 0.0)
    assert np.abs(qd).max() > 0.1  # it does move
    cols, rows = spatial_free_columns(mode)
    assert np.abs(spatial_jacobian(q)[np.ix_(rows, cols)] @ qd[cols]).max() < 1e-12
    with pytest.raises(ValueError, match="mode must be one of"):
        spatial_free_columns("cx")


@pytest.mark.parametrize(("case", "fixed"), [("general", None), ("cc", 5), ("cl", 4)])
def test_planar_n_section_cases(case, fixed) -> None:
    q = np.array([0.38, 2.0, 0.34, 2.5, 0.38, 3.0])
    xdot = np.array([0.01, -0.02])
    eps = np.array([0.1, -1.0, 0.05, 1.0, -0.1, 2.0])
    qd = planar_self_motion_velocity(q, planar_tip(q) + xdot / 10.0, eps, case, gain=10.0)
    np.testing.assert_allclose(planar_jacobian(q) @ qd, xdot, atol=1e-12)
    if fixed is not None:
        assert qd[fixed] == 0.0
    null = qd - planar_self_motion_velocity(q, planar_tip(q) + xdot / 10.0, 0 * eps, case)
    assert np.abs(planar_jacobian(q) @ null).max() < 1e-12 and np.abs(null).max() > 0.1


# ------------------------------------------------------------------ through the env
@pytest.mark.parametrize("mode", ["cc", "cl", "co", "general"])
def test_kinematic_self_motion_holds_the_tip_while_the_shape_moves(mode) -> None:
    env = gym.make("OctArm/SelfMotion-v0", level="kinematic", mode=mode, episode_seconds=5.0)
    policy = make_baseline("resolved_rate_self_motion", env)
    qs, drift, shape0, info = _episode(env, policy, seed=1)
    assert len(drift) == 500 and info["termination_reason"] is None  # 5 s at 100 Hz
    assert drift.max() < 1e-6
    moved = _moved(env, qs)
    free = [i for i in range(6) if i not in FIXED[mode]]
    # the free variables travel a meaningful part of their range (RMS > 3 %, i.e. ~1 cm in
    # s, ~0.5 /m in k, ~0.2 rad in phi), at least two of them by more than 1 %, and the
    # shape reaches the goal the env put on the same self-motion manifold
    assert np.sqrt(np.mean(moved[free] ** 2)) > 0.03
    assert np.sum(moved[free] > 0.01) >= 2
    np.testing.assert_array_equal(moved[FIXED[mode]], 0.0)
    assert shape0 > 0.03 and info["shape_error"] < 0.1 * shape0
    assert policy.saturation_rate == 0.0


def test_first_order_law_alone_drifts_more() -> None:
    """Without the corrector only ``xdot = -K e`` fights the second-order drift per step."""
    env = gym.make("OctArm/SelfMotion-v0", level="kinematic", mode="general", episode_seconds=2.0)
    plain = make_baseline("resolved_rate_self_motion", env, corrector_iterations=0)
    _, drift, _, _ = _episode(env, plain, seed=1)
    assert 1e-6 < drift.max() < 1e-2


def test_corrector_does_not_chase_sensor_noise() -> None:
    """The corrector removes the kinematics' curvature, not the measured error: with 40 dB
    sensor noise (3.8 mm on the lengths) the commands stay inside the action limits."""
    env = gym.make("OctArm/SelfMotion-v0", level="kinematic", mode="general", episode_seconds=2.0,
                   noise_snr_db=40.0)
    policy = make_baseline("resolved_rate_self_motion", env)
    _, drift, _, info = _episode(env, policy, seed=1)
    assert info["termination_reason"] is None
    assert policy.saturation_rate < 0.2
    assert drift.max() < 0.02  # noise-limited


@pytest.mark.parametrize("case", ["general", "cl"])
def test_dynamic_self_motion_tracks_the_reference_with_computed_torque(case) -> None:
    env = gym.make("OctArm/SelfMotion-v0", level="dynamic", episode_seconds=5.0)
    policy = make_baseline("resolved_rate_self_motion", env, case=case)
    qs, drift, shape0, info = _episode(env, policy, seed=1)
    assert info["termination_reason"] is None
    assert drift.max() < 2e-5  # 100 Hz held forces, exact model
    moved = _moved(env, qs)
    assert np.sqrt(np.mean(moved**2)) > 0.03
    if case == "cl":
        assert moved[4] < 1e-3  # the last section's length is held (only tracking error)
    else:
        assert shape0 > 0.03 and info["shape_error"] < 0.1 * shape0


def test_dynamic_self_motion_recovers_the_tip_under_model_mismatch() -> None:
    env = gym.make("OctArm/SelfMotion-v0", level="dynamic", episode_seconds=3.0,
                   plant_scale={"mass": 1.2, "ke": 1.2, "kb": 1.2})
    policy = make_baseline("resolved_rate_self_motion", env)
    _, drift, _, info = _episode(env, policy, seed=1)
    assert info["termination_reason"] is None
    assert drift[-1] < 1e-4 < drift.max()  # measured-tip feedback removes the offset


# ------------------------------------------------------------------ input checks
def test_wrong_observation_shape_raises() -> None:
    env = gym.make("OctArm/SelfMotion-v0", level="kinematic", mode="co")
    policy = make_baseline("resolved_rate_self_motion", env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"observation must have shape \(24,\)"):
        policy.predict(obs[:-1])
    with pytest.raises(ValueError, match=r"observation must have shape \(24,\)"):
        policy.predict(np.zeros((2, 3, 24)))
    with pytest.raises(ValueError, match="mode must be one of"):
        make_baseline("resolved_rate_self_motion", env, mode="cx")
    with pytest.raises(ValueError, match="moves variables the env's mode 'co' holds fixed"):
        make_baseline("resolved_rate_self_motion", env, mode="general")
    with pytest.raises(ValueError, match="case must be one of"):
        make_baseline("resolved_rate_self_motion",
                      gym.make("OctArm/SelfMotion-v0", level="dynamic"), case="co")
