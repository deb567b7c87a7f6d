"""Feedback for the plant errors of a pneumatic rig, shared by the model-based trackers.

The computed-torque PD (3.3)-(3.4) and the sliding mode (3.9) cancel the nominal elastic
forces ``B_hat(q) + E_hat(q)`` at the measured state and leave the error dynamics to their
own gains. On the OctArm those gains are tiny next to the arm's stiffness: the thesis's
length gains give ``M_hat kp`` = 13-17 N/m on ``s1, s2`` against ``ke`` = 500-800 N/m. A
rig whose stiffness or regulator gains differ from the nominal by a few percent then sees
a static force error (the regulator gain acts on the whole bias pressure: 5 % of
``3 A p_bias`` is 54 N on the base section) that the loop stiffness cannot hold, or, where
the plant is softer than the model, a net negative stiffness: the arm runs into its hard
limits within a second. Two terms, each off by default (the thesis laws bit for bit):

* **stiffness feedback** ``lambda``: each elastic force of (3.3) evaluated with its own
  coordinate at the desired value::

      f_i = lambda_i ( [B_hat + E_hat](q with q_i := q_d,i)_i - [B_hat + E_hat](q)_i )

  i.e. ``~ lambda_i K_ii e_i``, a proportional feedback with the arm's own stiffness as its
  scale (``K_ii`` = ``ke + kb k^2 / s0`` on a length, ``kb s^2 / s0`` on a curvature: the
  diagonal of the elastic Hessian, never negative, so the term cannot destabilize through the
  indefinite ``s``-``k`` coupling of the bending energy). With ``lambda = 1`` the loop keeps
  the stiffness the law cancelled.

* **force integral** ``Ki`` (generalized force per unit error per second)::

      w_{k+1} = clip(w_k + dt Ki e,  -f scale, f scale)

  which removes a constant force error (the regulator gains) at rest. ``f`` =
  ``integral_limit`` of the action bound (anti-windup); ``w`` restarts per episode.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["PlantErrorFeedback"]


class PlantErrorFeedback:
    """The two feedback terms above for one controller.

    Args:
        owner: the controller's name (for error messages).
        stiffness_feedback, integral_gain: per-DOF ``lambda`` (>= 0) and ``Ki`` (>= 0), as
            the owner's ``dof_gain`` parsed them, shape ``(n_dof,)``.
        integral_limit: the integral's bound, a fraction in (0, 1] of ``action_scale``.
        action_scale: the action bound per component (generalized forces).
        control_dt: the control period [s].
    """

    def __init__(self, owner: str, stiffness_feedback: np.ndarray, integral_gain: np.ndarray,
                 integral_limit: float, action_scale: np.ndarray, control_dt: float) -> None:
        limit = float(integral_limit)
        if not 0.0 < limit <= 1.0:
            raise ValueError(f"{owner}: integral_limit must be in (0, 1], got {integral_limit}")
        self.stiffness = np.asarray(stiffness_feedback, float)
        self.ki = np.asarray(integral_gain, float)
        self.bound = limit * np.asarray(action_scale, float)
        self.control_dt = float(control_dt)
        self.integral: np.ndarray | None = None   # w, (B, n_dof); None: all zero

    @property
    def active(self) -> bool:
        """Whether either term is on (off: the owner's law is unchanged, bit for bit)."""
        return bool(np.any(self.stiffness) or np.any(self.ki))

    def reset(self, rows: np.ndarray | None = None) -> None:
        """Restart the integral: all rows (None) or the rows marked True."""
        if rows is None or self.integral is None:
            self.integral = None
            return
        rows = np.asarray(rows, dtype=bool).reshape(-1)
        if rows.shape[0] == self.integral.shape[0]:
            self.integral[rows] = 0.0
        else:
            self.integral = None

    def forces(self, model: Any, q: np.ndarray, q_d: np.ndarray) -> np.ndarray:
        """The added generalized forces ``(B, n)`` for measured ``q`` and desired ``q_d``;
        advances the integral by one control period."""
        extra = np.zeros_like(q)
        if np.any(self.stiffness):
            extra += self.stiffness * self.elastic_error(model, q, q_d)
        if np.any(self.ki):
            w = self.integral
            if w is None or w.shape != q.shape:
                w = np.zeros_like(q)
            w = np.clip(w + self.control_dt * self.ki * (q_d - q), -self.bound, self.bound)
            self.integral = w
            extra += w
        return extra

    @staticmethod
    def elastic_error(model: Any, q: np.ndarray, q_d: np.ndarray) -> np.ndarray:
        """``[B+E](q with q_i := q_d,i)_i - [B+E](q)_i`` per DOF ``i``, ``(B, n)``."""
        n = q.shape[-1]
        idx = np.arange(n)
        shifted = np.repeat(q[None], n, axis=0)           # (n, B, n): row i has q_i := q_d,i
        shifted[idx, :, idx] = q_d.T
        at_desired = model.elastic_forces(shifted)[idx, :, idx].T
        return at_desired - model.elastic_forces(q)
