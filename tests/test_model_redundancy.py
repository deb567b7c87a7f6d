"""Right pseudo-inverse, its rate and the manipulability (5.37): the model's one implementation,
against numpy's SVD pseudo-inverse, determinants and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_planar_q

from octarm_gym.model.planar_kinematics import planar_jacobian, planar_jacobian_dot
from octarm_gym.model.redundancy import (
    manipulability,
    manipulability_gradient,
    pseudo_inverse_dot,
    right_pseudo_inverse,
)
from octarm_gym.model.spatial_kinematics import spatial_jacobian


@pytest.mark.parametrize("m", [2, 3])
def test_right_pseudo_inverse_is_moore_penrose_batched(m):
    J = np.random.default_rng(0).normal(size=(7, m, 6))
    Jp, A_inv = right_pseudo_inverse(J)
    assert Jp.shape == (7, 6, m) and A_inv.shape == (7, m, m)
    np.testing.assert_allclose(Jp, np.linalg.pinv(J), atol=1e-12)
    np.testing.assert_allclose(J @ Jp, np.broadcast_to(np.eye(m), (7, m, m)), atol=1e-12)
    np.testing.assert_allclose(A_inv, np.linalg.inv(J @ np.swapaxes(J, -1, -2)), atol=1e-10)
    np.testing.assert_allclose(right_pseudo_inverse(J[3])[0], Jp[3], rtol=0, atol=0)


def test_pseudo_inverse_rate_matches_finite_differences(params):
    rng = np.random.default_rng(1)
    q, qd = random_planar_q(rng, params), rng.normal(size=6)
    J, Jd = planar_jacobian(q), planar_jacobian_dot(q, qd)
    h = 1e-6
    fd = (right_pseudo_inverse(planar_jacobian(q + h * qd))[0]
          - right_pseudo_inverse(planar_jacobian(q - h * qd))[0]) / (2 * h)
    np.testing.assert_allclose(pseudo_inverse_dot(J, Jd, right_pseudo_inverse(J)[1]), fd,
                               atol=1e-7)


def test_manipulability_is_sqrt_det_and_rows_do_not_depend_on_the_batch(params):
    rng = np.random.default_rng(2)
    q = random_planar_q(rng, params, size=9)
    J = planar_jacobian(q)
    beta = manipulability(J)
    np.testing.assert_allclose(beta, np.sqrt(np.linalg.det(J @ np.swapaxes(J, -1, -2))),
                               rtol=1e-12)
    for b in range(9):  # bit-identical rows, whatever the batch (the vector envs rely on it)
        assert manipulability(J[b]) == beta[b] and manipulability(J[b:b + 2])[0] == beta[b]
    Js = spatial_jacobian(np.tile([0.4, 3.0, 0.5, 0.35, 2.0, -0.4], (2, 1)))
    np.testing.assert_allclose(manipulability(Js),
                               np.sqrt(np.linalg.det(Js @ np.swapaxes(Js, -1, -2))), rtol=1e-12)
    assert manipulability(np.zeros((2, 6))) == 0.0


def test_manipulability_gradient_matches_finite_differences(params):
    rng = np.random.default_rng(3)
    q = random_planar_q(rng, params)
    eye = np.eye(6)
    dJ = planar_jacobian_dot(np.repeat(q[None], 6, 0), eye)  # dJ/dq_i = Jdot along e_i
    beta, grad = manipulability_gradient(planar_jacobian(q), dJ)
    h = 1e-6
    fd = np.array([(manipulability(planar_jacobian(q + h * e))
                    - manipulability(planar_jacobian(q - h * e))) / (2 * h) for e in eye])
    assert beta == manipulability(planar_jacobian(q))
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-9)


def test_lost_rank_raises_a_clear_error():
    J = np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0]])
    for f in (right_pseudo_inverse, lambda x: manipulability_gradient(x, np.zeros((3, 2, 3)))):
        with pytest.raises(ValueError, match=r"lost rank .*J\^\+ = J\^T \(J J\^T\)\^-1 is undefined"):
            f(J)
    with pytest.raises(ValueError, match="lost rank"):
        right_pseudo_inverse(np.zeros((3, 6)))
