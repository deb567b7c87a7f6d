"""The teleoperation baseline of thesis Chapter 5: slave law (5.13)-(5.14), null-space velocity
tracking (5.19)-(5.23) with the corrected sign, the manipulability sub-task (5.25)-(5.37)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import octarm_gym  # noqa: F401  (registers the env ids)
from octarm_gym.baselines import make_baseline
from octarm_gym.baselines.teleop import (
    LimitAvoidance,
    MasterController,
    TeleopGains,
    manipulability,
    master_feedback_linearizing_torque,
    null_space_error_rate,
    null_space_terms,
    pseudo_inverse_dot,
    right_pseudo_inverse,
    slave_control,
    subtask,
)
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.master_arm import MasterArm
from octarm_gym.model.planar_kinematics import planar_jacobian, planar_jacobian_dot

Q_BENT = np.array([0.35, 1.0, 0.30, -2.0, 0.40, 3.0])


@pytest.fixture(scope="module")
def model() -> PlanarPCC:
    return PlanarPCC()


def _rate(t: np.ndarray, err: np.ndarray) -> float:
    """Least-squares slope of log(err) against t."""
    return float(np.polyfit(t, np.log(err), 1)[0])


# ------------------------------------------------------------------ kinematic pieces
def test_pseudo_inverse_dot_and_subtask_gradients_match_finite_differences() -> None:
    rng = np.random.default_rng(3)
    q, qd = Q_BENT, rng.normal(0.0, 0.3, 6)
    J, Jd = planar_jacobian(q), planar_jacobian_dot(q, qd)
    Jp, A_inv = right_pseudo_inverse(J)
    np.testing.assert_allclose(J @ Jp, np.eye(2), atol=1e-13)
    h = 1e-6
    Jp_fd = (right_pseudo_inverse(planar_jacobian(q + h * qd))[0]
             - right_pseudo_inverse(planar_jacobian(q - h * qd))[0]) / (2 * h)
    np.testing.assert_allclose(pseudo_inverse_dot(J, Jd, A_inv), Jp_fd, atol=1e-8)

    sub = subtask(q, qd)
    beta = manipulability(J)
    assert sub.beta == pytest.approx(beta) and sub.y_a == pytest.approx(np.exp(-beta))
    grad_fd = np.array([(manipulability(planar_jacobian(q + h * e))
                         - manipulability(planar_jacobian(q - h * e))) / (2 * h) for e in np.eye(6)])
    # J_s = dy_a/dq = -k_y y_a dbeta/dq (5.27); g = -k_s J_s^T y_a (5.29): gradient ascent on beta
    np.testing.assert_allclose(sub.J_s, -sub.y_a * grad_fd, atol=1e-8)
    np.testing.assert_allclose(sub.g, sub.y_a**2 * grad_fd, atol=1e-8)
    assert sub.g @ grad_fd > 0
    g_fd = (subtask(q + h * qd, np.zeros(6)).g - subtask(q - h * qd, np.zeros(6)).g) / (2 * h)
    np.testing.assert_allclose(sub.g_dot, g_fd, atol=1e-8)
    assert np.abs(sub.g_dot).max() > 1e-4  # not trivially zero


def test_phi_n_lies_in_the_null_space() -> None:
    rng = np.random.default_rng(4)
    q, qd = Q_BENT, rng.normal(0.0, 0.3, 6)
    J, Jd = planar_jacobian(q), planar_jacobian_dot(q, qd)
    sub = subtask(q, qd)
    for sign in ("corrected", "printed"):
        phi, e_dot_N = null_space_terms(J, Jd, qd, sub.g, sub.g_dot, 100.0, sign)
        assert np.abs(J @ phi).max() < 1e-12  # (5.18)
        assert np.abs(J @ e_dot_N).max() < 1e-12
    with pytest.raises(ValueError, match="null_space_sign must be one of"):
        null_space_terms(J, Jd, qd, sub.g, sub.g_dot, 100.0, "plus")


# ------------------------------------------------------------------ null-space error dynamics
@pytest.mark.parametrize("sign", ["corrected", "printed"])
def test_null_space_error_derivative_matches_the_derived_dynamics(model, sign) -> None:
    """d/dt edot_N along the closed loop qdd = u2 equals -/+k_n edot_N - J^+ Jdot edot_N."""
    rng = np.random.default_rng(5)
    q, qd = Q_BENT, rng.normal(0.0, 0.2, 6)
    xm, xdm, xddm = np.array([0.2, 0.8]), np.array([0.01, -0.02]), np.array([0.1, 0.05])

    def e_dot_N(q_, qd_):
        return slave_control(model, q_, qd_, xm, xdm, xddm, null_space_sign=sign).e_dot_N

    sc = slave_control(model, q, qd, xm, xdm, xddm, null_space_sign=sign)
    h = 1e-6
    fd = (e_dot_N(q + h * qd, qd + h * sc.u) - e_dot_N(q - h * qd, qd - h * sc.u)) / (2 * h)
    J, Jd = planar_jacobian(q), planar_jacobian_dot(q, qd)
    np.testing.assert_allclose(fd, null_space_error_rate(J, Jd, sc.e_dot_N, 100.0, sign),
                               atol=1e-6 * np.abs(fd).max())


def _null_space_run(model, sign: str, seconds: float = 0.03, dt: float = 2e-4):
    """Closed loop qdd = u2 (exact model knowledge), RK4; returns t and |edot_N(t)|."""
    x_m = np.array([0.25, 0.85])
    q = Q_BENT.copy()
    J = planar_jacobian(q)
    P = np.eye(6) - right_pseudo_inverse(J)[0] @ J
    qd = P @ np.array([0.05, -0.3, 0.02, 0.4, -0.03, 0.2])  # a self-motion the sub-task did not ask for
    zero = np.zeros(2)

    def f(y):
        u = slave_control(model, y[:6], y[6:], x_m, zero, zero, null_space_sign=sign).u
        return np.concatenate([y[6:], u])

    y, ts, errs = np.concatenate([q, qd]), [], []
    for i in range(int(round(seconds / dt)) + 1):
        sc = slave_control(model, y[:6], y[6:], x_m, zero, zero, null_space_sign=sign)
        ts.append(i * dt)
        errs.append(np.linalg.norm(sc.e_dot_N))
        k1 = f(y)
        k2 = f(y + dt / 2 * k1)
        k3 = f(y + dt / 2 * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return np.array(ts), np.array(errs)


def test_null_space_error_decays_with_the_corrected_sign_and_grows_with_the_printed(model):
    k_n = TeleopGains().k_n
    t, err = _null_space_run(model, "corrected")
    rate = _rate(t, err)
    assert err[-1] < 0.1 * err[0]
    assert rate == pytest.approx(-k_n, rel=0.1)  # edd_N = -k_n edot_N - J^+ Jdot edot_N
    t, err = _null_space_run(model, "printed")
    assert err[-1] > 10 * err[0]
    assert _rate(t, err) == pytest.approx(+k_n, rel=0.1)  # the printed (5.24): +k_n


# ------------------------------------------------------------------ gains and master wrapper
def test_gains_validate_and_poles() -> None:
    g = TeleopGains()
    assert (g.k1, g.k2, g.k3, g.k4, g.k_y, g.k_s, g.k_n) == (3, 10, 10, 15, 1, 1, 100)  # (5.35)
    np.testing.assert_allclose(np.sort(g.slave_poles().real), [-5 - np.sqrt(10), -5 + np.sqrt(10)])
    np.testing.assert_allclose(g.master_poles().real, [-1.5, -1.5])
    with pytest.raises(ValueError, match="'k_n' must be a positive number"):
        TeleopGains(k_n=-100)
    with pytest.raises(ValueError, match="limit_margin"):
        LimitAvoidance(np.zeros(6), np.ones(6), 1.0, 0.7)


def test_every_default_comes_from_the_yaml(monkeypatch) -> None:
    """One source for the gains and options: the baseline YAML (k1, k2: the task's
    master_gains); the dataclass, the helpers and the constructor hold no numbers."""
    import inspect

    from octarm_gym.baselines import teleop as T
    from octarm_gym.baselines.registry import baseline_config
    from octarm_gym.envs.config import load_task_config

    yaml = baseline_config("teleop_feedback_linearization")
    master = load_task_config("teleop")["master_gains"]
    assert yaml["k1"] is None and yaml["k2"] is None  # null: the env's (task YAML) gains
    want = {**yaml, "k1": master["k1"], "k2": master["k2"]}
    assert dict(T.policy_defaults()) == want
    assert TeleopGains().as_dict() == {k: want[k] for k in TeleopGains().as_dict()}
    for fn in (T.TeleopGains, T.TeleopFeedbackLinearization.__init__, T.MasterController.__init__,
               T.subtask):
        defaults = [p.default for p in inspect.signature(fn).parameters.values()
                    if p.default is not inspect.Parameter.empty]
        assert all(d is None for d in defaults), (fn, defaults)
    # change the YAML: every default follows
    changed = {**yaml, "k3": 7.0, "k_n": 50.0, "limit_gain": 3.0, "null_space_sign": "printed"}
    monkeypatch.setattr(T, "baseline_config", lambda name: dict(changed))
    T.policy_defaults.cache_clear()
    try:
        assert (TeleopGains().k3, TeleopGains().k_n) == (7.0, 50.0)
        policy = T.TeleopFeedbackLinearization(gym.make("OctArm/Teleop-v0"))
        assert (policy.gains.k3, policy.gains.k_n, policy.limits.gain) == (7.0, 50.0, 3.0)
        assert policy.null_space_sign == "printed"
        assert T.TeleopFeedbackLinearization(gym.make("OctArm/Teleop-v0"), k3=12.0).gains.k3 == 12.0
    finally:
        T.policy_defaults.cache_clear()


def test_master_controller_wraps_the_model_law() -> None:
    arm = MasterArm()
    q1, qd1 = np.array([0.3, 1.2]), np.array([0.1, -0.2])
    x_d, xd_d, xdd_d = np.array([0.1, 0.9]), np.array([0.01, 0.0]), np.array([0.0, -0.01])
    mc = MasterController(arm, k1=3.0, k2=10.0)
    np.testing.assert_array_equal(
        mc.torque(q1, qd1, x_d, xd_d, xdd_d),
        master_feedback_linearizing_torque(arm, q1, qd1, x_d, xd_d, xdd_d, 3.0, 10.0))


def test_slave_law_gives_the_commanded_task_acceleration(model) -> None:
    """With the exact model, qdd = u2 and xdd_2 = J2 u2 + J2dot qd2 = xdd_1 + k3 e2d + k4 e2."""
    rng = np.random.default_rng(6)
    q, qd = Q_BENT, rng.normal(0.0, 0.2, 6)
    xm, xdm, xddm = np.array([0.2, 0.8]), np.array([0.01, -0.02]), np.array([0.1, 0.05])
    sc = slave_control(model, q, qd, xm, xdm, xddm, F2=np.array([1.0, -2.0]))
    F = np.array([1.0, -2.0])
    J = planar_jacobian(q)
    qdd = model.forward_dynamics(q, qd, sc.tau + J.T @ F)  # the tip force F2 acts on the plant
    np.testing.assert_allclose(qdd, sc.u, atol=1e-9)
    xdd2 = J @ qdd + planar_jacobian_dot(q, qd) @ qd
    np.testing.assert_allclose(xdd2, xddm + 10 * sc.e2_dot + 15 * sc.e2, atol=1e-9)


# ------------------------------------------------------------------ through OctArm/Teleop-v0
def _teleop_run(seconds: float, control_hz: int = 1000, **kwargs):
    env_kw = {k: kwargs.pop(k) for k in ("noise_snr_db",) if k in kwargs}
    env = gym.make("OctArm/Teleop-v0", control_hz=control_hz, episode_seconds=seconds,
                   init="thesis", **env_kw)
    policy = make_baseline("teleop_feedback_linearization", env, **kwargs)
    obs, info = env.reset(seed=0)
    infos = [info]
    done = False
    while not done:
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        infos.append(info)
        done = terminated or truncated
    t = np.array([i["time"] for i in infos])
    return env, policy, t, infos


@pytest.fixture(scope="module")
def noiseless_run():
    return _teleop_run(3.0)


def test_master_error_decays_at_the_rate_of_5_11(noiseless_run) -> None:
    _, _, t, infos = noiseless_run
    e1 = np.array([i["e1"] for i in infos])
    g = TeleopGains()
    sigma = -g.master_poles().real[0]  # 1.5 /s
    omega = abs(g.master_poles().imag[0])  # 2.78 rad/s: |e1| oscillates with period pi/omega
    n1 = np.linalg.norm(e1, axis=1)
    # |e1|^2 = exp(-2 sigma t) (a + b cos(2 omega t + c)): its peaks lie on the envelope
    peaks = np.flatnonzero((n1[1:-1] > n1[:-2]) & (n1[1:-1] >= n1[2:])) + 1
    assert len(peaks) >= 2
    assert _rate(t[peaks], n1[peaks]) == pytest.approx(-sigma, rel=0.02)
    # |e1d + sigma e1|^2 + omega^2 |e1|^2 decays exactly as exp(-2 sigma t) under (5.11)
    ed1 = np.gradient(e1, t, axis=0)
    energy = np.sqrt(np.sum((ed1 + sigma * e1) ** 2, 1) + omega**2 * np.sum(e1**2, 1))
    assert _rate(t[5:-5], energy[5:-5]) == pytest.approx(-sigma, rel=1e-3)
    assert np.linalg.norm(e1[-1]) < 0.05 * np.linalg.norm(e1[0])


def test_slave_error_decays_at_the_rate_of_5_17(noiseless_run) -> None:
    _, policy, t, infos = noiseless_run
    e2 = np.array([i["e2"] for i in infos])
    n2 = np.linalg.norm(e2, axis=1)
    slow = max(TeleopGains().slave_poles().real)  # -5 + sqrt(10) = -1.84 /s
    window = (t > 0.7) & (t < 3.0)  # after the fast pole (-8.16 /s) has died out
    assert _rate(t[window], n2[window]) == pytest.approx(slow, rel=0.02)
    assert n2[-1] < 0.01 * n2[0]
    # and the whole trajectory is the solution of e2dd + k3 e2d + k4 e2 = 0 from e2(0), e2d(0) = 0
    sol = solve_ivp(lambda _, y: np.r_[y[2:], -10 * y[2:] - 15 * y[:2]], (0, t[-1]),
                    np.r_[e2[0], 0.0, 0.0], t_eval=t, rtol=1e-10, atol=1e-12)
    assert np.abs(sol.y[:2].T - e2).max() < 2e-3 * n2[0]
    assert policy.saturation_rate == 0.0
    assert all(i["termination_reason"] is None for i in infos)


def test_beta_stays_positive_with_40_db_noise_through_the_straight_pass() -> None:
    env, _, t, infos = _teleop_run(4.0, noise_snr_db=40.0)
    assert len(infos) == 4001 and infos[-1]["termination_reason"] is None
    beta = np.array([i["beta"] for i in infos])
    y_a = np.array([i["y_a"] for i in infos])
    # the slave starts near straight (curvatures 0.01, thesis 5.5), where beta is smallest on
    # the planar arm ((5.37): the straight planar arm is not singular: beta = 0.69 there)
    assert beta.min() > 0.5 and np.all(y_a < 1.0)
    np.testing.assert_allclose(y_a, np.exp(-beta), rtol=1e-12)
    e2 = np.array([i["e2"] for i in infos])
    late = t > 2.0
    assert np.sqrt(np.mean(np.sum(e2[late] ** 2, axis=1))) < 0.05  # noise-limited, bounded


def test_manipulability_ascent_alone_leaves_the_length_limits() -> None:
    """The thesis's sub-task with no limit term lengthens s1 and shortens s2, s3 until a limit
    is crossed (why the baseline adds LimitAvoidance by default)."""
    _, _, t, infos = _teleop_run(3.0, control_hz=100, limit_gain=0.0)
    reason = infos[-1]["termination_reason"]
    assert reason is not None and "s_min" in reason and t[-1] < 2.5


def test_wrong_observation_shape_raises() -> None:
    env = gym.make("OctArm/Teleop-v0")
    policy = make_baseline("teleop_feedback_linearization", env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"observation must have shape \(22,\)"):
        policy.predict(obs[:12])
    with pytest.raises(ValueError, match=r"observation must have shape \(22,\)"):
        policy.predict(np.zeros(24))
    action, _ = policy.predict(np.stack([obs, obs]))  # batches work
    assert action.shape == (2, 6) and np.all(np.abs(action) <= 1)
    with pytest.raises(ValueError, match="null_space_sign must be one of"):
        make_baseline("teleop_feedback_linearization", env, null_space_sign="plus")
    with pytest.raises(ValueError, match="applies to the tasks"):
        make_baseline("teleop_feedback_linearization",
                      gym.make("OctArm/SelfMotion-v0", level="kinematic"))
