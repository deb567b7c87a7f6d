"""The typed interfaces between a task and what drives it: ``typing.Protocol`` classes only.

- :class:`Policy`: the ``predict`` shape every policy has (stable-baselines3's signature): the
  baselines, trained agents (``agents/policy.py``, ``agents/onnx_policy.py``) and user
  policies. A policy may also have ``reset(seed=None)`` or ``reset()``, called after each
  ``env.reset``.
- :class:`TaskAttributes`: the attributes of ``env.unwrapped`` a controller may read
  (docs/INTERFACES.md, Environments): the simulated envs and the rig's env both have them.
- :class:`TaskEnv`: an env of this package or a wrapper of one (``reset``, ``step``, and
  the task attributes on ``unwrapped``).

Nothing here is checked at run time beyond ``isinstance`` against :class:`Policy`; the
protocols are for readers and static type checkers.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["Policy", "TaskAttributes", "TaskEnv"]


@runtime_checkable
class Policy(Protocol):
    """``predict(observation, state=None, episode_start=None, deterministic=True) ->
    (action, state)``: one observation ``(obs_dim,)`` or a batch ``(B, obs_dim)``."""

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]: ...


class TaskAttributes(Protocol):
    """What ``env.unwrapped`` exposes to a policy that acts on observations only."""

    @property
    def task(self) -> str:
        """The task family ("tracking", "self_motion", "teleop", "reach", ...)."""

    @property
    def obs_slices(self) -> Mapping[str, slice]:
        """The observation layout: name -> slice of the observation vector."""

    @property
    def action_scale(self) -> np.ndarray:
        """Physical units per action unit: the physical command is ``action * action_scale``."""

    @property
    def nominal_model(self) -> Any:
        """The model a controller may use (``PlanarPCC``, ``SpatialPCC``; None for the
        kinematic self-motion level); the plant may differ under mismatch."""

    @property
    def control_dt(self) -> float:
        """Seconds per control step."""

    @property
    def observation_space(self) -> Any: ...

    @property
    def action_space(self) -> Any: ...


class TaskEnv(Protocol):
    """A Gymnasium env of this package, or a wrapper of one."""

    @property
    def unwrapped(self) -> Any:
        """The env itself, with the :class:`TaskAttributes` (typed ``Any``: Gymnasium types
        ``Env.unwrapped`` as a plain ``Env``)."""

    @property
    def observation_space(self) -> Any: ...

    @property
    def action_space(self) -> Any: ...

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]: ...

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]: ...
