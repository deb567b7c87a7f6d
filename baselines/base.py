"""The common shape of every baseline policy (stable-baselines3's ``predict``).

A baseline is built from what ``env.unwrapped`` exposes to any policy (docs/INTERFACES.md):
``task``, ``obs_slices``, ``action_scale``, ``nominal_model``, ``control_dt`` and the spaces;
never from the simulator's true state or plant parameters. It reads the observation
through ``obs_slices``, computes a *physical* command (generalized forces for the
tracking task), and maps it into the env's normalized action space::

    action = clip(command / action_scale, -1, 1)

counting how often the command left the action limits (:attr:`BaselinePolicy.saturation_rate`).

Subclasses implement :meth:`BaselinePolicy.command` on a batch ``(B, obs_dim)`` and return
``(B, action_dim)``; :meth:`BaselinePolicy.predict` handles single observations, shape
checks, the mapping to actions and the bookkeeping.

Actuator-aware option (``actuator_aware=True``, the ``*_lag_comp`` baselines): a pneumatic arm
delivers generalized forces through a first-order pressure lag; the command then passes
through the bounded lead of :mod:`octarm_gym.baselines.actuator` built from the env's nominal
actuator lag (a no-op, bit for bit, when the env's actuation is ideal forces).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from octarm_gym.baselines.actuator import LagCompensator, make_compensator
from octarm_gym.baselines.plant_error import PlantErrorFeedback
from octarm_gym.envs.config import TASKS
from octarm_gym.envs.interfaces import TaskEnv

logger = logging.getLogger(__name__)

# the observation of OctArm/ConfigTracking-v0 (docs/INTERFACES.md), in layout order
TRACKING_OBS = ("q", "qd", "q_d", "qd_d", "qdd_d")

__all__ = ["TASKS", "TRACKING_OBS", "BaselinePolicy", "TrackingPolicy", "gain_vector"]


def gain_vector(name: str, value: Any, n: int, *, positive: bool = True,
                owner: str = "baseline") -> np.ndarray:
    """A per-DOF gain ``(n,)`` from a scalar or a length-``n`` list (a diagonal gain matrix).

    Raises a ValueError naming the gain when the length is wrong, a value is not finite, or
    (``positive=True``) a value is not > 0; with ``positive=False`` values must be >= 0.
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{owner}: {name} must be a number or a list of {n} numbers "
                         f"(order [s1, k1, s2, k2, s3, k3]), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{owner}: {name} must be finite, got {arr.tolist()}")
    if positive and np.any(arr <= 0):
        raise ValueError(f"{owner}: {name} must be > 0, got {arr.tolist()}")
    if not positive and np.any(arr < 0):
        raise ValueError(f"{owner}: {name} must be >= 0, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


class BaselinePolicy:
    """Base class of the baselines: ``predict(observation) -> (action, state)``.

    Args:
        env: a Gymnasium env (or wrapper) of this package; only ``env.unwrapped``'s public
            policy attributes are read: ``task``, ``obs_slices``, ``action_scale``,
            ``nominal_model``, ``control_dt``, ``observation_space``, ``action_space``.

        actuator_aware: compensate the nominal pressure lag of a pneumatic actuator
            (:class:`~octarm_gym.baselines.actuator.LagCompensator`); only for policies whose
            command is the generalized forces.
        lead_bound: the compensator's high-frequency gain bound, >= 1.

    Class attributes of subclasses: ``name`` (registry name), ``tasks`` (the task families
    the policy applies to), ``required_obs`` (the ``obs_slices`` keys it reads).
    """

    name: ClassVar[str] = "baseline"
    tasks: ClassVar[tuple[str, ...]] = TASKS
    required_obs: ClassVar[tuple[str, ...]] = ()

    def __init__(self, env: TaskEnv, actuator_aware: bool = False,
                 lead_bound: float = 2.0) -> None:
        u: Any = getattr(env, "unwrapped", env)
        self.task: str | None = getattr(u, "task", None)
        if self.task not in self.tasks:
            raise ValueError(f"{self.name} applies to the tasks {list(self.tasks)}, "
                             f"but the env's task is {self.task!r}")
        try:
            slices = dict(u.obs_slices)
            scale = u.action_scale
            self.control_dt = float(u.control_dt)
        except AttributeError as exc:
            raise ValueError(f"{self.name}: the env lacks the policy attribute "
                             f"{exc.name!r} of docs/INTERFACES.md") from None
        self.obs_slices: dict[str, slice] = slices
        missing = [k for k in self.required_obs if k not in slices]
        if missing:
            raise ValueError(f"{self.name}: the observation has no {missing} "
                             f"(its layout is {list(slices)})")
        obs_space = getattr(u, "observation_space", None)
        if obs_space is not None and getattr(obs_space, "shape", None):
            self.obs_dim = int(obs_space.shape[0])
        else:
            self.obs_dim = max(s.stop for s in slices.values())
        self.action_scale = np.asarray(scale, dtype=float).reshape(-1).copy()
        self.action_scale.setflags(write=False)
        if not np.all(self.action_scale > 0):
            raise ValueError(f"{self.name}: action_scale must be > 0, "
                             f"got {self.action_scale.tolist()}")
        self.action_dim = int(self.action_scale.shape[0])
        self.action_space = getattr(u, "action_space", None)
        dtype = getattr(self.action_space, "dtype", None)
        self._action_dtype = np.dtype(dtype) if dtype is not None else np.dtype(np.float64)
        self.nominal_model = getattr(u, "nominal_model", None)
        self._calls = 0
        self._saturated = 0
        self._warned_nonfinite = False
        if not isinstance(actuator_aware, bool):
            raise ValueError(f"{self.name}: actuator_aware must be true or false, "
                             f"got {actuator_aware!r}")
        self.actuator_aware = actuator_aware
        self.lag_compensator: LagCompensator | None = None
        if actuator_aware:
            try:
                self.lag_compensator = make_compensator(env, self.control_dt, lead_bound,
                                                        self.action_scale)
            except ValueError as exc:
                raise ValueError(f"{self.name}: {exc}") from None

    # ------------------------------------------------------------------ to override
    def command(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Physical command ``(B, action_dim)`` for a batch of observations ``(B, obs_dim)``."""
        raise NotImplementedError

    def _reset_state(self, seed: int | None) -> None:
        """Clear per-episode internal state (none by default); ``seed`` reseeds randomness."""

    # ------------------------------------------------------------------ public API
    def predict(self, observation: np.ndarray | Sequence[float], state: Any = None,
                episode_start: np.ndarray | None = None, deterministic: bool = True
                ) -> tuple[np.ndarray, Any]:
        """The action for one observation ``(obs_dim,)`` or a batch ``(B, obs_dim)``.

        Returns ``(action, state)`` with ``action`` of shape ``(action_dim,)`` or
        ``(B, action_dim)`` in the action space's dtype, and ``state`` passed through (these
        policies are not recurrent). ``episode_start`` is accepted for stable-baselines3
        compatibility; it only restarts the rows' lag compensator (``actuator_aware``), the
        one per-episode memory a baseline keeps besides :meth:`reset`'s.
        Raises a ValueError naming the expected shape when the observation has another.
        """
        obs = np.asarray(observation, dtype=float)
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.obs_dim:
            raise ValueError(f"{self.name}: observation must have shape ({self.obs_dim},) or "
                             f"(batch, {self.obs_dim}) for task {self.task!r}, "
                             f"got {obs.shape}")
        single = obs.ndim == 1
        batch = obs.reshape(-1, self.obs_dim)
        cmd = np.asarray(self.command(batch, deterministic=deterministic), dtype=float)
        if cmd.shape != (batch.shape[0], self.action_dim):  # pragma: no cover - a bug
            raise RuntimeError(f"{self.name}.command returned shape {cmd.shape}, "
                               f"expected {(batch.shape[0], self.action_dim)}")
        if self.lag_compensator is not None:
            if episode_start is not None:
                self.lag_compensator.reset(np.asarray(episode_start, dtype=bool))
            cmd = self.lag_compensator(cmd)
        action, exceeded = self.command_to_action(cmd)
        self._calls += batch.shape[0]
        self._saturated += int(np.count_nonzero(exceeded))
        action = action.astype(self._action_dtype, copy=False)
        return (action[0] if single else action), state

    def command_to_action(self, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map a physical command ``(..., action_dim)`` to ``clip(command / action_scale, -1, 1)``.

        Returns ``(action, exceeded)``, ``exceeded`` (shape ``(...)``, bool) marking rows with
        a component beyond its limit. Non-finite components (the nominal model evaluated in a
        degenerate configuration) become 0 (no force) and are logged once.
        """
        cmd = np.asarray(command, dtype=float)
        bad = ~np.isfinite(cmd)
        if bad.any():
            if not self._warned_nonfinite:
                logger.warning("%s: non-finite command %s replaced by 0", self.name,
                               cmd[bad.any(axis=-1)][0].tolist())
                self._warned_nonfinite = True
            cmd = np.where(bad, 0.0, cmd)
        ratio = cmd / self.action_scale
        exceeded = np.any(np.abs(ratio) > 1.0, axis=-1)
        return np.clip(ratio, -1.0, 1.0), exceeded

    def reset(self, seed: int | None = None) -> None:
        """Start a new episode: clear the saturation counters and any internal state."""
        self._calls = 0
        self._saturated = 0
        if self.lag_compensator is not None:
            self.lag_compensator.reset()
        self._reset_state(seed)

    @property
    def saturation_rate(self) -> float:
        """Fraction of decisions since construction or :meth:`reset` whose physical command
        exceeded the action limits (a batch of ``B`` observations counts as ``B``)."""
        return self._saturated / self._calls if self._calls else 0.0

    @property
    def n_decisions(self) -> int:
        """Observations answered since construction or :meth:`reset`."""
        return self._calls

    # ------------------------------------------------------------------ helpers
    def obs_part(self, obs: np.ndarray, key: str) -> np.ndarray:
        """The ``key`` block of a batch of observations, ``(B, len)``."""
        return obs[:, self.obs_slices[key]]

    def obs_width(self, key: str) -> int:
        """Number of entries of the ``key`` block of the observation."""
        return len(range(*self.obs_slices[key].indices(self.obs_dim)))

    def check_obs_widths(self, widths: dict[str, int], layout: str) -> None:
        """Raise a ValueError naming the first block whose width is not ``widths[key]``
        (``layout`` says which layout was expected)."""
        for key, size in widths.items():
            width = self.obs_width(key)
            if width != size:
                raise ValueError(f"{self.name}: obs_slices[{key!r}] has {width} entries, "
                                 f"expected {size} ({layout})")

    def model_dof(self, purpose: str = "") -> int:
        """The DOF count of the env's ``nominal_model``, which must exist (``purpose`` says what
        needs it) and take one generalized force per action component; ValueError otherwise."""
        if self.nominal_model is None:
            raise ValueError(f"{self.name} needs the env's nominal_model{purpose}, which is None")
        n_dof = int(self.nominal_model.n_dof)
        if self.action_dim != n_dof:
            raise ValueError(f"{self.name}: the action has {self.action_dim} components but "
                             f"the nominal model has {n_dof} DOF")
        return n_dof

    def __repr__(self) -> str:
        return f"{type(self).__name__}(task={self.task!r}, obs_dim={self.obs_dim})"


class TrackingPolicy(BaselinePolicy):
    """A model-based configuration-space controller for ``OctArm/ConfigTracking-v0`` and
    ``OctArm/SpatialTracking-v0``.

    Reads ``q, qd, q_d, qd_d, qdd_d`` from the observation and needs the env's
    ``nominal_model`` (a :class:`~octarm_gym.model.dynamics.PlanarPCC` or
    :class:`~octarm_gym.model.spatial_dynamics.SpatialPCC`) with one generalized force per
    action component.

    Options for a rig whose plant differs from the model (off by default, the thesis laws bit
    for bit; :mod:`octarm_gym.baselines.plant_error`): ``stiffness_feedback`` (``lambda``,
    the elastic forces at each coordinate's desired value) and ``integral_gain`` (a clamped
    force integral, ``integral_limit`` of the action bound). A subclass adds
    :meth:`plant_error_forces` to its command.
    """

    tasks: ClassVar[tuple[str, ...]] = ("tracking", "spatial_tracking")
    required_obs: ClassVar[tuple[str, ...]] = TRACKING_OBS

    def __init__(self, env: Any, actuator_aware: bool = False, lead_bound: float = 2.0,
                 stiffness_feedback: Any = 0.0, integral_gain: Any = 0.0,
                 integral_limit: float = 0.3) -> None:
        super().__init__(env, actuator_aware=actuator_aware, lead_bound=lead_bound)
        self.n_dof = self.model_dof()
        self.plant_error = PlantErrorFeedback(
            self.name, self.dof_gain("stiffness_feedback", stiffness_feedback, positive=False),
            self.dof_gain("integral_gain", integral_gain, positive=False), integral_limit,
            self.action_scale, self.control_dt)

    def plant_error_forces(self, q: np.ndarray, q_d: np.ndarray) -> np.ndarray | float:
        """The stiffness feedback and force integral for this step (0.0 when both are off)."""
        if not self.plant_error.active:
            return 0.0
        return self.plant_error.forces(self.nominal_model, q, q_d)

    def predict(self, observation: np.ndarray | Sequence[float], state: Any = None,
                episode_start: np.ndarray | None = None, deterministic: bool = True
                ) -> tuple[np.ndarray, Any]:
        """As :meth:`BaselinePolicy.predict`; ``episode_start`` rows also restart the integral."""
        if episode_start is not None:
            self.plant_error.reset(np.asarray(episode_start, dtype=bool))
        return super().predict(observation, state, episode_start, deterministic)

    def reset(self, seed: int | None = None) -> None:
        """As :meth:`BaselinePolicy.reset`, and the integral restarts."""
        self.plant_error.reset()
        super().reset(seed)

    def dof_gain(self, name: str, value: Any, positive: bool = True) -> np.ndarray:
        """A per-DOF gain (:func:`gain_vector`). On the spatial arm (``SpatialPCC``, three DOF
        ``(s, kx, ky)`` per section) a list in the thesis's planar order
        ``[s1, k1, s2, k2, ...]`` (the baselines' YAML) gives each section's curvature gain
        to both ``kx`` and ``ky``: the law stays invariant under rotations about the base."""
        arr = np.asarray(value, dtype=float)
        n_sec = getattr(self.nominal_model, "n_sections", None)
        if n_sec and self.n_dof == 3 * n_sec and arr.shape == (2 * n_sec,):
            arr = np.stack([arr[0::2], arr[1::2], arr[1::2]], axis=-1).reshape(-1)
        return gain_vector(name, arr, self.n_dof, positive=positive, owner=self.name)

    def tracking_parts(self, obs: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(q, qd, q_d, qd_d, qdd_d)``, each ``(B, n_dof)``, from a batch of observations."""
        return tuple(self.obs_part(obs, key) for key in TRACKING_OBS)
