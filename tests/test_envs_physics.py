"""Behaviour of the envs: termination, realism knobs (noise, delay, mismatch, gravity, pneumatic
actuation), the trajectories' analytic derivatives, the self-motion modes, the teleop master."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest
from scipy.optimize import lsq_linear

import octarm_gym  # noqa: F401
from octarm_gym.envs import trajectories as T
from octarm_gym.envs.config import load_task_config
from octarm_gym.model.actuation import PneumaticActuation, PneumaticParams
from octarm_gym.model.params import default_params
from octarm_gym.model.planar_kinematics import planar_jacobian, planar_tip
from octarm_gym.model.spatial_kinematics import spatial_jacobian, spatial_tip

ZERO = np.zeros(6, np.float32)


# ---------------------------------------------------------------- termination
def test_leaving_limits_terminates_with_reason_and_finite_observation():
    env = gym.make("OctArm/ConfigTracking-v0", init_offset=0.0)
    env.reset(seed=0)
    action = np.array([1, 0, 0, 0, 0, 0], np.float32)  # full extension force on s1
    for _ in range(100):
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated:
            break
    assert terminated and not truncated
    # pushing s1 hard compresses s2 through the coupling: whichever limit goes first is named
    assert re.match(r"left limits: [sk][123] [<>] -?[sk]_m(in|ax) \(", info["termination_reason"])
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    assert np.isfinite(reward)


def test_divergence_terminates_with_reason_and_finite_observation():
    # a plant with 1e-6 of the mass is far too stiff for RK4 at 1 ms: it blows up
    env = gym.make("OctArm/ConfigTracking-v0", plant_scale={"mass": 1e-6})
    env.reset(seed=0)
    obs, reward, terminated, _, info = env.step(np.full(6, 0.5, np.float32))
    assert terminated
    assert info["termination_reason"].startswith("diverged: "), info["termination_reason"]
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    assert np.isfinite(reward) and all(np.all(np.isfinite(v)) for k, v in info.items()
                                       if isinstance(v, np.ndarray))


def test_out_of_range_action_is_clipped_and_flagged():
    env = gym.make("OctArm/ConfigTracking-v0")
    env.reset(seed=0)
    tau_max = env.unwrapped.nominal_params.tau_max
    _, _, _, _, info = env.step(np.array([2, -3, 0, 0, 0, np.nan], np.float32))
    assert info["action_clipped"]
    np.testing.assert_allclose(info["tau_command"], tau_max * [1, -1, 0, 0, 0, 0])
    _, _, _, _, info = env.step(np.full(6, 0.5, np.float32))
    assert not info["action_clipped"]


# ---------------------------------------------------------------- sensor noise and delay
def test_noise_at_40_db_has_the_intended_power_ratio():
    env = gym.make("OctArm/ConfigTracking-v0", noise_snr_db=40.0, init_offset=0.0)
    u = env.unwrapped
    sl = slice(0, 12)  # q and qd are the sensor channels
    # at rest in the rest shape: the passive arm stays there, far inside the observation Box
    # (a swinging passive arm's rates would saturate at the Box and bias the noise estimate)
    obs, _ = env.reset(seed=1, options={"q": default_params().q_rest, "qd": np.zeros(6)})
    noise = [obs[sl] - np.concatenate([u.state["q"][0], u.state["qd"][0]])]
    for _ in range(600):
        obs, *_ = env.step(ZERO)
        noise.append(obs[sl] - np.concatenate([u.state["q"][0], u.state["qd"][0]]))
        ref = u._core.desired(u.state["time"])
        np.testing.assert_array_equal(obs[12:18], ref.q[0])  # references are noise-free
    noise = np.array(noise)
    rms = u.obs_noise_std[sl] * 100.0  # signal RMS: sigma = rms * 10^(-40/20)
    p = default_params()
    np.testing.assert_allclose(rms[0:6:2], p.s0)      # lengths: the rest length s0
    np.testing.assert_allclose(rms[1:6:2], 2.0)       # curvatures: 2 1/m (common.yaml)
    snr = 10 * np.log10(rms ** 2 / noise.var(axis=0))
    np.testing.assert_allclose(snr, 40.0, atol=0.6)
    assert np.abs(noise.mean(axis=0) / noise.std(axis=0)).max() < 0.2  # zero mean
    assert np.all(u.obs_noise_std[12:] == 0)


def test_observation_delay_returns_the_measurement_of_d_steps_ago():
    d = 3
    env = gym.make("OctArm/ConfigTracking-v0", obs_delay_steps=d)
    u = env.unwrapped
    obs, _ = env.reset(seed=2)
    true_q = [u.state["q"][0]]
    for _ in range(10):
        obs, *_ = env.step(np.full(6, 0.05, np.float32))
        true_q.append(u.state["q"][0])
        np.testing.assert_array_equal(obs[:6], true_q[max(0, len(true_q) - 1 - d)])
        ref = u._core.desired(u.state["time"]).q[0]
        np.testing.assert_array_equal(obs[12:18], ref)  # the reference is not delayed


# ---------------------------------------------------------------- plant variations
def test_plant_scale_and_mismatch_change_only_the_plant():
    env = gym.make("OctArm/ConfigTracking-v0", plant_scale={"mass": 1.2, "ke": 1.2, "kb": 1.2},
                   mismatch={"kb": [0.5, 0.6]})
    u = env.unwrapped
    nominal = u.nominal_params
    env.reset(seed=0)
    plant = u.plant_params(0)
    np.testing.assert_allclose(plant.mass, 1.2 * nominal.mass)
    np.testing.assert_allclose(plant.ke, 1.2 * nominal.ke)
    ratio = plant.kb / (1.2 * nominal.kb)
    assert np.all((ratio >= 0.5) & (ratio <= 0.6))
    env.reset()
    assert not np.allclose(u.plant_params(0).kb, plant.kb)  # resampled per episode
    np.testing.assert_array_equal(u.nominal_model.params.mass, default_params().mass)


def test_gravity_hanging_pulls_along_the_base_tangent():
    env = gym.make("OctArm/ConfigTracking-v0", gravity=True, init_offset=0.0,
                   config={"init_offset": 0.0})
    u = env.unwrapped
    np.testing.assert_allclose(u.nominal_params.gravity, [0.0, 9.81])
    env.reset(seed=0, options={"q": u.nominal_params.q_rest, "qd": np.zeros(6)})
    for _ in range(20):
        env.step(ZERO)
    q = u.state["q"][0]
    assert np.all(q[0::2] > u.nominal_params.s0)        # stretched by its weight
    np.testing.assert_allclose(q[1::2], 0.0, atol=1e-12)  # and still straight


# ---------------------------------------------------------------- pneumatic actuation
@pytest.fixture(scope="module")
def pneumatic():
    p = default_params()
    pp = PneumaticParams.from_dict(load_task_config("tracking")["pneumatic"], 3)
    return p, pp, PneumaticActuation(pp, p.tau_max)


def test_pneumatic_map_reproduces_feasible_tau_and_bounds_forces(pneumatic):
    p, pp, act = pneumatic
    rng = np.random.default_rng(0)
    q = np.stack([rng.uniform(p.s_min, p.s_max, (200, 3)),
                  rng.uniform(-p.k_max, p.k_max, (200, 3))], -1).reshape(200, 6)
    tau = rng.uniform(-1, 1, (200, 6)) * p.tau_max * rng.choice([0.02, 0.2, 1.0], (200, 1))
    f = act.allocate(q, tau)
    assert np.all(f >= 0) and np.all(f <= pp.f_max[:, None] * (1 + 1e-12))
    achieved = act.generalized_forces(q, f)
    feasible_rows = 0
    for b in range(200):
        A = act.moment_arms(q[b])
        for sec in range(3):
            W = np.diag(1.0 / p.tau_max[2 * sec:2 * sec + 2])
            M = W @ A[sec].T
            rhs = W @ (tau[b, 2 * sec:2 * sec + 2] + A[sec].T @ np.full(3, pp.f_bias[sec]))
            ref = lsq_linear(M, rhs, bounds=(0, pp.f_max[sec]), method="bvls", tol=1e-14)
            mine = np.sum((M @ f[b, sec] - rhs) ** 2)
            assert mine <= np.sum((M @ ref.x - rhs) ** 2) + 1e-12  # optimal
            if ref.cost < 1e-20:  # feasible: reproduced exactly
                feasible_rows += 1
                np.testing.assert_allclose(achieved[b, 2 * sec:2 * sec + 2],
                                           tau[b, 2 * sec:2 * sec + 2], atol=1e-9)
    assert feasible_rows > 200
    # the bias pressure gives zero generalized force in every configuration
    np.testing.assert_allclose(act.generalized_forces(q, np.broadcast_to(
        pp.f_bias[:, None], (200, 3, 3))), 0.0, atol=1e-10)
    # actuator lengths follow l = s (1 - k d cos psi), their mean is the backbone length
    np.testing.assert_allclose(act.actuator_lengths(q).mean(-1), q[:, 0::2])


def test_pneumatic_env_lags_the_command_with_the_time_constant(pneumatic):
    p, pp, act = pneumatic
    env = gym.make("OctArm/ConfigTracking-v0", actuation="pneumatic", control_hz=1000)
    env.reset(seed=0, options={"q": p.q_rest, "qd": np.zeros(6)})
    a = np.array([0.2, 0, 0, 0, 0, 0], np.float32)  # 30 N extension: feasible
    _, _, _, _, info = env.step(a)
    first = info["tau"][0] / info["tau_command"][0]
    assert 0 < first < 0.05  # 1 ms into a 50 ms lag: ~1 % (mean over the step)
    steps = int(round(pp.time_constant / 1e-3)) - 1
    for _ in range(steps):
        _, _, _, _, info = env.step(a)
    # after one time constant the pressure has covered 1 - 1/e of the step
    f = act.forces(info["pressure"].reshape(3, 3))
    tau_now = act.generalized_forces(env.unwrapped.state["q"][0], f)
    assert tau_now[0] / 30.0 == pytest.approx(1 - np.exp(-1), abs=0.03)
    assert np.all(info["pressure"] >= 0) and np.all(info["pressure"] <= pp.p_max)


# ---------------------------------------------------------------- trajectories
@pytest.mark.parametrize("name", T.CONFIG_TRAJECTORIES)
def test_config_trajectories_have_analytic_derivatives_and_stay_in_limits(name):
    p = default_params()
    cfg = load_task_config("tracking")
    from octarm_gym.envs.config import per_dof
    names = ("s1", "k1", "s2", "k2", "s3", "k3")
    tcfg = {k: {**v, "range_fraction": per_dof(v["range_fraction"], names, k)}
            for k, v in cfg["trajectories"].items()}
    traj = T.make_config_trajectory(name, np.random.default_rng(3), p.q_min, p.q_max, 10.0, tcfg,
                                    per_dof(cfg["qd_ref_max"], names, "qd"),
                                    per_dof(cfg["qdd_ref_max"], names, "qdd"))
    t = np.linspace(0.0, 10.0, 2001)
    r = traj(t)
    assert r.q.shape == (2001, 6)
    h = 1e-5
    np.testing.assert_allclose(r.qd, (traj(t + h).q - traj(t - h).q) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(r.qdd, (traj(t + h).qd - traj(t - h).qd) / (2 * h), atol=1e-4)
    assert np.all(r.q >= p.q_min) and np.all(r.q <= p.q_max)
    assert np.all(np.abs(r.qd) <= per_dof(cfg["qd_ref_max"], names, "qd"))


def test_thesis_trajectories_match_the_printed_equations():
    t = np.array([0.1, 0.77, 3.0])
    w = 2 * np.pi * t
    expect = np.stack([0.35 + 0.01 * np.sin(w), 1 + 0.2 * np.sin(w), 0.35 + 0 * t,
                       2 + 0.2 * np.sin(w), 0.4 + 0.01 * np.sin(w), 3 + 0 * t], -1)  # (3.24)
    np.testing.assert_allclose(T.thesis_sim()(t).q, expect, atol=1e-15)
    w = np.pi / 4 * t
    expect = np.stack([0.38 + 0.05 * np.sin(w), 1.5 + 0.2 * np.sin(w), 0.34 + 0.02 * np.cos(w),
                       1.5 + 0.2 * np.sin(w), 0.38 + 0 * t, 3.5 + 0.2 * np.sin(w)], -1)  # (3.25)
    np.testing.assert_allclose(T.thesis_exp()(t).q, expect, atol=1e-15)
    r = T.operator_thesis()(t)  # (5.36)
    np.testing.assert_allclose(r.q, np.stack([0.01 * np.sin(t), 1 + 0.01 * np.cos(t)], -1),
                               atol=1e-15)
    np.testing.assert_allclose(r.qdd, np.stack([-0.01 * np.sin(t), -0.01 * np.cos(t)], -1),
                               atol=1e-15)


def test_tracking_env_observes_the_trajectory_module():
    env = gym.make("OctArm/ConfigTracking-v0", trajectory="thesis_exp")
    env.reset(seed=0)
    for _ in range(7):
        obs, *_ = env.step(ZERO)
    r = T.thesis_exp()(0.07)
    np.testing.assert_allclose(obs[12:30], np.concatenate([r.q, r.qd, r.qdd]), atol=1e-12)


# ---------------------------------------------------------------- self-motion
@pytest.mark.parametrize("mode", ["cc", "cl", "co", "general"])
def test_kinematic_modes_hold_their_fixed_variables_and_goal_keeps_the_tip(mode):
    from octarm_gym.envs.self_motion import FIXED, SPATIAL_NAMES
    env = gym.make("OctArm/SelfMotion-v0", mode=mode)
    u = env.unwrapped
    obs, _ = env.reset(seed=4)
    q0 = obs[:6].copy()
    np.testing.assert_allclose(spatial_tip(obs[12:18]), obs[9:12], atol=1e-9)  # goal keeps tip
    fixed = [SPATIAL_NAMES.index(n) for n in FIXED[mode]]
    assert np.all(obs[18:24][fixed] == 0) and np.all(obs[18:24][[i for i in range(6)
                                                                 if i not in fixed]] == 1)
    if mode in ("cc", "cl"):
        assert q0[2] == 0 and q0[5] == 0  # planar
    assert np.all(np.abs(q0[1::3]) > 0.5)  # bent, non-singular
    rng = np.random.default_rng(0)
    for _ in range(10):
        obs, _, _, _, info = env.step(rng.uniform(-1, 1, 6).astype(np.float32))
        assert np.all(info["tau"][fixed] == 0)
    np.testing.assert_array_equal(obs[:6][fixed], q0[fixed])
    # a null-space velocity keeps the tip (to second order in dt)
    env.reset(seed=5)
    for _ in range(10):
        q = u.state["q"][0]
        J = spatial_jacobian(q) * u.free
        v = (np.eye(6) - np.linalg.pinv(J) @ J) @ (u.free * 1.0)
        v = v / np.max(np.abs(v / u.action_scale)) * 0.5
        _, _, _, _, info = env.step((v / u.action_scale).astype(np.float32))
    assert info["tip_drift"] < 1e-3


def test_thesis_init_reproduces_figure_4_7_tip():
    env = gym.make("OctArm/SelfMotion-v0", init="thesis")
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs[9:12], [0.0, 0.5274, -0.0921], atol=1e-6)


def test_dynamic_self_motion_starts_bent_at_rest_and_measures_drift():
    env = gym.make("OctArm/SelfMotion-v0", level="dynamic")
    u = env.unwrapped
    obs, info = env.reset(seed=0)
    assert np.all(obs[6:12] == 0) and np.all(np.abs(obs[1:6:2]) >= 1.0)
    np.testing.assert_allclose(planar_tip(obs[16:22]), obs[14:16], atol=1e-9)
    assert info["tip_drift"] == 0.0
    hold = u.nominal_model.elastic_forces(obs[:6]) / u.action_scale  # hold the shape statically
    for _ in range(20):
        obs, _, _, _, info = env.step(hold.astype(np.float32))
    assert info["tip_drift"] < 2e-3
    obs, _, _, _, info = env.step(ZERO)
    for _ in range(10):
        obs, _, _, _, info = env.step(ZERO)
    assert info["tip_drift"] > 0.01  # released, the arm springs back


# ---------------------------------------------------------------- teleoperation
def test_teleop_master_closed_loop_matches_5_11_and_the_simulated_master():
    ana = gym.make("OctArm/Teleop-v0", init="thesis")
    sim = gym.make("OctArm/Teleop-v0", master_model="simulated", init="thesis")
    oa, ia = ana.reset(seed=0)
    os_, _ = sim.reset(seed=0)
    u = ana.unwrapped
    np.testing.assert_allclose(oa[12:14], [0.0, 1.01] + u._core.master_offset, atol=1e-15)
    np.testing.assert_array_equal(oa[14:16], 0.0)  # the master starts at rest
    k1, k2 = 3.0, 10.0
    lam = np.roots([1.0, k1, k2])  # e1'' + k1 e1' + k2 e1 = 0 (5.11)
    e0, ed0 = ia["e1"], np.array([0.01, 0.0])  # e1d(0) = xd_d(0) - 0
    c = np.linalg.solve(np.array([[1, 1], lam]), np.stack([e0, ed0]))
    for step in range(50):
        oa, _, _, _, ia = ana.step(ZERO)
        os_, _, _, _, is_ = sim.step(ZERO)
        t = (step + 1) * 0.01
        e_exact = np.real(c[0] * np.exp(lam[0] * t) + c[1] * np.exp(lam[1] * t))
        np.testing.assert_allclose(ia["e1"], e_exact, atol=1e-12)
        np.testing.assert_allclose(oa[12:], os_[12:], atol=1e-9)
        np.testing.assert_allclose(is_["e1"], ia["e1"], atol=1e-9)
    assert np.linalg.norm(ia["e1"]) < np.linalg.norm(e0)
    x_slave = planar_tip(oa[:6])
    np.testing.assert_allclose(ia["e2"], oa[12:14] - x_slave, atol=1e-12)
    J2 = planar_jacobian(oa[:6])  # beta (5.37) and y_a (5.25)
    assert ia["beta"] == pytest.approx(np.sqrt(np.linalg.det(J2 @ J2.T)), rel=1e-12)
    assert ia["y_a"] == pytest.approx(np.exp(-u.k_y * ia["beta"]), rel=1e-12)


def test_teleop_slave_starts_near_straight_at_rest():
    env = gym.make("OctArm/Teleop-v0", init="thesis")
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs[1:6:2], 0.01)
    np.testing.assert_allclose(obs[0:6:2], default_params().s0)
    assert np.all(obs[6:12] == 0)


def test_teleop_random_start_differs_per_seed_and_observes_the_slave_tip_and_e2():
    env = gym.make("OctArm/Teleop-v0", noise_snr_db=40)
    sl = env.unwrapped.obs_slices
    starts = []
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        assert np.all(env.unwrapped.state["qd"] == 0)  # at rest
        starts.append(obs[sl["q"]])
        # x_slave and e2 come from the measured (noisy) q and x_master, as a controller's
        tip = planar_tip(obs[sl["q"]])
        np.testing.assert_allclose(obs[sl["x_slave"]], tip, atol=1e-12)
        np.testing.assert_allclose(obs[sl["e2"]], obs[sl["x_master"]] - tip, atol=1e-12)
        assert 0 < np.linalg.norm(obs[sl["e2"]] - info["e2"]) < 0.05  # near the true e2
    assert np.ptp(np.array(starts), axis=0).max() > 0.1
    exact = gym.make("OctArm/Teleop-v0")  # without noise the observed e2 is the true one
    obs, info = exact.reset(seed=0)
    np.testing.assert_allclose(obs[sl["e2"]], info["e2"], atol=1e-12)
