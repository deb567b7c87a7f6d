"""``OctArm/SpatialTracking-v0``: the 9-DOF tracking task on ``SpatialPCC``.

Contract, the planar task reproduced in the X-Z plane (torque and pneumatic), the
curvature-disk limit, batched rows equal to single envs, gravity, the 9-extensor allocation,
rewards that cannot be gamed by crashing, and the model-generic baselines tracking from the
observation and the nominal model only (Gymnasium's and SB3's checkers and the rgb_array
frames: tests/test_envs_checkers.py, tests/test_envs_training.py)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from test_envs_reward import Constant  # constant actions: full scale leaves the limits

import octarm_gym  # noqa: F401  (registers the ids)
from octarm_gym.baselines import make_baseline
from octarm_gym.envs.trajectories import whirl

ID = "OctArm/SpatialTracking-v0"
BASELINES = ("computed_torque_pd", "sliding_mode_boundary_layer")


def run(env: gym.Env, policy, seed: int) -> tuple[float, bool, np.ndarray, int]:
    """``(return, terminated, config errors (T, 9), steps)`` of one episode."""
    obs, _ = env.reset(seed=seed)
    ret, errors = 0.0, []
    while True:
        action, _ = policy.predict(obs)
        obs, r, terminated, truncated, info = env.step(action)
        ret += r
        errors.append(info["config_error"])
        assert env.observation_space.contains(obs)
        if terminated or truncated:
            return ret, terminated, np.asarray(errors), len(errors)


def test_layout_attributes_and_info():
    env = gym.make(ID)
    u = env.unwrapped
    assert u.task == "spatial_tracking" and u.q_names[:3] == ("s1", "kx1", "ky1")
    for i, name in enumerate(("q", "qd", "q_d", "qd_d", "qdd_d")):
        assert u.obs_slices[name] == slice(9 * i, 9 * i + 9)
    assert env.observation_space.shape == (45,) and env.action_space.shape == (9,)
    np.testing.assert_array_equal(u.action_scale, u.nominal_model.tau_max)
    np.testing.assert_array_equal(u.action_scale[:3], [150.0, 40.0, 40.0])
    assert u.nominal_model.params is u.nominal_params
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(obs[18:27], whirl()(0.0).q)  # the default trajectory
    obs, reward, terminated, truncated, info = env.step(np.zeros(9, np.float32))
    assert info["config_error"].shape == (9,) and info["tau"].shape == (9,)
    assert 0 < reward <= 1 and not terminated and info["termination_reason"] is None


def test_planar_trajectory_reproduces_config_tracking_in_the_xz_plane():
    """With ky = 0 and planar forces, SpatialPCC is PlanarPCC (docs/MODEL.md section 3): the same
    states and errors step by step, to rounding (each observation channel's entries
    ``s, kx`` against the planar ``s, k``, and ``ky = 0``)."""
    planar = gym.make("OctArm/ConfigTracking-v0", trajectory="thesis_sim", init_offset=0.0)
    spatial = gym.make(ID, trajectory="thesis_sim", init_offset=0.0)
    po, _ = planar.reset(seed=0)
    so, _ = spatial.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(-0.05, 0.05, 6).astype(np.float32)
        a9 = np.zeros(9, np.float32)
        a9[0::3], a9[1::3] = a[0::2], a[1::2]
        po, *_, pi = planar.step(a)
        so, *_, si = spatial.step(a9)
        np.testing.assert_allclose(so[0::3][:12], po[0::2][:12], atol=1e-10)
        np.testing.assert_allclose(so[1::3][:12], po[1::2][:12], atol=1e-9)
        np.testing.assert_allclose(so[2::3][:12], 0.0, atol=1e-12)
        np.testing.assert_allclose(si["config_error"][1::3], pi["config_error"][1::2], atol=1e-9)


def test_curvature_disk_limit_terminates_with_a_reason():
    env = gym.make(ID)
    u = env.unwrapped
    q = u.nominal_model.q_rest.copy()
    q[1] = q[2] = 0.75 * u.k_max[0]  # inside the Box, |k1| = 1.06 k_max
    obs, _ = env.reset(seed=0, options={"q": q})
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(np.zeros(9, np.float32))
    assert terminated and not truncated
    assert info["termination_reason"].startswith("left limits: |k1| > k_max (|k1| = ")
    assert reward < 0 and env.observation_space.contains(obs)


def test_vector_rows_reproduce_single_envs_with_mismatch_and_noise():
    kwargs = {"trajectory": "sines", "mismatch": True, "noise_snr_db": 40.0,
              "episode_seconds": 0.1}
    venv = gym.make_vec(ID, num_envs=3, vectorization_mode="vector_entry_point", **kwargs)
    obs_v, _ = venv.reset(seed=5)
    singles = [gym.make(ID, **kwargs) for _ in range(3)]
    obs_s = [e.reset(seed=5 + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_array_equal(obs_v, np.stack(obs_s))
    rng = np.random.default_rng(1)
    done = np.zeros(3, bool)
    for _ in range(14):  # past the time limit: the vector env autoresets on the next step
        a = rng.uniform(-0.1, 0.1, (3, 9)).astype(np.float32)
        obs_v, r_v, te_v, tr_v, _ = venv.step(a)
        for i, e in enumerate(singles):
            if done[i]:
                (o, _), r, te, tr = e.reset(), 0.0, False, False
            else:
                o, r, te, tr, _ = e.step(a[i])
            done[i] = te or tr
            np.testing.assert_array_equal(obs_v[i], o)
            assert (r_v[i], te_v[i], tr_v[i]) == (r, te, tr)


def test_gravity_forms_and_validation():
    def nominal(**kw):
        return gym.make(ID, **kw).unwrapped.nominal_model.gravity_vector

    np.testing.assert_array_equal(nominal(gravity=True), [0.0, 0.0, 9.81])
    np.testing.assert_array_equal(nominal(gravity=(1.0, 2.0)), [1.0, 0.0, 2.0])
    np.testing.assert_array_equal(nominal(gravity=(1.0, 2.0, 3.0)), [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(nominal(), [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"gravity must be a bool, a pair .* or a triple"):
        gym.make(ID, gravity=(1.0, 2.0, 3.0, 4.0))
    # gravity along +Y pulls the straight, unforced arm toward +Y only
    env = gym.make(ID, gravity=(0.0, 9.81, 0.0))
    model = env.unwrapped.nominal_model
    env.reset(seed=0, options={"q": model.q_rest, "qd": np.zeros(9)})
    for _ in range(10):
        env.step(np.zeros(9, np.float32))
    tip = model.tip(env.unwrapped.state["q"][0])
    assert tip[1] > 1e-3 and abs(tip[0]) < 1e-12


def test_pneumatic_in_the_xz_plane_is_the_planar_pneumatic_arm():
    """Nine extensors (SpatialPneumaticActuation): with ky = 0 commands the two off-plane
    actuators of a section share their force, as the planar allocation splits it, so the
    spatial pneumatic task reproduces the planar one in the X-Z plane, including the
    saturated (bounded least-squares) commands and the pressure lag."""
    kw = {"trajectory": "thesis_sim", "init_offset": 0.0, "actuation": "pneumatic"}
    planar, spatial = gym.make("OctArm/ConfigTracking-v0", **kw), gym.make(ID, **kw)
    planar.reset(seed=0)
    spatial.reset(seed=0)
    rng = np.random.default_rng(0)
    for i in range(15):
        a = rng.uniform(-0.3, 0.3, 6).astype(np.float32) * (3.0 if i > 10 else 1.0)
        a9 = np.zeros(9, np.float32)
        a9[0::3], a9[1::3] = a[0::2], a[1::2]
        po, *_, pi = planar.step(a)
        so, *_, si = spatial.step(a9)
        np.testing.assert_allclose(si["pressure"], pi["pressure"], rtol=1e-9)
        np.testing.assert_allclose(so[0::3][:6], po[0::2][:6], atol=1e-9)
        np.testing.assert_allclose(so[1::3][:6], po[1::2][:6], atol=1e-7)
        np.testing.assert_allclose(so[2::3][:6], 0.0, atol=1e-9)


def test_spatial_allocation_is_exact_when_feasible_and_optimal_in_the_box():
    from scipy.optimize import lsq_linear

    u = gym.make(ID, actuation="pneumatic").unwrapped
    act = u._core.pneumatic
    p = act.params
    rng = np.random.default_rng(0)
    q = np.tile(u.nominal_model.q_rest, (40, 1))
    q[:, 1::3], q[:, 2::3] = rng.uniform(-5, 5, (40, 3)), rng.uniform(-5, 5, (40, 3))
    f_true = rng.uniform(0, 1, (40, 3, 3)) * p.f_max[:, None]
    np.testing.assert_allclose(act.allocate(q, act.generalized_forces(q, f_true)), f_true,
                               atol=1e-9)
    tau = rng.normal(size=(40, 9)) * u.action_scale
    f = act.allocate(q, tau)
    assert f.min() >= 0 and np.all(f <= p.f_max[:, None])
    w = 1.0 / u.action_scale.reshape(3, 3)
    A = act.moment_arms(q)
    for b in range(10):
        for i in range(3):
            At = A[b, i].T
            target = tau[b, 3 * i:3 * i + 3] + At @ np.full(3, p.f_bias[i])
            ref = lsq_linear(w[i][:, None] * At, w[i] * target, bounds=(0, p.f_max[i]),
                             method="bvls", tol=1e-12).x

            def obj(x, At=At, target=target, i=i):
                return np.sum((w[i] * (At @ x - target)) ** 2)

            assert obj(f[b, i]) <= obj(ref) * (1 + 1e-9) + 1e-12


def test_crashing_scores_below_zero_and_the_surviving_baselines():
    env = gym.make(ID, episode_seconds=2.0)
    for seed in (0, 1):
        crash, crashed, _, _ = run(env, Constant(1.0, 9), seed)
        zero, zero_failed, _, _ = run(env, Constant(0.0, 9), seed)
        assert crashed and not zero_failed and crash < 0 < zero
        for name in BASELINES:
            ret, failed, _, _ = run(env, make_baseline(name, env.unwrapped), seed)
            assert not failed and crash < 0 < zero < ret, (name, crash, zero, ret)


@pytest.mark.parametrize("trajectory", ["whirl", "sines"])
def test_model_based_baselines_track_from_the_observation(trajectory):
    """Computed-torque PD and the boundary-layer sliding mode (gains of thesis 3.4, each
    curvature gain on kx and ky) on the nominal 9-DOF task: no failure, an RMS configuration
    error far below the passive arm's."""
    env = gym.make(ID, trajectory=trajectory, episode_seconds=4.0)
    def rms(err: np.ndarray) -> tuple[float, float, float]:  # all, lengths, curvatures
        return tuple(float(np.sqrt(np.mean(e ** 2)))
                     for e in (err, err[:, 0::3], np.delete(err, np.s_[0::3], axis=1)))

    _, zero_failed, zero_err, _ = run(env, make_baseline("zero", env.unwrapped), 0)
    zero = rms(zero_err)
    for name in BASELINES:
        policy = make_baseline(name, env.unwrapped)
        _, failed, err, steps = run(env, policy, 0)
        assert not failed and steps == 400
        got = rms(err)
        assert got[0] < 0.45 * zero[0] and got[2] < 0.45 * zero[2], (name, got, zero)
        assert got[1] < zero[1], (name, got, zero)
        if trajectory == "whirl":  # (the random sines ask for length forces beyond tau_max)
            assert policy.saturation_rate == 0.0


def test_spatial_gains_expand_the_planar_order():
    env = gym.make(ID)
    pd = make_baseline("computed_torque_pd", env.unwrapped)
    np.testing.assert_array_equal(pd.kp, [10, 100, 100, 10, 100, 100, 500, 100, 100])
    pd9 = make_baseline("computed_torque_pd", env.unwrapped, kp=list(range(1, 10)))
    np.testing.assert_array_equal(pd9.kp, np.arange(1, 10))
    with pytest.raises(ValueError, match="kp must be a number or a list of 9"):
        make_baseline("computed_torque_pd", env.unwrapped, kp=[1.0] * 5)


def test_rgb_array_is_one_3d_view():
    env = gym.make(ID, render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape == (320, 320, 3)
    assert [ax.name for ax in env.unwrapped._renderer.fig.axes] == ["3d"]
    env.close()
