"""Configuration-space baselines (thesis Chapter 3): computed-torque PD, sliding mode, floor
policies, the registry, and ``octarm reproduce chapter3``.

The closed loops run through ``OctArm/ConfigTracking-v0`` at the thesis's 1 kHz (the
policies see observations only). Where the env cannot go (control faster than its 1 ms
physics step), a small loop on the model itself shows the sampled-data effect.
"""

from __future__ import annotations

import argparse
import functools
import json
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

from octarm_gym.apps.reproduce.common import rollout
from octarm_gym.baselines import BASELINES, baseline_tasks, make_baseline  # registers the envs
from octarm_gym.baselines.base import BaselinePolicy
from octarm_gym.envs.trajectories import thesis_sim
from octarm_gym.model.dynamics import PlanarPCC
from octarm_gym.model.params import default_params

ENV_ID = "OctArm/ConfigTracking-v0"
MISMATCH = {"mass": 1.2, "ke": 1.2, "kb": 1.2}  # the plant of the robustness comparison
SECONDS = 3.0
LENGTHS, CURVATURES = slice(0, None, 2), slice(1, None, 2)


def make_env(plant_scale=None, seconds=SECONDS, **kw):
    return gym.make(ENV_ID, trajectory="thesis_sim", control_hz=1000, episode_seconds=seconds,
                    plant_scale=plant_scale, **kw)


@functools.cache
def env_run(name: str, mismatch: bool, overrides: tuple = ()):
    """One 3 s rollout at 1 kHz from the env's seeded initial offset (cached per module)."""
    env = make_env(MISMATCH if mismatch else None)
    policy = make_baseline(name, env, **dict(overrides))
    ro = rollout(env, policy, seed=0)
    env.close()
    e0 = ro.obs[0][12:18] - ro.obs[0][:6]  # q_d(0) - q(0) at reset
    return ro, ro.stack("config_error"), e0, policy


BL = (("boundary_layer", "auto"),)


def rms(e):
    return np.sqrt(np.mean(np.asarray(e) ** 2, axis=0))


def model_loop(policy, plant: PlanarPCC, seconds: float, dt: float) -> np.ndarray:
    """Sampled-data loop on the model at control period ``dt`` (start on the trajectory);
    returns the errors ``(T, 6)``. The observation is assembled in the env's layout."""
    traj = thesis_sim()
    sl = policy.obs_slices
    ref = traj(0.0)
    q, qd = ref.q.copy(), ref.qd.copy()
    errors = []
    obs = np.empty(policy.obs_dim)
    for k in range(int(round(seconds / dt))):
        ref = traj(k * dt)
        for key, val in (("q", q), ("qd", qd), ("q_d", ref.q), ("qd_d", ref.qd),
                         ("qdd_d", ref.qdd)):
            obs[sl[key]] = val
        action, _ = policy.predict(obs)
        q, qd, status = plant.step(q, qd, np.asarray(action, float) * policy.action_scale, dt)
        assert status == 0
        errors.append(traj((k + 1) * dt).q - q)
    return np.asarray(errors)


# ---------------------------------------------------------------------------- convergence
def test_pd_converges_as_designed_with_exact_model():
    """Exact model: edd + Kv edot + Kp e = 0 per DOF (3.3)-(3.4), up to the zero-order hold."""
    ro, e, e0, policy = env_run("computed_torque_pd", False)
    assert not ro.terminated
    kp, kv = policy.kp, policy.kv
    ed0 = ro.obs[0][18:24] - ro.obs[0][6:12]
    l1 = (-kv + np.sqrt(kv**2 - 4 * kp)) / 2   # the thesis gains are overdamped
    l2 = (-kv - np.sqrt(kv**2 - 4 * kp)) / 2
    c1 = (ed0 - l2 * e0) / (l1 - l2)
    pred = c1 * np.exp(l1 * ro.t[:, None]) + (e0 - c1) * np.exp(l2 * ro.t[:, None])
    assert np.all(np.abs(e - pred).max(axis=0) <= 0.2 * np.abs(e0))
    final = np.abs(e[-250:]).max(axis=0)
    assert np.all(final <= 0.8 * np.abs(e0))          # decreasing (s1: pole at -0.2 /s)
    assert final[LENGTHS].max() < 5e-3 and final[CURVATURES].max() < 2e-2  # m, 1/m
    assert policy.saturation_rate == 0.0


def test_sliding_mode_converges_with_exact_model_boundary_layer():
    """At 1 kHz the sliding mode converges with the 'auto' boundary layer."""
    ro, e, e0, policy = env_run("sliding_mode", False, BL)
    assert not ro.terminated
    final = np.abs(e[-250:]).max(axis=0)
    assert np.all(final <= 0.7 * np.abs(e0))
    assert final[LENGTHS].max() < 5e-3 and final[CURVATURES].max() < 0.15
    assert policy.saturation_rate == 0.0


def test_sliding_mode_sign_chatters_at_1khz_and_converges_when_sampled_faster():
    """Pure sgn(r) with the thesis gains: at the thesis's 1 kHz the sampled switching on the
    light curvature DOFs (smallest eigenvalue of M ~1e-4) makes r chatter by ~K dt/lambda_min
    per step and the arm drifts off; the error shrinks with the control period (continuous-
    time limit of the proof)."""
    ro, e, _, _ = env_run("sliding_mode", False)
    _, e_bl, _, _ = env_run("sliding_mode", False, BL)
    assert ro.terminated or rms(e)[CURVATURES].min() > 10 * rms(e_bl)[CURVATURES].max()
    env = make_env()
    policy = make_baseline("sliding_mode", env)
    plant = PlanarPCC(default_params())
    e_slow = model_loop(policy, plant, 0.3, 1e-3)
    e_fast = model_loop(policy, plant, 0.3, 1e-4)
    assert np.all(rms(e_fast) < 0.3 * rms(e_slow))
    assert rms(e_fast)[LENGTHS].max() < 1e-3 and rms(e_fast)[CURVATURES].max() < 0.2


# ---------------------------------------------------------------------------- robustness
def test_mismatch_comparison_at_1khz():
    """Plant masses and stiffnesses +20 %, 1 kHz, through the env. The thesis claims the
    sliding mode beats PD. Our physics: it does on the lengths but not on the curvatures,
    which neither controller holds (the PD's M_hat Kp is tiny against the bending stiffness,
    and the sampled sgn chatters on the light curvature DOFs)."""
    _, e_pd, _, pd = env_run("computed_torque_pd", True)
    _, e_smc, _, smc = env_run("sliding_mode", True)
    r_pd, r_smc = rms(e_pd), rms(e_smc)
    assert rms(e_smc[:, LENGTHS].ravel()) < 0.75 * rms(e_pd[:, LENGTHS].ravel())
    assert rms(e_smc[:, CURVATURES].ravel()) > 1.2 * rms(e_pd[:, CURVATURES].ravel())
    assert r_smc[0] < r_pd[0] and r_smc[2] < r_pd[2]                 # s1, s2
    assert np.all(r_smc[CURVATURES] > r_pd[CURVATURES])               # k1, k2, k3
    assert pd.saturation_rate == 0.0 and smc.saturation_rate == 0.0


def test_mismatch_sliding_mode_beats_pd_when_sampled_at_10khz():
    """The thesis's claim holds once the loop is fast enough for the switching term: the
    same controllers at 10 kHz on the +20 % plant (model loop; the env's physics step is
    1 ms)."""
    env = make_env()
    plant = PlanarPCC(default_params().scaled(**MISMATCH))
    e_pd = model_loop(make_baseline("computed_torque_pd", env), plant, 0.5, 1e-4)
    e_smc = model_loop(make_baseline("sliding_mode", env), plant, 0.5, 1e-4)
    assert np.all(rms(e_smc) < 0.7 * rms(e_pd))


def test_switching_gain_bounds_the_scaled_plant_error():
    """(3.22) with the delta bound: K - eta = delta |nominal terms| dominates the true model
    error when every plant term is the nominal one scaled by 1.2 (delta = 0.25)."""
    env = make_env(MISMATCH)
    smc = make_baseline("sliding_mode", env)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    batch = np.repeat(obs[None], 8, axis=0)
    batch[:, 6:12] += rng.normal(0, 0.5, (8, 6)) * np.array([0.1, 5, 0.1, 5, 0.1, 5])
    terms = smc.terms(batch)
    nominal = smc.nominal_model
    plant = PlanarPCC(default_params().scaled(**MISMATCH))
    q, qd = batch[:, :6], batch[:, 6:12]

    def model_terms(m):
        return (np.einsum("bij,bj->bi", m.mass_matrix(q), terms.qdd_r)
                + np.einsum("bij,bj->bi", m.coriolis_matrix(q, qd), terms.qd_r)
                + m.gravity(q) + m.elastic_forces(q))

    err = model_terms(plant) - model_terms(nominal)
    assert np.allclose(terms.gain - smc.eta, 0.25 * np.abs(model_terms(nominal)))
    assert np.all(np.abs(err) + smc.eta <= terms.gain + 1e-12)


# ---------------------------------------------------------------------------- forms
def test_proof_and_printed_forms_differ_by_N_hat_r():
    env = make_env()
    obs, _ = env.reset(seed=1)
    obs = obs.copy()
    obs[6:12] += np.array([0.05, 2.0, -0.05, 3.0, 0.02, -4.0])  # qd != qd_d, so r != 0
    proof = make_baseline("sliding_mode", env)
    printed = make_baseline("sliding_mode", env, form="printed")
    tp, tr = proof.terms(obs[None]), printed.terms(obs[None])
    n_hat = proof.nominal_model.coriolis_matrix(obs[:6], obs[6:12])
    assert np.allclose(tp.feedforward - tr.feedforward, n_hat @ tp.r[0], atol=1e-12)
    assert np.abs(tp.feedforward - tr.feedforward).max() > 1e-3
    assert np.allclose(tp.gain, tr.gain)            # same (3.22) bound in both forms
    a_p, _ = proof.predict(obs)
    a_r, _ = printed.predict(obs)
    assert not np.allclose(a_p, a_r)


# ---------------------------------------------------------------------------- policy API
def test_wrong_observation_shape_raises_naming_the_expected_shape():
    env = make_env()
    for name in [n for n in BASELINES if "tracking" in baseline_tasks(n)]:
        policy = make_baseline(name, env)
        for bad in (np.zeros(29), np.zeros((2, 3, 30)), np.zeros((4, 31))):
            with pytest.raises(ValueError, match=r"\(30,\)"):
                policy.predict(bad)


def test_batch_predict_matches_single():
    env = make_env()
    obs = np.stack([env.reset(seed=s)[0] for s in range(4)])
    for name in ("computed_torque_pd", "sliding_mode"):
        policy = make_baseline(name, env)
        a_batch, state = policy.predict(obs)
        assert a_batch.shape == (4, 6) and a_batch.dtype == np.float32 and state is None
        for i in range(4):
            assert np.allclose(policy.predict(obs[i])[0], a_batch[i])


def test_saturation_mapping_and_rate():
    env = make_env()
    scale = env.unwrapped.action_scale
    policy = make_baseline("zero", env)
    cmd = np.array([[0.5, -2.0, 0.0, 1.0, 0.0, 0.0], [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]]) * scale
    action, exceeded = policy.command_to_action(cmd)
    assert np.allclose(action[0], [0.5, -1.0, 0.0, 1.0, 0.0, 0.0])
    assert np.allclose(action[1], 0.1)
    assert exceeded.tolist() == [True, False]       # exactly at the limit is not exceeding
    # a stiff PD far from the trajectory saturates on every call; reset clears the count
    obs, _ = env.reset(seed=0)
    on = obs.copy()
    on[:12] = obs[12:24]                       # exactly on the trajectory: no feedback
    far = on.copy()
    far[:6] += np.array([0.05, 2.0, 0.05, 2.0, 0.05, 2.0])
    pd = make_baseline("computed_torque_pd", env, kp=1e5)
    for o in (far, far, on):
        a, _ = pd.predict(o)
        assert np.all(np.abs(a) <= 1.0)
    assert pd.saturation_rate == pytest.approx(2 / 3)
    pd.reset()
    assert pd.saturation_rate == 0.0 and pd.n_decisions == 0


def test_policies_read_the_nominal_model_not_the_plant():
    env = make_env(MISMATCH)
    for name in ("computed_torque_pd", "sliding_mode"):
        policy = make_baseline(name, env)
        assert policy.nominal_model is env.unwrapped.nominal_model
        assert np.allclose(policy.nominal_model.params.mass, default_params().mass)


@pytest.mark.parametrize("env_id", ["OctArm/ConfigTracking-v0", "OctArm/SelfMotion-v0",
                                    "OctArm/Teleop-v0"])
def test_floor_policies_on_every_task(env_id):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    n_a = env.action_space.shape[0]
    zero = make_baseline("zero", env)
    assert np.all(zero.predict(obs)[0] == 0) and zero.predict(obs)[0].shape == (n_a,)
    r1 = make_baseline("random", env, seed=7)
    r2 = make_baseline("random", env, seed=7)
    a1 = np.stack([r1.predict(obs)[0] for _ in range(5)])
    a2 = np.stack([r2.predict(obs)[0] for _ in range(5)])
    assert np.array_equal(a1, a2) and np.all(np.abs(a1) <= 1.0)
    assert len(np.unique(a1)) > 1
    r1.reset(seed=7)
    assert np.array_equal(np.stack([r1.predict(obs)[0] for _ in range(5)]), a1)
    batch = r1.predict(np.stack([obs, obs, obs]))[0]
    assert batch.shape == (3, n_a)
    assert r1.saturation_rate == 0.0 and zero.saturation_rate == 0.0
    env.step(a1[0])
    env.close()


# ---------------------------------------------------------------------------- registry
def test_registry_names_and_tasks():
    assert {"computed_torque_pd", "sliding_mode", "zero", "random"} <= set(BASELINES)
    assert baseline_tasks("sliding_mode") == ("tracking", "spatial_tracking")
    assert baseline_tasks("computed_torque_pd") == ("tracking", "spatial_tracking")
    assert {"tracking", "self_motion", "teleop", "spatial_tracking"} <= set(baseline_tasks("zero"))
    assert set(baseline_tasks("random")) == set(baseline_tasks("zero"))


def test_make_baseline_errors():
    env = make_env()
    with pytest.raises(ValueError, match="valid baselines are .*sliding_mode"):
        make_baseline("slidng_mode", env)
    with pytest.raises(ValueError, match=r"unknown override.*'gamma'.*allowed keys.*'alpha'"):
        make_baseline("sliding_mode", env, gamma=1.0)
    with pytest.raises(ValueError, match="applies to the tasks"):
        make_baseline("sliding_mode", SimpleNamespace(unwrapped=SimpleNamespace(task="teleop")))
    with pytest.raises(ValueError, match="form must be one of"):
        make_baseline("sliding_mode", env, form="bogus")
    with pytest.raises(ValueError, match="alpha must be"):
        make_baseline("sliding_mode", env, alpha=[1.0, 2.0])
    with pytest.raises(ValueError, match="boundary_layer"):
        make_baseline("sliding_mode", env, boundary_layer="wide")
    with pytest.raises(ValueError, match="kp must be > 0"):
        make_baseline("computed_torque_pd", env, kp=[10, 100, 10, 100, 500, -1])
    assert isinstance(make_baseline("sliding_mode", env, boundary_layer=0.5), BaselinePolicy)


# ---------------------------------------------------------------------------- reproduce
TINY_STUDY = """
env_id: OctArm/ConfigTracking-v0
control_hz: 1000
seed: 0
final_window: 0.02
mismatch_plant_scale: {mass: 1.2, ke: 1.2, kb: 1.2}
scenarios:
  sim_mismatch: {trajectory: thesis_sim, mismatch: true, seconds: 0.05, quick_seconds: 0.03}
controllers:
  pd: {baseline: computed_torque_pd, overrides: {}}
  smc: {baseline: sliding_mode, overrides: {}}
"""


def test_reproduce_chapter3_command(tmp_path, monkeypatch, capsys):
    from octarm_gym.apps.commands import reproduce as cmd
    from octarm_gym.apps.reproduce import chapter3

    study = tmp_path / "study.yaml"
    study.write_text(TINY_STUDY)
    monkeypatch.setattr(chapter3, "run", functools.partial(chapter3.run, config=study))
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text(json.dumps({"chapter9": {"kept": True}}))
    parser = argparse.ArgumentParser()
    cmd.add_arguments(parser)
    args = parser.parse_args(["chapter3", "--out", str(out), "--quick", "--force"])
    assert cmd.run(args) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["chapter9"] == {"kept": True}        # merged, not overwritten
    ch3 = summary["chapter3"]
    run = ch3["runs"]["sim_mismatch"]["smc"]
    assert set(run["rms_error"]) == {"s1", "k1", "s2", "k2", "s3", "k3"}
    assert run["metrics"]["steps"] == 30 and run["plant_scale"] == {"mass": 1.2, "ke": 1.2,
                                                                     "kb": 1.2}
    assert "smc_vs_pd" in ch3["comparison"]["sim_mismatch"]
    for name in ch3["figures"]:
        assert (out / name).stat().st_size > 1000
    assert "fig3_3_smc_errors_sim_mismatch.png" in ch3["figures"]
    assert not list(out.glob(".*.tmp"))                   # atomic writes leave no temp files
    assert str(out) in capsys.readouterr().out
    with pytest.raises(ValueError, match="not available"):
        cmd._chapter_module("chapter_missing")
    with pytest.raises(SystemExit):
        parser.parse_args(["chapter7", "--out", str(out)])


def test_boundary_layer_variant_extends_sliding_mode():
    from octarm_gym.baselines.registry import baseline_config

    base, variant = baseline_config("sliding_mode"), baseline_config("sliding_mode_boundary_layer")
    assert base["boundary_layer"] is None and variant["boundary_layer"] == "auto"
    assert {k: v for k, v in variant.items() if k != "boundary_layer"} == {
        k: v for k, v in base.items() if k != "boundary_layer"}
    assert "sliding_mode_boundary_layer" in BASELINES
    assert baseline_tasks("sliding_mode_boundary_layer") == ("tracking", "spatial_tracking")
