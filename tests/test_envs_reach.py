"""``OctArm/Reach-v0``: layout, obstacle placement guarantee, contact termination, rendering."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import octarm_gym  # noqa: F401  (registers the ids)
from octarm_gym.model.obstacles import backbone_clearance
from octarm_gym.model.planar_kinematics import planar_backbone, planar_tip

ID = "OctArm/Reach-v0"


def test_observation_carries_target_and_obstacles_and_tip_from_measured_q():
    env = gym.make(ID, n_obstacles=3)
    u = env.unwrapped
    obs, info = env.reset(seed=4)
    core = u._core
    assert env.observation_space.shape == (16 + 9,)
    np.testing.assert_allclose(obs[u.obs_slices["target"]], core.target[0])
    o = obs[u.obs_slices["obstacles"]].reshape(3, 3)
    np.testing.assert_allclose(o[:, :2], core.centers[0])
    np.testing.assert_allclose(o[:, 2], core.radii[0])
    np.testing.assert_allclose(obs[u.obs_slices["tip"]], planar_tip(obs[:6]), atol=1e-12)
    assert info["tip_error"] == pytest.approx(np.linalg.norm(core.target[0] - planar_tip(core.q[0])))
    # noise: the tip channel is recomputed from the noisy q
    env = gym.make(ID, noise_snr_db=20.0)
    obs, _ = env.reset(seed=1)
    np.testing.assert_allclose(obs[12:14], planar_tip(obs[:6]), atol=1e-12)
    assert not np.allclose(obs[:6], env.unwrapped.state["q"][0])


@pytest.mark.parametrize("spatial", [False, True], ids=["planar", "3d"])
@pytest.mark.parametrize("seed", range(4))
def test_obstacles_leave_a_collision_free_path_and_a_clear_target(seed, spatial):
    env = gym.make(ID, n_obstacles=2, spatial=spatial)
    env.reset(seed=seed)
    core = env.unwrapped._core
    d = core.dim
    model = core.nominal_model if spatial else None
    margin = core.config["obstacles"]["placement_margin"]
    q0, goal = core.q[0], core.goal_q[0]
    np.testing.assert_allclose(core._tip_of(goal), core.target[0])
    lam = np.linspace(0.0, 1.0, 41)[:, None]
    path = (1 - lam) * q0 + lam * goal
    c = backbone_clearance(path, np.broadcast_to(core.centers[0], (41, 2, d)),
                           np.broadcast_to(core.radii[0], (41, 2)), core.contact_points,
                           model=model)
    assert c.clearance.min() > 0.5 * margin  # checked at 11 shapes, tested at 41
    start = backbone_clearance(q0[None], core.centers[:1], core.radii[:1], model=model)
    assert start.clearance.min() > core.config["obstacles"]["start_margin"] - 1e-9
    gap = np.linalg.norm(core.target[0] - core.centers[0], axis=1) - core.radii[0]
    assert np.all(gap > margin)
    dist = np.linalg.norm(core.target[0] - core._tip_of(q0))
    lo, hi = core.config["target"]["distance"]
    assert lo - 1e-9 <= dist <= hi + 1e-9


def test_contact_terminates_with_the_reason_and_the_penalty():
    env = gym.make(ID, n_obstacles=2)
    q = np.array([0.38, 2.0, 0.34, 2.5, 0.38, 3.0])  # bent: not an equilibrium
    # two obstacles whose surfaces lie 1 mm off both sides of the middle of section 2: the
    # passive arm (springing back toward straight) moves that point sideways into one of them
    pts = planar_backbone(q, 12)
    p, tangent = pts[18], pts[19] - pts[17]
    normal = np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
    obst = [[*(p + s * 0.041 * normal), 0.04] for s in (1.0, -1.0)]
    obs, info = env.reset(seed=0, options={"q": q, "obstacles": obst})
    assert info["clearance"] == pytest.approx(0.001, abs=5e-4)
    for _ in range(50):
        obs, r, terminated, truncated, info = env.step(np.zeros(6, np.float32))
        if terminated:
            break
    assert terminated and info["termination_reason"].startswith("contact: the backbone touched "
                                                                "obstacle ")
    assert "(section 2," in info["termination_reason"]
    assert info["clearance"] < 0
    assert r <= 1.0 - env.unwrapped.termination_penalty
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)


def test_no_obstacles_and_bad_kwargs():
    env = gym.make(ID, n_obstacles=0)
    obs, info = env.reset(seed=0)
    assert "obstacles" not in env.unwrapped.obs_slices and obs.shape == (16,)
    assert info["clearance"] == np.inf
    for bad in (-1, 9, 1.5, True):
        with pytest.raises(ValueError, match=r"n_obstacles must be an integer in \[0, 8\]"):
            gym.make(ID, n_obstacles=bad)
    with pytest.raises(ValueError, match="reset option 'obstacles' must be 1 rows"):
        gym.make(ID).reset(seed=0, options={"obstacles": [[0, 0, 0.1], [1, 1, 0.1]]})
    with pytest.raises(ValueError, match="reset option 'target'"):
        gym.make(ID).reset(seed=0, options={"target": [0.1]})


def test_rgb_array_draws_the_obstacles_and_the_target():
    env = gym.make(ID, render_mode="rgb_array", n_obstacles=1)
    env.reset(seed=2)
    frame = env.render()
    assert frame.shape == (320, 320, 3) and frame.dtype == np.uint8
    grey = np.all(np.abs(frame.astype(int) - 191) <= 2, axis=-1)   # facecolor "0.75"
    red = (frame[..., 0] > 180) & (frame[..., 1] < 80) & (frame[..., 2] < 100)  # crimson cross
    assert grey.sum() > 50 and red.sum() > 5
    env.close()


@pytest.mark.parametrize("spatial", [False, True], ids=["planar", "3d"])
def test_vector_env_rows_equal_single_envs(spatial):
    kw = {"n_obstacles": 2, "episode_seconds": 0.05, "spatial": spatial, "mismatch": True,
          "noise_snr_db": 40.0, "obs_delay_steps": 1}
    venv = gym.make_vec(ID, num_envs=3, vectorization_mode="vector_entry_point", **kw)
    obs, _ = venv.reset(seed=7)
    rng = np.random.default_rng(0)
    n_a = venv.single_action_space.shape[0]
    acts = rng.uniform(-0.2, 0.2, size=(4, 3, n_a)).astype(np.float32)
    vec = [obs]
    for a in acts:
        vec.append(venv.step(a)[0])
    for i in range(3):
        env = gym.make(ID, **kw)
        o, _ = env.reset(seed=7 + i)
        np.testing.assert_array_equal(o, vec[0][i])
        for t, a in enumerate(acts[:4]):
            o, _, term, trunc, _ = env.step(a[i])
            if t < 4 and not (term or trunc):
                np.testing.assert_array_equal(o, vec[t + 1][i])
            if term or trunc:
                break


def test_spatial_reach_layout_contact_and_rendering():
    env = gym.make(ID, spatial=True, n_obstacles=2, render_mode="rgb_array")
    u = env.unwrapped
    obs, info = env.reset(seed=3)
    assert env.observation_space.shape == (18 + 6 + 8,) and env.action_space.shape == (9,)
    assert [k for k in u.obs_slices] == ["q", "qd", "tip", "target", "obstacles"]
    assert type(u.nominal_model).__name__ == "SpatialPCC" and u.spatial
    np.testing.assert_allclose(obs[u.obs_slices["tip"]], u.nominal_model.tip(obs[:9]),
                               atol=1e-12)
    o = obs[u.obs_slices["obstacles"]].reshape(2, 4)
    np.testing.assert_allclose(o[:, :3], u._core.centers[0])
    frame = env.render()
    assert frame.shape == (320, 320, 3)
    # spheres around a point of the bent (springing back) arm, off the X-Z plane too
    q = u.nominal_model.q_rest.copy()
    q[[1, 2, 4, 5, 7, 8]] = [2.0, 1.0, 2.5, -1.0, 3.0, 0.5]
    pts = u.nominal_model.backbone(q, 12)
    p, tangent = pts[18], pts[19] - pts[17]
    n1 = np.cross(tangent, [0.0, 0.0, 1.0])
    n1 /= np.linalg.norm(n1)
    obst = [[*(p + s * 0.041 * n1), 0.04] for s in (1.0, -1.0)]
    env.reset(seed=3, options={"q": q, "obstacles": obst})
    for _ in range(60):
        obs, r, terminated, _, info = env.step(np.zeros(9, np.float32))
        if terminated:
            break
    assert terminated and info["termination_reason"].startswith("contact:"), info
    with pytest.raises(ValueError, match="spatial must be True or False"):
        gym.make(ID, spatial="yes")
    with pytest.raises(ValueError, match=r"'obstacles' must be 1 rows \(X, Y, Z, radius\)"):
        gym.make(ID, spatial=True).reset(seed=0, options={"obstacles": [[0.0, 0.0, 0.1]]})
    env.close()
