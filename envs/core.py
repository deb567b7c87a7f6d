"""Batched task logic shared by the OctArm Gym envs.

A task core holds ``B`` independent episodes as ``(B, ...)`` arrays and steps them together:
the single :class:`gymnasium.Env` of a task is the core with ``B = 1``, its
:class:`gymnasium.vector.VectorEnv` the core with ``B = num_envs``. With one plant model for
all rows (no per-episode mismatch) a control step is ONE call of the compiled batched
integrator :meth:`PlanarPCC.step` for all rows.

:class:`TaskCore` is the configuration plus two halves: the plant side
(:class:`~octarm_gym.envs.plant.PlantSide`: model, mismatch, actuation, integration) and the
task side (:class:`~octarm_gym.envs.task_side.TaskSide`: trajectory, observation, reward,
termination, info from a state). A simulated step is the plant's control period followed by
the task API's :meth:`~TaskSide.evaluate`; the rig calls the same task API on measured states.

Each row ``b`` draws its randomness from its own generator ``rngs[b]`` (the env's
``np_random``), always in the same order, so that row ``b`` of a vector env reproduces a
single env seeded like it, bit for bit:

* reset: plant mismatch factors (sorted field names, one factor per section), then the task's
  initial state/trajectory/goal draws, then the sensor noise of the first observation;
* step: the sensor noise of the observation.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from octarm_gym.envs import config as C
from octarm_gym.envs.plant import PlantSide
from octarm_gym.envs.task_side import Channel, TaskSide, dof_names
from octarm_gym.envs.tasks import task_spec
from octarm_gym.model.params import PlanarParams

PLANAR_NAMES = ("s1", "k1", "s2", "k2", "s3", "k3")
SPATIAL_NAMES = ("s1", "k1", "phi1", "s2", "k2", "phi2")


class TaskCore(PlantSide, TaskSide):
    """Configuration and validation of a task, its plant side and its task side.

    A subclass sets ``task`` (its family in :mod:`octarm_gym.envs.tasks`; ``env_id`` comes
    from that table) and implements ``_setup_task`` and the task side's abstract methods.
    """

    task: str = ""
    env_id: str = ""
    extra_kwargs: tuple[str, ...] = ()
    trajectories: tuple[str, ...] = ()
    models: tuple[str, ...] = ("pcc",)  # the dynamic models (``model`` kwarg) the task allows

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "task" in cls.__dict__:
            cls.env_id = task_spec(cls.task).id

    # ------------------------------------------------------------------ construction
    def __init__(self, num_envs: int, kwargs: dict[str, Any]) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        self.B = int(num_envs)
        allowed = C.COMMON_KWARGS + self.extra_kwargs
        C.check_unknown_kwargs({k: v for k, v in kwargs.items() if k not in allowed},
                               allowed, self.env_id)
        kw = {k: kwargs.get(k) for k in allowed}
        cfg = C.load_task_config(self.task, kw["config"], kw["params"])
        for key in ("episode_seconds", "control_hz", "trajectory", "noise_snr_db",
                    "obs_delay_steps", "actuation", "gravity") + self.extra_kwargs:
            if kw.get(key) is not None and key in cfg:
                cfg[key] = kw[key]
        self.config = cfg
        self.kwargs = kw
        C.check_choice("render_mode", kw["render_mode"], C.RENDER_MODES)
        self.physics_dt = C.check_positive("physics_dt", cfg["physics_dt"])
        self.control_hz, self.n_substeps = C.check_control_hz(cfg["control_hz"], self.physics_dt)
        self.control_dt = self.n_substeps * self.physics_dt
        self.episode_seconds = C.check_positive("episode_seconds", cfg["episode_seconds"])
        self.max_steps = max(1, int(round(self.episode_seconds * self.control_hz)))
        self.termination_penalty = C.check_termination_penalty(cfg["termination_penalty"],
                                                               self.max_steps)
        if self.trajectories:
            self.trajectory = C.check_choice("trajectory", cfg["trajectory"], self.trajectories)
        else:
            if kw["trajectory"] is not None:
                raise ValueError(f"{self.env_id} has no desired trajectory; trajectory must be "
                                 f"None, got {kw['trajectory']!r}")
            self.trajectory = None
        self.noise_snr_db = C.check_snr(cfg["noise_snr_db"])
        self.obs_delay_steps = C.check_int_nonneg("obs_delay_steps", cfg["obs_delay_steps"])
        self.actuation = C.check_choice("actuation", cfg["actuation"], C.ACTUATIONS)
        gravity = self._check_gravity(cfg["gravity"], cfg["gravity_magnitude"])
        self.nominal_params: PlanarParams = C.check_nominal_params(kw["params"]).replace(
            gravity=gravity)
        n = self.nominal_params.n_sections
        self.plant_scale = C.check_plant_scale(kw["plant_scale"], n)
        self.mismatch = C.check_mismatch(kw["mismatch"], cfg["mismatch_default"], n,
                                         self.actuation)
        # this episode's actuator factors per row and section (PlantSide._draw_factors)
        self.actuator_factors = {k: np.ones((self.B, n)) for k in C.ACTUATOR_FIELDS
                                 if k in self.mismatch}
        self.model = C.check_choice("model", "pcc" if kw["model"] is None else kw["model"],
                                    C.MODELS)
        if self.model not in self.models:
            raise ValueError(f"{self.env_id}: model must be one of {list(self.models)}, got "
                             f"{self.model!r} (the Appendix D model is undefined near k = 0, "
                             "where this task goes)")
        self._setup_task()
        if self.model == "appendix_d" and self.nominal_model.__class__.__name__ != "AppendixDModel":
            raise ValueError(f"{self.env_id}: model='appendix_d' (the planar 3-section dynamics "
                             "of Appendix D) needs a planar dynamic level; use model='pcc'")
        self._setup_observation()

    def _check_gravity(self, value: Any, magnitude: float) -> np.ndarray:
        """The planar parameters' gravity ``(gX, gZ)`` from the ``gravity`` kwarg."""
        return C.check_gravity(value, magnitude)

    def _setup_task(self) -> None:  # pragma: no cover - abstract
        """Set ``channels``, ``action_scale``, limits, the dynamic/kinematic flag, the models."""
        raise NotImplementedError


    # ------------------------------------------------------------------ reset / step
    def reset_rows(self, rows: np.ndarray, rngs: list[np.random.Generator],
                   options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start new episodes in ``rows`` with generators ``rngs``: each row's plant (its
        mismatch draws first), then the task (:meth:`TaskSide.reset_task`); obs and info of
        those rows."""
        options = self._checked_reset_options(options)
        for b, rng in zip(np.asarray(rows, dtype=np.int64), rngs, strict=True):
            self._sample_plant(int(b), rng)
            if self.pneumatic is not None:
                self.pressure[b] = self.pneumatic.params.p_bias
        return self.reset_task(rows, rngs, options)

    def step(self, action: np.ndarray, active: np.ndarray | None = None):
        """One control step of every row (of the ``active`` rows only if given; the others
        keep their state and draw no random numbers): the plant's control period, then the
        task's :meth:`~TaskSide.evaluate`. Returns batched
        ``(obs, reward, terminated, truncated, info)``."""
        clip = self.clip_action(action)
        cmd = clip[0] * self._scale_b
        applied, status = self._physics(cmd, active)
        if active is None:
            self.t += self.control_dt
            self.steps += 1
        else:
            self.t[active] += self.control_dt
            self.steps[active] += 1
        return self.evaluate(action, applied, cmd, status, active, clip=clip)

    # ------------------------------------------------------------------ introspection
    @property
    def state(self) -> dict[str, np.ndarray]:
        """True (noise-free, undelayed) state of every row, copies."""
        out = {"q": self.q.copy(), "time": self.t.copy()}
        if not self.kinematic:
            out["qd"] = self.qd.copy()
        return out

    def render_data(self, b: int) -> dict[str, Any]:  # pragma: no cover - abstract
        raise NotImplementedError


def row_info(info: dict[str, np.ndarray], b: int) -> dict[str, Any]:
    """The info dict of one row: scalars as Python/NumPy scalars, vectors as fresh arrays."""
    out: dict[str, Any] = {}
    for k, v in info.items():
        x = v[b]
        if isinstance(x, np.ndarray):
            out[k] = x.copy()
        elif isinstance(x, np.bool_):
            out[k] = bool(x)
        elif isinstance(x, np.floating):
            out[k] = float(x)
        else:
            out[k] = x
    return out


__all__ = ["Channel", "TaskCore", "PLANAR_NAMES", "SPATIAL_NAMES", "dof_names", "row_info"]
