"""The configuration-space sliding-mode controller of thesis Chapter 3, (3.5)-(3.23).

Errors and sliding surface::

    e     = q_d - q                                   thesis (3.5)
    edot  = qd_d - qd                                 thesis (3.6)
    r     = alpha e + edot                            thesis (3.7)
    qd_r  = alpha e + qd_d                            thesis (3.8)
    qdd_r = alpha edot + qdd_d                        (time derivative of (3.8))

Control, thesis (3.9)::

    tau = M_hat qdd_r + N_hat(q, qd) v + G_hat + B_hat + E_hat + D_hat v + K sgn(r)

with ``v = qd_r`` for ``form="proof"`` (the default, docs/MODEL.md section 5) or ``v = qd`` for
``form="printed"``. The printed (3.9) has ``N_hat qd``, but the proof's step (3.20) -> (3.21)
needs ``N_hat qd_r`` (the Slotine-Li form): with it and the exact model the closed loop is
``M rdot = -N r - K sgn(r)`` (3.14), and ``V = 1/2 r^T M r`` gives
``Vdot = -sum_i k_i |r_i|`` through the skew symmetry (3.4). The two forms differ by
``N_hat r`` (``form="printed"`` = ``form="proof"`` - ``N_hat r``). The model's optional
viscous damping ``D`` (zero in the thesis and by default) is treated like ``N``.

Switching gain, thesis (3.22): ``k_i >= |[M~ qdd_r + N~ qd_r + G~ + B~ + E~]_i| + eta_i``
with ``X~ = X - X_hat``. The true model error is unknown to a controller, so it is bounded
by an assumed relative parameter uncertainty ``delta`` of the nominal terms::

    K_i = delta * |[M_hat qdd_r + N_hat qd_r + G_hat + B_hat + E_hat + D_hat qd_r]_i| + eta_i

evaluated at every step. This is exact when every plant term is the nominal one scaled by at
most ``1 + delta`` (e.g. masses and stiffnesses all scaled by 1.2 and ``delta >= 0.2``).

Boundary layer (off by default, as in the thesis): ``sgn(r_i)`` becomes ``sat(r_i/phi_i)``.
``boundary_layer`` is None (off), a width ``phi`` (a number, or one per DOF in the units of
``r``: m/s, 1/(m s)), or ``"auto"``: ``phi = c * control_dt * |M_hat^-1| K`` (``c`` =
``boundary_layer_factor``), the distance ``r`` moves in one control period under the
switching term alone. A sampled ``sgn`` controller cannot hold ``r`` closer to zero than that
band (its "quasi-sliding" band); inside a layer of that width the switching term acts as the
linear feedback ``K r / phi``, whose discrete-time rate ``1/(c control_dt)`` is stable for
``c > 1/2``.

Gains of thesis Section 3.4: ``alpha = diag(1.3, 2.9, 0.5, 1.1, 0.8, 0.6)`` [1/s],
``eta = diag(1, 2.5, 0.15, 1.1, 0.7, 3)`` (N for lengths, N*m^2 for curvatures),
``configs/baselines/sliding_mode.yaml``.

Sampled-data behaviour on this package's model (``tests/test_baselines_configspace.py``,
``octarm reproduce chapter3``): the proof is continuous-time. The curvature DOFs of the
default arm are light (the smallest eigenvalue of ``M`` on (3.24) is ~1.1e-4), so one
control period of ``K sgn(r)`` with ``K ~ eta ~ 3`` moves ``r`` by ``~K dt / 1.1e-4``, about
30 1/(m s) at 1 kHz: the pure ``sgn`` law chatters across the whole force range (curvature
rates of ~15 1/(m s) RMS), the velocity-quadratic terms and the force limits rectify the
chattering into a drift, and the arm leaves its limits (the exact-model run of (3.24)
terminates at ~1.3 s with ``s3 < s_min``). The error shrinks
with the control period (at 10 kHz it converges, and beats the PD under the +20 % plant
on every DOF); at the thesis's 1 kHz the ``"auto"`` boundary layer makes it converge with
the exact model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from octarm_gym.baselines.base import TrackingPolicy
from octarm_gym.envs.interfaces import TaskEnv

FORMS = ("proof", "printed")
__all__ = ["FORMS", "SlidingModeTerms", "SlidingModeController"]


@dataclass(frozen=True)
class SlidingModeTerms:
    """The intermediate quantities of one evaluation, each ``(B, n)``.

    ``e, edot, r, qd_r, qdd_r`` of (3.5)-(3.8); ``feedforward`` the model part of (3.9) in the
    chosen form; ``gain`` the switching gain ``K`` (diagonal); ``switch`` ``sgn(r)`` or
    ``sat(r/phi)``; ``phi`` the boundary-layer width (None when off);
    ``tau = feedforward + gain * switch``.
    """

    e: np.ndarray
    edot: np.ndarray
    r: np.ndarray
    qd_r: np.ndarray
    qdd_r: np.ndarray
    feedforward: np.ndarray
    gain: np.ndarray
    switch: np.ndarray
    phi: np.ndarray | None
    tau: np.ndarray


class SlidingModeController(TrackingPolicy):
    """The sliding-mode controller (3.9) on the nominal model (``sliding_mode``).

    Args:
        env: an ``OctArm/ConfigTracking-v0`` or ``OctArm/SpatialTracking-v0`` env (only its
            policy attributes are read; gains in the planar order apply per section on the
            spatial arm, see :meth:`TrackingPolicy.dof_gain`).
        alpha: sliding-surface slopes ``diag(alpha)`` [1/s] of (3.7), > 0.
        eta: reaching margins ``eta_i`` of (3.22), > 0.
        delta: assumed relative parameter uncertainty bounding the model error in (3.22), >= 0.
        form: ``"proof"`` (``N_hat qd_r``, default) or ``"printed"`` (``N_hat qd``).
        boundary_layer: None (pure ``sgn``), a width (number or per DOF), or ``"auto"``.
        boundary_layer_factor: ``c`` of the ``"auto"`` width, > 0.
        actuator_aware, lead_bound: compensate the nominal pressure lag
            (:class:`~octarm_gym.baselines.base.BaselinePolicy`).
        stiffness_feedback, integral_gain, integral_limit: the plant-error feedback
            (:class:`~octarm_gym.baselines.base.TrackingPolicy`), off by default; added to
            ``tau`` of (3.9).
    """

    name = "sliding_mode"

    def __init__(self, env: TaskEnv, alpha: Any, eta: Any, delta: float = 0.25,
                 form: str = "proof", boundary_layer: Any = None,
                 boundary_layer_factor: float = 1.0, actuator_aware: bool = False,
                 lead_bound: float = 2.0, stiffness_feedback: Any = 0.0,
                 integral_gain: Any = 0.0, integral_limit: float = 0.3) -> None:
        super().__init__(env, actuator_aware=actuator_aware, lead_bound=lead_bound,
                         stiffness_feedback=stiffness_feedback, integral_gain=integral_gain,
                         integral_limit=integral_limit)
        n = self.n_dof
        self.alpha = self.dof_gain("alpha", alpha)
        self.eta = self.dof_gain("eta", eta)
        if not (np.isfinite(delta) and delta >= 0):
            raise ValueError(f"{self.name}: delta must be a number >= 0, got {delta!r}")
        self.delta = float(delta)
        if form not in FORMS:
            raise ValueError(f"{self.name}: form must be one of {list(FORMS)}, got {form!r}")
        self.form = form
        if not (np.isfinite(boundary_layer_factor) and boundary_layer_factor > 0):
            raise ValueError(f"{self.name}: boundary_layer_factor must be > 0, "
                             f"got {boundary_layer_factor!r}")
        self.boundary_layer_factor = float(boundary_layer_factor)
        self._phi: np.ndarray | None = None
        if boundary_layer is None or boundary_layer is False:
            self.boundary_layer: Any = None
        elif isinstance(boundary_layer, str):
            if boundary_layer != "auto":
                raise ValueError(f"{self.name}: boundary_layer must be null, a width (number "
                                 f"or list of {n}) or 'auto', got {boundary_layer!r}")
            self.boundary_layer = "auto"
        else:
            self._phi = self.dof_gain("boundary_layer", boundary_layer)
            self.boundary_layer = self._phi

    def terms(self, obs: np.ndarray) -> SlidingModeTerms:
        """All quantities of (3.5)-(3.9) for a batch of observations ``(B, obs_dim)``."""
        model = self.nominal_model
        q, qd, q_d, qd_d, qdd_d = self.tracking_parts(obs)
        e = q_d - q                                   # (3.5)
        edot = qd_d - qd                              # (3.6)
        r = self.alpha * e + edot                     # (3.7)
        qd_r = self.alpha * e + qd_d                  # (3.8)
        qdd_r = self.alpha * edot + qdd_d
        nominal = model.terms(q, qd, coriolis=True)  # one model evaluation per step
        # printed form: M_hat qdd_r + N_hat(q, qd) qd + G_hat + B_hat + E_hat + D_hat qd
        printed = np.einsum("bij,bj->bi", nominal.M, qdd_r) + nominal.h
        # proof form adds N_hat (qd_r - qd) + D_hat (qd_r - qd) = N_hat r + D_hat r
        n_r = np.einsum("bij,bj->bi", nominal.C, r) + model.damping_forces(r)
        proof = printed + n_r
        feedforward = proof if self.form == "proof" else printed
        gain = self.delta * np.abs(proof) + self.eta  # (3.22) with the delta bound
        phi = self._phi
        if self.boundary_layer == "auto":
            m_inv = np.linalg.inv(nominal.M)
            phi = (self.boundary_layer_factor * self.control_dt
                   * np.einsum("bij,bj->bi", np.abs(m_inv), gain))
        switch = np.sign(r) if phi is None else np.clip(r / phi, -1.0, 1.0)
        tau = feedforward + gain * switch + self.plant_error_forces(q, q_d)  # (3.9)
        return SlidingModeTerms(e, edot, r, qd_r, qdd_r, feedforward, gain, switch, phi, tau)

    def command(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return self.terms(obs).tau
