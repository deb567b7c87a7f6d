"""Task-Jacobian algebra of a redundant arm: right pseudo-inverse, its rate, manipulability.

For a full-row-rank task Jacobian ``J (..., m, n)``, ``m < n`` (the planar tip: ``m = 2``;
the spatial tip: ``m = 3``), with ``A = J J^T``:

* right pseudo-inverse ``J^+ = J^T A^-1`` (thesis Appendix A (1), used by (4.6) and (5.14));
* its time derivative ``d/dt J^+ = Jdot^T A^-1 - J^T A^-1 (Jdot J^T + J Jdot^T) A^-1``
  (needed by the null-space term (5.22));
* manipulability ``beta = sqrt(det(J J^T))`` (5.37) and its gradient by Jacobi's formula,
  ``dbeta/dq_i = beta tr(J^+ dJ/dq_i)``.

For ``m = 2`` the Gram matrix ``A``, its determinant and inverse are closed forms evaluated
row by row (no BLAS), so a batch gives bit-identical rows for any batch size (the vector
envs rely on that). All functions take a leading batch shape ``...``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["gram_inverse", "right_pseudo_inverse", "pseudo_inverse_dot", "manipulability",
           "manipulability_gradient"]

_RANK_TOL = 1e-300  # |det(J J^T)| at or below this: J has lost rank


def _gram2(J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Entries ``a = |j0|^2``, ``b = j0 . j1``, ``c = |j1|^2`` of ``J J^T`` and its
    determinant ``a c - b^2``, for ``J (..., 2, n)`` with rows ``j0, j1``."""
    j0, j1 = J[..., 0, :], J[..., 1, :]
    b = (j0 * j1).sum(axis=-1)
    a = (j0 * j0).sum(axis=-1)
    c = (j1 * j1).sum(axis=-1)
    return a, b, c, a * c - b * b


def _lost_rank(det: np.ndarray) -> ValueError:
    return ValueError(f"the Jacobian lost rank (det(J J^T) = {np.min(np.abs(det)):.3g}; a "
                      "singular configuration, e.g. a straight arm): J^+ = J^T (J J^T)^-1 is "
                      "undefined")


def gram_inverse(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(A^-1, det A)`` of ``A = J J^T`` for ``J (..., m, n)``: ``(..., m, m)``, ``(...)``.

    Raises ValueError where ``J`` has lost rank (``|det A| <= 1e-300`` or ``A`` singular)."""
    J = np.asarray(J, dtype=float)
    if J.shape[-2] == 2:
        a, b, c, det = _gram2(J)
        if np.any(~(np.abs(det) > _RANK_TOL)):
            raise _lost_rank(det)
        inv = np.empty(J.shape[:-2] + (2, 2))
        inv[..., 0, 0] = c / det
        inv[..., 1, 1] = a / det
        inv[..., 0, 1] = inv[..., 1, 0] = -b / det
        return inv, det
    A = J @ np.swapaxes(J, -1, -2)
    det = np.linalg.det(A)
    if np.any(~(np.abs(det) > _RANK_TOL)):
        raise _lost_rank(det)
    try:
        return np.linalg.inv(A), det
    except np.linalg.LinAlgError:
        raise _lost_rank(det) from None


def right_pseudo_inverse(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(J^+, A^-1)``: ``J^+ = J^T (J J^T)^-1`` (Appendix A (1)), ``(..., n, m)``, and
    ``A^-1 = (J J^T)^-1``, ``(..., m, m)``, of a full-row-rank ``J (..., m, n)``.

    Raises ValueError at a configuration where ``J`` lost rank."""
    J = np.asarray(J, dtype=float)
    A_inv, _ = gram_inverse(J)
    return np.swapaxes(J, -1, -2) @ A_inv, A_inv


def pseudo_inverse_dot(J: np.ndarray, Jd: np.ndarray, A_inv: np.ndarray) -> np.ndarray:
    """Analytic ``d/dt J^+`` of ``J^+ = J^T A^-1``, ``A = J J^T``, given ``Jdot`` and
    ``A^-1`` (from :func:`right_pseudo_inverse`):
    ``Jdot^T A^-1 - J^T A^-1 (Jdot J^T + J Jdot^T) A^-1``, shape ``(..., n, m)``."""
    Jt, Jdt = np.swapaxes(J, -1, -2), np.swapaxes(Jd, -1, -2)
    Ad = Jd @ Jt + J @ Jdt
    return Jdt @ A_inv - Jt @ A_inv @ Ad @ A_inv


def manipulability(J: np.ndarray) -> np.ndarray:
    """``beta = sqrt(det(J J^T))`` (thesis (5.37)) of ``J (..., m, n)``, shape ``(...)``;
    0 where ``J`` lost rank (round-off below zero is clamped)."""
    J = np.asarray(J, dtype=float)
    if J.shape[-2] == 2:
        det = _gram2(J)[3]
    else:
        det = np.linalg.det(J @ np.swapaxes(J, -1, -2))
    return np.sqrt(np.maximum(det, 0.0))


def manipulability_gradient(J: np.ndarray, dJ: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(beta, dbeta/dq)``: the manipulability (5.37), ``(...)``, and its gradient ``(..., n)``
    by Jacobi's formula ``dbeta/dq_i = beta tr(J^+ dJ/dq_i)``.

    ``J (..., m, n)``; ``dJ (..., n, m, n)`` with ``dJ[..., i, :, :] = dJ/dq_i`` (e.g. the
    Jacobian rate along the unit velocity ``e_i``). Raises ValueError where ``J`` lost rank."""
    J = np.asarray(J, dtype=float)
    A_inv, det = gram_inverse(J)
    beta = np.sqrt(np.maximum(det, 0.0))
    J_pinv = np.swapaxes(J, -1, -2) @ A_inv  # (..., n, m)
    grad = beta[..., None] * np.einsum("...am,...ima->...i", J_pinv, dJ)
    return beta, grad
