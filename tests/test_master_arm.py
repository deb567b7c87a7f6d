"""The 2-link master arm (thesis (5.1)) and its feedback-linearizing controller (5.7)-(5.11)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from octarm_gym.config import load_yaml
from octarm_gym.model.master_arm import (
    MasterArm,
    MasterArmParams,
    master_feedback_linearizing_torque,
)

GRAVITY = np.array([1.5, -9.81])  # a tilted plane, to exercise G(q)


@pytest.fixture(scope="module")
def master() -> MasterArm:
    return MasterArm()


@pytest.fixture(scope="module")
def heavy_arm() -> MasterArm:
    p = MasterArm().params.replace(gravity=GRAVITY, m2=1.7, lc2=0.25, I2=0.05)
    return MasterArm(p)


def random_states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    return rng.uniform(-np.pi, np.pi, (n, 2)), rng.normal(0.0, 2.0, (n, 2))


def rk4(f: Callable, y: np.ndarray, t: float, dt: float) -> np.ndarray:
    k1 = f(t, y)
    k2 = f(t + dt / 2, y + dt / 2 * k1)
    k3 = f(t + dt / 2, y + dt / 2 * k2)
    k4 = f(t + dt, y + dt * k3)
    return y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


# ------------------------------------------------------------------ parameters
def test_default_params_from_yaml() -> None:
    p = MasterArm().params
    assert (p.l1, p.l2) == (0.6, 0.6)  # thesis 5.1
    assert p.lc1 == p.l1 / 2 and p.lc2 == p.l2 / 2
    assert p.I1 == pytest.approx(p.m1 * p.l1**2 / 12) and p.I2 == pytest.approx(p.m2 * p.l2**2 / 12)
    np.testing.assert_array_equal(p.gravity, 0.0)
    again = MasterArmParams.from_dict(load_yaml("model/master_arm.yaml"))
    assert [again.l1, again.m1, again.I2] == [p.l1, p.m1, p.I2]
    with pytest.raises(ValueError):
        p.gravity[0] = 1.0  # read-only


@pytest.mark.parametrize("field", ["l1", "l2", "m1", "m2", "lc1", "lc2"])
@pytest.mark.parametrize("value", [0.0, -0.5])
def test_non_positive_length_or_mass_raises(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=f"'{field}' must be > 0"):
        MasterArm().params.replace(**{field: value})


def test_bad_params_raise() -> None:
    p = MasterArm().params
    with pytest.raises(ValueError, match="'I1' must be >= 0"):
        p.replace(I1=-1.0)
    with pytest.raises(ValueError, match="'damping'"):
        p.replace(damping=[0.1, -0.1])
    with pytest.raises(ValueError, match="'gravity' must be 2 finite numbers"):
        p.replace(gravity=[0.0, 0.0, -9.81])
    with pytest.raises(ValueError, match="'l2' must be finite"):
        p.replace(l2=float("nan"))
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['l3'\]"):
        MasterArmParams.from_dict({**load_yaml("model/master_arm.yaml"), "l3": 1.0})
    with pytest.raises(ValueError, match=r"missing key\(s\) \['I2'\]"):
        data = load_yaml("model/master_arm.yaml")
        del data["I2"]
        MasterArmParams.from_dict(data)
    np.testing.assert_array_equal(p.replace(damping=0.3).damping, [0.3, 0.3])


# ------------------------------------------------------------------ kinematics
def test_forward_kinematics_conventions(master: MasterArm) -> None:
    np.testing.assert_allclose(master.forward_kinematics([0.0, 0.0]), [0.0, 1.2], atol=1e-15)
    np.testing.assert_allclose(master.forward_kinematics([np.pi / 2, 0.0]), [1.2, 0.0], atol=1e-15)
    np.testing.assert_allclose(master.forward_kinematics([0.0, np.pi / 2]), [0.6, 0.6], atol=1e-15)
    np.testing.assert_allclose(master.elbow([np.pi / 2, 1.0]), [0.6, 0.0], atol=1e-15)


def test_jacobian_and_jdot_vs_finite_differences(heavy_arm: MasterArm) -> None:
    rng = np.random.default_rng(0)
    q, qd = random_states(rng, 50)
    h = 1e-6
    fk = heavy_arm.forward_kinematics
    fd = np.stack([(fk(q + h * e) - fk(q - h * e)) / (2 * h) for e in np.eye(2)], -1)
    np.testing.assert_allclose(heavy_arm.jacobian(q), fd, atol=1e-9)
    fd_dot = (heavy_arm.jacobian(q + h * qd) - heavy_arm.jacobian(q - h * qd)) / (2 * h)
    np.testing.assert_allclose(heavy_arm.jacobian_dot(q, qd), fd_dot, atol=1e-8)


def test_batch_matches_single(heavy_arm: MasterArm) -> None:
    rng = np.random.default_rng(1)
    q, qd = random_states(rng, 4)
    tau = rng.normal(size=(4, 2))
    for f in (heavy_arm.forward_kinematics, heavy_arm.jacobian, heavy_arm.mass_matrix,
              heavy_arm.gravity):
        np.testing.assert_allclose(f(q), np.stack([f(x) for x in q]), atol=1e-15)
    for f in (heavy_arm.jacobian_dot, heavy_arm.coriolis_matrix, heavy_arm.nonlinear_forces,
              heavy_arm.energy):
        single = [f(a, b) for a, b in zip(q, qd, strict=True)]
        np.testing.assert_allclose(f(q, qd), np.stack(single), atol=1e-14)
    qdd = heavy_arm.forward_dynamics(*(a.reshape(2, 2, 2) for a in (q, qd, tau)))
    np.testing.assert_allclose(qdd.reshape(4, 2), heavy_arm.forward_dynamics(q, qd, tau),
                               atol=1e-13)
    assert heavy_arm.mass_matrix(q[0]).shape == (2, 2)
    assert heavy_arm.energy(q[0], qd[0]).shape == ()


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_inverse_kinematics_round_trip(master: MasterArm, elbow: str) -> None:
    rng = np.random.default_rng(2)
    r = rng.uniform(0.05, 1.19, 200)
    a = rng.uniform(-np.pi, np.pi, 200)
    x = np.stack([r * np.sin(a), r * np.cos(a)], -1)
    q = master.inverse_kinematics(x, elbow)
    np.testing.assert_allclose(master.forward_kinematics(q), x, atol=1e-12)
    assert np.all(q[:, 1] >= 0) if elbow == "up" else np.all(q[:, 1] <= 0)
    # elbow "up": on the counter-clockwise side of the base-tip line (X right, Z up)
    e = master.elbow(q)
    cross = x[:, 0] * e[:, 1] - x[:, 1] * e[:, 0]
    assert np.all(cross > 0) if elbow == "up" else np.all(cross < 0)
    # and back from joint space
    q0 = np.stack([rng.uniform(-3, 3, 50), rng.uniform(0.1, 3.0, 50)], -1)
    if elbow == "down":
        q0[:, 1] *= -1
    np.testing.assert_allclose(master.inverse_kinematics(master.forward_kinematics(q0), elbow), q0,
                               atol=1e-9)


def test_inverse_kinematics_elbow_up_is_above_for_targets_at_plus_x(master: MasterArm) -> None:
    q = master.inverse_kinematics(np.array([0.9, 0.0]), "up")
    assert master.elbow(q)[1] > 0
    assert master.elbow(master.inverse_kinematics(np.array([0.9, 0.0]), "down"))[1] < 0


def test_inverse_kinematics_unreachable_raises(master: MasterArm) -> None:
    with pytest.raises(ValueError, match=r"out of reach.*1\.3.*0 \.\. 1\.2"):
        master.inverse_kinematics(np.array([[0.0, 1.0], [1.3, 0.0]]))
    with pytest.raises(ValueError, match="elbow must be 'up' or 'down'"):
        master.inverse_kinematics(np.array([0.5, 0.5]), elbow="left")
    np.testing.assert_allclose(master.forward_kinematics(master.inverse_kinematics([0.0, 1.2])),
                               [0.0, 1.2], atol=1e-7)  # boundary of the workspace is reachable


# ------------------------------------------------------------------ dynamics
def com_positions(p: MasterArmParams, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a1, a12 = q[..., 0], q[..., 0] + q[..., 1]
    e1 = np.stack([np.sin(a1), np.cos(a1)], -1)
    e12 = np.stack([np.sin(a12), np.cos(a12)], -1)
    return p.lc1 * e1, p.l1 * e1 + p.lc2 * e12


def test_mass_matrix_is_the_kinetic_energy_and_spd(heavy_arm: MasterArm) -> None:
    rng = np.random.default_rng(3)
    q, qd = random_states(rng, 100)
    p, h = heavy_arm.params, 1e-6
    M = heavy_arm.mass_matrix(q)
    np.testing.assert_array_equal(M, np.swapaxes(M, -1, -2))
    assert np.all(np.linalg.eigvalsh(M) > 0)
    c1p, c2p = com_positions(p, q + h * qd)
    c1m, c2m = com_positions(p, q - h * qd)
    v1, v2 = (c1p - c1m) / (2 * h), (c2p - c2m) / (2 * h)
    T = 0.5 * (p.m1 * (v1**2).sum(-1) + p.m2 * (v2**2).sum(-1)
               + p.I1 * qd[:, 0] ** 2 + p.I2 * (qd[:, 0] + qd[:, 1]) ** 2)
    np.testing.assert_allclose(0.5 * np.einsum("bi,bij,bj->b", qd, M, qd), T, rtol=1e-8)


def test_mdot_minus_2c_is_skew_and_c_is_lagranges(heavy_arm: MasterArm) -> None:
    rng = np.random.default_rng(4)
    q, qd = random_states(rng, 100)
    h = 1e-6
    Mdot = (heavy_arm.mass_matrix(q + h * qd) - heavy_arm.mass_matrix(q - h * qd)) / (2 * h)
    S = Mdot - 2 * heavy_arm.coriolis_matrix(q, qd)
    np.testing.assert_allclose(np.einsum("bi,bij,bj->b", qd, S, qd), 0.0, atol=1e-8)
    np.testing.assert_allclose(S + np.swapaxes(S, -1, -2), 0.0, atol=1e-8)

    # C qd = Mdot qd - 1/2 d/dq (qd^T M qd) (Euler-Lagrange), G = dV/dq
    def kin(qq: np.ndarray) -> np.ndarray:
        return 0.5 * np.einsum("bi,bij,bj->b", qd, heavy_arm.mass_matrix(qq), qd)

    dT = np.stack([(kin(q + h * e) - kin(q - h * e)) / (2 * h) for e in np.eye(2)], -1)
    Cqd = np.einsum("bij,bj->bi", heavy_arm.coriolis_matrix(q, qd), qd)
    np.testing.assert_allclose(Cqd, np.einsum("bij,bj->bi", Mdot, qd) - dT, atol=1e-7)
    dV = np.stack([(heavy_arm.potential(q + h * e) - heavy_arm.potential(q - h * e)) / (2 * h)
                   for e in np.eye(2)], -1)
    np.testing.assert_allclose(heavy_arm.gravity(q), dV, atol=1e-7)
    assert np.abs(heavy_arm.gravity(q)).max() > 1.0  # the test exercises gravity


def test_forward_dynamics_satisfies_5_1(heavy_arm: MasterArm) -> None:
    rng = np.random.default_rng(5)
    q, qd = random_states(rng, 20)
    tau, F = rng.normal(size=(20, 2)), rng.normal(size=(20, 2))
    arm = MasterArm(heavy_arm.params.replace(damping=[0.2, 0.4]))
    qdd = arm.forward_dynamics(q, qd, tau, F)
    lhs = np.einsum("bij,bj->bi", arm.mass_matrix(q), qdd) + arm.nonlinear_forces(q, qd)
    rhs = tau + np.einsum("bji,bj->bi", arm.jacobian(q), F)
    np.testing.assert_allclose(lhs, rhs, atol=1e-12)
    N = arm.nonlinear_forces(q, qd)
    np.testing.assert_allclose(
        N, np.einsum("bij,bj->bi", arm.coriolis_matrix(q, qd), qd) + arm.gravity(q)
        + [0.2, 0.4] * qd, atol=1e-14)


@pytest.mark.parametrize("gravity", [np.zeros(2), GRAVITY])
def test_energy_conserved_unforced_undamped(heavy_arm: MasterArm, gravity: np.ndarray) -> None:
    arm = MasterArm(heavy_arm.params.replace(gravity=gravity))
    rng = np.random.default_rng(6)
    q, qd = random_states(rng, 6)
    y = np.concatenate([q, qd], -1)

    def f(t: float, y: np.ndarray) -> np.ndarray:
        qdd = arm.forward_dynamics(y[:, :2], y[:, 2:], np.zeros_like(y[:, 2:]))
        return np.concatenate([y[:, 2:], qdd], -1)

    E0 = arm.energy(y[:, :2], y[:, 2:])
    dt = 1e-3
    for i in range(1000):
        y = rk4(f, y, i * dt, dt)
    E1 = arm.energy(y[:, :2], y[:, 2:])
    scale = np.abs(E0) + 0.5 * np.einsum("bi,bij,bj->b", qd, arm.mass_matrix(q), qd)
    assert np.max(np.abs(E1 - E0) / scale) < 1e-6
    assert np.max(np.abs(y[:, :2] - q)) > 0.1  # it actually moved


def test_damping_dissipates(heavy_arm: MasterArm) -> None:
    arm = MasterArm(heavy_arm.params.replace(damping=[0.5, 0.5]))
    rng = np.random.default_rng(7)
    q, qd = random_states(rng, 5)
    h = 1e-6
    qdd = arm.forward_dynamics(q, qd, 0 * q)
    Edot = (arm.energy(q + h * qd, qd + h * qdd) - arm.energy(q - h * qd, qd - h * qdd)) / (2 * h)
    np.testing.assert_allclose(Edot, -0.5 * (qd**2).sum(-1), rtol=1e-6)


# ------------------------------------------------------------------ controller (5.8)-(5.11)
def desired(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    w, c, r = 1.3, np.array([0.55, 0.6]), 0.15
    s, co = np.sin(w * t), np.cos(w * t)
    return (c + r * np.array([s, co]), r * w * np.array([co, -s]), -r * w**2 * np.array([s, co]))


def decaying_solution(k1: float, k2: float, e0: np.ndarray, ed0: np.ndarray,
                      t: np.ndarray) -> np.ndarray:
    """Solution of edd + k1 ed + k2 e = 0 (5.11) from (e0, ed0), at times t (T, 1) -> (T, 2)."""
    lam = np.roots([1.0, k1, k2]).astype(complex)
    if abs(lam[0] - lam[1]) < 1e-9:
        lr = lam[0].real
        return np.exp(lr * t) * (e0 + (ed0 - lr * e0) * t)
    A = np.linalg.solve(np.array([[1, 1], lam]), np.array([e0, ed0]).astype(complex))
    return (A[0] * np.exp(lam[0] * t) + A[1] * np.exp(lam[1] * t)).real


def test_feedback_linearization_gives_5_11(heavy_arm: MasterArm) -> None:
    """Closed loop from offsets: e1(t) is the solution of (5.11), for two gain pairs at once."""
    arm = MasterArm(heavy_arm.params.replace(damping=[0.1, 0.2]))
    k1 = np.array([3.0, 3.0, 8.0, 8.0])  # thesis (5.35) k1 = 3, k2 = 10; critically damped
    k2 = np.array([10.0, 10.0, 16.0, 16.0])
    F1 = np.array([0.8, -0.5])  # measured interaction force, cancelled by (5.8)
    xd0, _, _ = desired(0.0)
    offsets = np.array([[0.08, -0.06], [-0.05, 0.1], [0.08, -0.06], [0.0, -0.12]])
    q0 = arm.inverse_kinematics(xd0 + offsets, "up")
    y = np.concatenate([q0, np.tile([0.3, -0.2], (4, 1))], -1)

    def f(t: float, y: np.ndarray) -> np.ndarray:
        q, qd = y[:, :2], y[:, 2:]
        x_d, xd_d, xdd_d = desired(t)
        tau = master_feedback_linearizing_torque(arm, q, qd, x_d, xd_d, xdd_d, k1, k2, F1)
        return np.concatenate([qd, arm.forward_dynamics(q, qd, tau, F1)], -1)

    def error(t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x_d, xd_d, _ = desired(t)
        q, qd = y[:, :2], y[:, 2:]
        return x_d - arm.forward_kinematics(q), xd_d - np.einsum("bij,bj->bi", arm.jacobian(q), qd)

    e0, ed0 = error(0.0, y)
    dt, steps = 5e-3, 600
    errs = []
    for i in range(steps):
        y = rk4(f, y, i * dt, dt)
        errs.append(error((i + 1) * dt, y)[0])
    errs = np.array(errs)  # (T, 4, 2)
    t = dt * np.arange(1, steps + 1)[:, None]
    for b in range(4):
        ref = decaying_solution(k1[b], k2[b], e0[b], ed0[b], t)
        np.testing.assert_allclose(errs[:, b], ref, atol=1e-7)
        assert np.linalg.norm(errs[-1, b]) < 0.02 * np.linalg.norm(e0[b])


def test_controller_batched_and_cancels_dynamics(heavy_arm: MasterArm) -> None:
    rng = np.random.default_rng(8)
    q = np.stack([rng.uniform(-2, 2, 10), rng.uniform(0.3, 2.8, 10)], -1)
    qd = rng.normal(size=(10, 2))
    x_d, xd_d, xdd_d = (rng.normal(0, 0.3, (10, 2)) for _ in range(3))
    F1 = rng.normal(size=(10, 2))
    tau = master_feedback_linearizing_torque(heavy_arm, q, qd, x_d, xd_d, xdd_d, 3.0, 10.0, F1)
    single = [master_feedback_linearizing_torque(heavy_arm, *a, 3.0, 10.0, f)
              for *a, f in zip(q, qd, x_d, xd_d, xdd_d, F1, strict=True)]
    np.testing.assert_allclose(tau, np.stack(single), atol=1e-12)
    # task-space acceleration of the closed loop is xdd_d + k1 ed + k2 e (from (5.10))
    qdd = heavy_arm.forward_dynamics(q, qd, tau, F1)
    J = heavy_arm.jacobian(q)
    Jd = heavy_arm.jacobian_dot(q, qd)
    xdd = np.einsum("bij,bj->bi", J, qdd) + np.einsum("bij,bj->bi", Jd, qd)
    e = x_d - heavy_arm.forward_kinematics(q)
    ed = xd_d - np.einsum("bij,bj->bi", J, qd)
    np.testing.assert_allclose(xdd, xdd_d + 3.0 * ed + 10.0 * e, atol=1e-10)


def test_controller_bad_inputs(master: MasterArm) -> None:
    z = np.zeros(2)
    with pytest.raises(ValueError, match="singular master Jacobian"):
        master_feedback_linearizing_torque(master, np.array([0.3, 0.0]), z, z, z, z, 3.0, 10.0)
    with pytest.raises(ValueError, match=r"q1 must have shape \(\.\.\., 2\), got shape \(3,\)"):
        master_feedback_linearizing_torque(master, np.zeros(3), z, z, z, z, 3.0, 10.0)


def test_bad_state_shapes_raise(master: MasterArm) -> None:
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 2\), got shape \(4, 3\)"):
        master.mass_matrix(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="qd must have shape"):
        master.coriolis_matrix(np.zeros(2), np.zeros(1))
    with pytest.raises(ValueError, match="tau must have shape"):
        master.forward_dynamics(np.zeros(2), np.zeros(2), 0.0)
