"""Agent configs (``configs/agents/*.yml``): rl-zoo3's hyperparameter format, validated on load.

One file per (algorithm, task). The block under the env id is exactly what rl-zoo3 reads
(``python -m rl_zoo3.train --gym-packages octarm_gym --env <id> --algo <algo> --conf-file
<file>``): ``n_envs``, ``n_timesteps``, ``policy``, ``normalize``, ``policy_kwargs``,
``env_kwargs``, ``env_wrapper`` (the residual option), ``noise_type``/``noise_std`` and the
algorithm's own constructor arguments. The ``octarm`` block (rl-zoo3 ignores keys that are not
env ids) holds what ``octarm train`` needs besides: the algorithm, seed, checkpoint and
evaluation intervals, the leaderboard task the agent is evaluated on::

    OctArm/ConfigTracking-v0:
      n_envs: 16
      n_timesteps: !!float 5e5
      policy: MlpPolicy
      normalize: true
      learning_rate: lin_3e-4            # rl-zoo3's linear schedule
      policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
      env_kwargs: {trajectory: sines}
      env_wrapper:                       # optional: residual to a baseline
        - octarm_gym.agents.residual_env.ResidualAction:
            residual_to: computed_torque_pd
            residual_scale: 0.2
    octarm:
      algo: ppo
      eval_task: tracking_sines

Validation happens before anything is built, with the schemas of :mod:`octarm_gym.schema`:
:class:`RunSection` for the ``octarm`` block, and for the env block rl-zoo3's keys plus the
algorithm's constructor arguments, declared by its signature (:func:`hyperparams_schema`,
``policy_kwargs`` by the policy class's, :func:`policy_kwargs_schema`). An unknown key, a
value of the wrong type, an unknown algorithm, policy, wrapper or baseline raises a one-line
ValueError naming the file, line and key. rl-zoo3's Python strings (``"dict(...)"``,
``nn.ReLU``) are parsed as literals, never evaluated.
"""

from __future__ import annotations

import ast
import copy
import difflib
import functools
import importlib
import inspect
import operator
import re
import types
import typing
from collections.abc import Callable as CallableABC
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import yaml
from pydantic import (
    AfterValidator,
    AllowInfNan,
    BeforeValidator,
    Field,
    NonNegativeInt,
    PlainValidator,
    PositiveFloat,
    PositiveInt,
    ValidationError,
    WrapValidator,
    create_model,
    field_validator,
    model_validator,
)

from octarm_gym.agents.residual import RESIDUAL_WRAPPER, ResidualSpec
from octarm_gym.config import config_path
from octarm_gym.envs.tasks import BY_ID, TASK_SPECS
from octarm_gym.schema import Lines, Schema, one_of, read_yaml, validate

__all__ = [
    "ALGOS", "OFF_POLICY", "RUN_DEFAULTS", "RunSection", "ResidualKwargs", "AgentConfig",
    "ZooBlock", "NormalizeKwargs", "hyperparams_schema", "policy_kwargs_schema",
    "load_agent_config", "parse_agent_config",
    "apply_overrides", "agent_config_names", "agent_config_name", "env_family",
]

# algorithm name -> "module:Class" (stable-baselines3; continuous actions only)
ALGOS: dict[str, str] = {
    "ppo": "stable_baselines3:PPO",
    "a2c": "stable_baselines3:A2C",
    "sac": "stable_baselines3:SAC",
    "td3": "stable_baselines3:TD3",
    "ddpg": "stable_baselines3:DDPG",
}
OFF_POLICY = ("sac", "td3", "ddpg")
# the policy class of each algorithm (policy_kwargs are checked against its constructor)
POLICY_CLASSES: dict[str, str] = {
    "ppo": "stable_baselines3.common.policies:ActorCriticPolicy",
    "a2c": "stable_baselines3.common.policies:ActorCriticPolicy",
    "sac": "stable_baselines3.sac.policies:SACPolicy",
    "td3": "stable_baselines3.td3.policies:TD3Policy",
    "ddpg": "stable_baselines3.td3.policies:TD3Policy",
}
POLICIES = ("MlpPolicy",)
# rl-zoo3 keys handled here (not passed to the algorithm's constructor)
ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "policy_kwargs", "env_kwargs",
            "env_wrapper", "noise_type", "noise_std")
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")
# constructor arguments set by the runner, not by a config
RUNNER_ARGS = ("self", "policy", "env", "tensorboard_log", "verbose", "seed", "device",
               "_init_setup_model", "action_noise", "rollout_buffer_class",
               "replay_buffer_class", "stats_window_size")
POLICY_ARGS_SKIPPED = ("self", "observation_space", "action_space", "lr_schedule",
                       "features_extractor_class", "optimizer_class")
SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")
ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus")

RUN_SECTION = "octarm"


class RunSection(Schema):
    """The ``octarm`` block: what ``octarm train`` needs besides rl-zoo3's hyperparameters."""

    algo: Annotated[str, one_of(ALGOS, "algorithm")]
    """one of :data:`ALGOS`"""
    seed: NonNegativeInt = 0
    """vec env and model seed (octarm train --seed overrides)"""
    device: str = "cpu"
    torch_threads: PositiveInt = 1
    """torch.set_num_threads during training"""
    torch_mkldnn: bool = False
    """torch's oneDNN backend: off by default; on aarch64 CPUs its per-call overhead makes the
    small-batch MLPs of these agents ~25x slower (a 16 x 30 x 64 linear: 280 us vs 12 us)"""
    checkpoint_freq: PositiveInt = 50_000
    """env steps between checkpoints (a kill loses at most this)"""
    keep_checkpoints: PositiveInt = 2
    """checkpoints kept (the newest)"""
    eval_freq: NonNegativeInt = 50_000
    """env steps between evaluations (0: none)"""
    eval_episodes: PositiveInt = 5
    """validation seeds per evaluation"""
    eval_task: str | None = None
    """leaderboard task (configs/leaderboard.yaml) to evaluate on"""
    eval_scenario: str = "nominal"
    eval_episode_seconds: PositiveFloat | None = None
    """None: the leaderboard's episode_seconds"""
    log_interval: int | None = None
    """SB3 learn(log_interval): None = the algorithm's default"""
    tensorboard: bool = True
    """TensorBoard logs under <run>/tb (needs the tensorboard package)"""
    description: str = ""


# the octarm block: key -> default (None: no default / optional)
RUN_DEFAULTS: dict[str, Any] = {
    k: (None if f.is_required() else f.default) for k, f in RunSection.model_fields.items()}


class ResidualKwargs(Schema):
    """The residual wrapper's arguments: the baseline and the residual's scale."""

    residual_to: str
    """a baseline of the task"""
    residual_scale: float = Field(allow_inf_nan=False)
    """the policy's action times this is added to the baseline's"""

    @field_validator("residual_scale")
    @classmethod
    def _positive(cls, v: float) -> float:
        if not v > 0:
            raise ValueError(f"residual_scale must be a number > 0, got {v!r}")
        return v


# env id -> task family, from the task table (which imports no env: torch- and gym-free)
ENV_FAMILIES = {spec.id: spec.family for spec in TASK_SPECS}


def env_family(env_id: str) -> str:
    """The task family of an OctArm env id (ValueError listing the ids otherwise)."""
    try:
        return ENV_FAMILIES[env_id]
    except KeyError:
        raise ValueError(f"unknown env id {env_id!r}; valid ids are {list(ENV_FAMILIES)}") from None


# ------------------------------------------------------------------ Python-literal strings
def parse_literal(text: str, where: str) -> Any:
    """rl-zoo3's Python strings as data: ``dict(a=1)``, ``{...}``, lists, numbers, strings,
    True/False/None and ``nn.<activation>`` (kept as the string ``"nn.ReLU"``). Anything else
    (calls, names, expressions) raises a ValueError: a config is never evaluated."""
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ValueError(f"{where}: cannot parse {text!r} ({exc.msg})") from None

    def ev(node: ast.AST) -> Any:
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, (ast.List, ast.Tuple)):
            return [ev(e) for e in node.elts]
        if isinstance(node, ast.Dict) and all(k is not None for k in node.keys):
            return {ev(k): ev(v) for k, v in zip(node.keys, node.values)}
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id == "dict" and not node.args
                and all(kw.arg is not None for kw in node.keywords)):
            return {kw.arg: ev(kw.value) for kw in node.keywords}
        if isinstance(node, ast.Attribute) and node.attr in ACTIVATIONS:
            prefix = ast.unparse(node.value)
            if prefix in ("nn", "th.nn", "torch.nn"):
                return f"nn.{node.attr}"
        raise ValueError(f"{where}: {ast.unparse(node)!r} is not allowed in {text!r}; use "
                         f"literals, dict(...) and nn.<{'|'.join(ACTIVATIONS)}>")

    return ev(tree.body)


def _activation_name(name: Any) -> str:
    """``"nn.ReLU"`` (or ``"ReLU"``) -> ``"ReLU"``, else a ValueError listing the valid ones."""
    short = name.removeprefix("nn.") if isinstance(name, str) else None
    if short not in ACTIVATIONS:
        raise ValueError(f"unknown activation {name!r}; valid ones are "
                         f"{['nn.' + a for a in ACTIVATIONS]}")
    return short


def activation_class(name: Any, where: str) -> type:
    """``"nn.ReLU"`` (or ``"ReLU"``) -> ``torch.nn.ReLU``."""
    try:
        short = _activation_name(name)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    import torch.nn as nn

    return getattr(nn, short)


# ------------------------------------------------------------------ the hyperparameter schemas
def _import(target: str) -> Any:
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


def _is_schedule(value: str) -> str:
    kind, _, number = value.partition("_")
    try:
        float(number)
    except ValueError:
        kind = ""
    if kind != "lin":
        raise ValueError(f"a schedule is 'lin_<number>', got {value!r}")
    return value


def _as_tuple(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value  # YAML has no tuples


def _not_settable(value: Any) -> Any:
    raise ValueError("not settable from a config")


def _field_type(ann: Any) -> tuple[Any, str]:
    """A signature annotation as a schema type (strict, finite floats) and as the text the
    error names: ``float | 'lin_<number>'`` for SB3's schedules (rl-zoo3's ``lin_<x>``);
    classes, devices and noise objects are not settable from a config."""
    if ann is inspect.Parameter.empty or ann is Any:
        return Any, "any"
    if ann is type(None) or ann is None:
        return type(None), "null"
    origin, args = typing.get_origin(ann), typing.get_args(ann)
    if origin in (typing.Union, types.UnionType):
        parts = [_field_type(a) for a in args]  # the types are built at run time:
        union = functools.reduce(operator.or_, [t for t, _ in parts])  # t1 | t2 | ...
        return union, " | ".join(x for _, x in parts)
    if origin is tuple:
        parts = [_field_type(a) for a in args]
        pair = types.GenericAlias(tuple, tuple(t for t, _ in parts))  # tuple[t1, t2, ...]
        return (Annotated[pair, BeforeValidator(_as_tuple)],
                "[" + ", ".join(x for _, x in parts) + "]")
    if origin in (dict, Mapping) or ann is dict:
        return dict[str, Any], "mapping"
    if origin is list:
        return types.GenericAlias(list, (_field_type(args[0] if args else Any)[0],)), "list"
    if origin is CallableABC:
        return Annotated[str, AfterValidator(_is_schedule)], "'lin_<number>'"
    if ann is float:
        return Annotated[float, AllowInfNan(False)], "float"
    if ann in (bool, int, str):
        return ann, ann.__name__
    return Annotated[Any, PlainValidator(_not_settable)], getattr(ann, "__name__", str(ann))


def _expect(text: str) -> WrapValidator:
    """A field's type error as ``must be <text>, got <value>``."""

    def check(value: Any, handler: Any) -> Any:
        try:
            return handler(value)
        except ValidationError:
            raise ValueError(f"must be {text}, got {value!r}") from None

    return WrapValidator(check)


def _signature_fields(target: str, skipped: Sequence[str]) -> dict[str, Any]:
    """Schema fields (all optional) for the keyword arguments of ``target``'s constructor."""
    params = inspect.signature(_import(target).__init__).parameters
    out: dict[str, Any] = {}
    for name, param in params.items():
        if name not in skipped and param.kind is not inspect.Parameter.VAR_KEYWORD:
            t, text = _field_type(param.annotation)
            out[name] = (Annotated[t, _expect(text)], None)
    return out


def _int_like(value: Any, where: str = "", minimum: int = 1) -> int:
    """An int, or a float with an integer value (YAML's ``!!float 5e5``), >= ``minimum``."""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ValueError(f"{where + ' ' if where else ''}must be an integer >= {minimum}, "
                         f"got {value!r}")
    return value


def _train_freq_unit(value: Any) -> Any:
    if isinstance(value, tuple) and value[1] not in ("step", "episode"):
        raise ValueError(f"unit must be 'step' or 'episode', got {value[1]!r}")
    return value


IntLike = Annotated[Any, AfterValidator(_int_like)]
TrainFreq = Annotated[int | Annotated[tuple[int, str], BeforeValidator(_as_tuple)],
                      _expect("int | [int, str]")]


class NormalizeKwargs(Schema):
    """``normalize`` as a mapping: VecNormalize's keyword arguments."""

    norm_obs: bool = True
    norm_reward: bool = True
    clip_obs: float = 10.0
    clip_reward: float = 10.0
    epsilon: float = 1e-8
    gamma: float = 0.99


NORMALIZE_KEYS = tuple(NormalizeKwargs.model_fields)


class ZooBlock(Schema):
    """rl-zoo3's own keys of an env block (the algorithm's arguments come from its signature)."""

    n_timesteps: IntLike
    n_envs: IntLike = 1
    policy: Annotated[str, one_of(POLICIES, "policy")] = "MlpPolicy"
    normalize: Annotated[bool | dict[str, Any] | str | None,
                         _expect(f"true/false or a mapping of {list(NORMALIZE_KEYS)}")] = False
    """checked as :class:`NormalizeKwargs` after a ``dict(...)`` string is parsed"""
    policy_kwargs: Annotated[dict[str, Any] | str | None,
                             _expect("a mapping or a 'dict(...)' string")] = None
    """checked against the policy class's signature after a string is parsed"""
    env_kwargs: Annotated[dict[str, Any] | None, _expect("a mapping")] = None
    """the env's to check"""
    env_wrapper: Any = None
    """checked as the residual wrapper"""


class OffPolicyZooBlock(ZooBlock):
    """:class:`ZooBlock` of an off-policy algorithm: exploration noise."""

    noise_type: Annotated[str, one_of(NOISE_TYPES, "noise")] | None = None
    noise_std: Annotated[float, AllowInfNan(False)] | None = None
    train_freq: Annotated[TrainFreq, AfterValidator(_train_freq_unit)] | None = None
    """SB3's off-policy algorithms: an int or ``[n, "step" | "episode"]``"""

    @model_validator(mode="after")
    def _noise_std(self) -> OffPolicyZooBlock:
        if self.noise_type is not None and not (self.noise_std or 0) > 0:
            raise ValueError(f"noise_std must be a number > 0 with noise_type, got "
                             f"{self.noise_std!r}")
        return self


@functools.cache
def hyperparams_schema(algo: str) -> type[Schema]:
    """The schema of an env block for ``algo``: rl-zoo3's keys and the algorithm's
    constructor arguments (its signature, without what the runner sets)."""
    base = OffPolicyZooBlock if algo in OFF_POLICY else ZooBlock
    fields = _signature_fields(ALGOS[algo], (*RUNNER_ARGS, *ZOO_KEYS, *base.model_fields))
    return create_model(f"{algo.upper()}Hyperparams", __base__=base, **fields)


def _activation(value: Any) -> Any:
    _activation_name(value)
    return value


@functools.cache
def policy_kwargs_schema(algo: str) -> type[Schema]:
    """The schema of ``policy_kwargs`` for ``algo``: its policy class's constructor arguments
    (``activation_fn`` by name, ``nn.<activation>``)."""
    fields = _signature_fields(POLICY_CLASSES[algo], POLICY_ARGS_SKIPPED)
    fields["activation_fn"] = (Annotated[Any, AfterValidator(_activation)], None)
    return create_model(f"{algo.upper()}PolicyKwargs", __base__=Schema, **fields)


# ------------------------------------------------------------------ the config
@dataclass(frozen=True)
class AgentConfig:
    """A validated agent config: the rl-zoo3 block of ``env_id`` and the ``octarm`` block.

    ``hyperparams`` and ``run`` are plain data as written in the file (the runner's defaults
    filled into ``run``), so :meth:`to_dict` writes a file that loads to an equal config and
    that rl-zoo3 reads unchanged.
    """

    env_id: str
    hyperparams: dict[str, Any]
    run: dict[str, Any]
    name: str = "agent"
    source: str = ""

    # ---------------------------------------------------------------- views
    @property
    def algo(self) -> str:
        return self.run["algo"]

    @property
    def family(self) -> str:
        return env_family(self.env_id)

    @property
    def off_policy(self) -> bool:
        return self.algo in OFF_POLICY

    @property
    def n_envs(self) -> int:
        return int(self.hyperparams.get("n_envs", 1))

    @property
    def n_timesteps(self) -> int:
        return _int_like(self.hyperparams["n_timesteps"], "n_timesteps")

    @property
    def seed(self) -> int:
        return int(self.run["seed"])

    @property
    def env_kwargs(self) -> dict[str, Any]:
        return copy.deepcopy(dict(self.hyperparams.get("env_kwargs") or {}))

    @property
    def residual(self) -> ResidualSpec | None:
        for name, kwargs in _wrappers(self.hyperparams.get("env_wrapper")):
            if name == RESIDUAL_WRAPPER:
                return ResidualSpec(str(kwargs["residual_to"]), float(kwargs["residual_scale"]))
        return None

    @property
    def normalize_kwargs(self) -> dict[str, Any] | None:
        """VecNormalize kwargs, or None without normalization (rl-zoo3's reading of
        ``normalize``: true, a mapping, or a ``dict(...)`` string; ``gamma`` of the algorithm)."""
        norm = self.hyperparams.get("normalize", False)
        if isinstance(norm, str):
            norm = parse_literal(norm, "normalize")
        if norm is False or norm is None:
            return None
        kwargs = {} if norm is True else dict(norm)
        if "gamma" in self.hyperparams:
            kwargs["gamma"] = self.hyperparams["gamma"]
        return kwargs

    def policy_kwargs(self) -> dict[str, Any]:
        """``policy_kwargs`` for SB3 (activation names resolved to torch classes)."""
        pk = self.hyperparams.get("policy_kwargs") or {}
        if isinstance(pk, str):
            pk = parse_literal(pk, "policy_kwargs")
        pk = copy.deepcopy(dict(pk))
        if "activation_fn" in pk:
            pk["activation_fn"] = activation_class(pk["activation_fn"], "policy_kwargs")
        return pk

    def algo_kwargs(self) -> dict[str, Any]:
        """The algorithm's constructor kwargs (without policy, env, seed, device, logging)."""
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise
        from stable_baselines3.common.utils import LinearSchedule

        out: dict[str, Any] = {}
        for key, value in self.hyperparams.items():
            if key in ZOO_KEYS:
                continue
            if key in SCHEDULE_KEYS and isinstance(value, str):
                value = LinearSchedule(float(value.partition("_")[2]), 0.0, 1.0)
            elif key == "train_freq" and isinstance(value, list):
                value = tuple(value)
            out[key] = copy.deepcopy(value)
        pk = self.policy_kwargs()
        if pk:
            out["policy_kwargs"] = pk
        noise = self.hyperparams.get("noise_type")
        if noise is not None:
            import numpy as np

            n = BY_ID[self.env_id].load_core()(1, self.env_kwargs).action_dim
            cls = NormalActionNoise if noise == "normal" else OrnsteinUhlenbeckActionNoise
            out["action_noise"] = cls(np.zeros(n), float(self.hyperparams["noise_std"]) * np.ones(n))
        return out

    def algo_class(self) -> type:
        return _import(ALGOS[self.algo])

    # ---------------------------------------------------------------- data
    def to_dict(self) -> dict[str, Any]:
        """The config as the YAML mapping it was read from (defaults filled in ``octarm``)."""
        return {self.env_id: copy.deepcopy(self.hyperparams), RUN_SECTION: copy.deepcopy(self.run)}

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=None)

    def differences(self, other: AgentConfig, ignore: Sequence[str] = ()) -> list[str]:
        """The dotted keys whose values differ between two configs (``ignore`` left out)."""
        a, b = _flatten(self.to_dict()), _flatten(other.to_dict())
        keys = sorted(set(a) | set(b))
        return [k for k in keys if a.get(k) != b.get(k)
                and not any(k == i or k.endswith("." + i) for i in ignore)]

    def changes(self, other: AgentConfig) -> dict[str, tuple[Any, Any]]:
        """``{key: (value here, value in other)}`` where the configs differ, keys spelled
        as ``--set`` takes them (``n_timesteps``, ``octarm.eval_freq``)."""
        a, b = _flatten(self.to_dict()), _flatten(other.to_dict())
        return {k.removeprefix(f"{self.env_id}."): (a.get(k), b.get(k))
                for k in self.differences(other)}


def _flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in data.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and v:
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _wrappers(value: Any) -> list[tuple[str, dict[str, Any]]]:
    """rl-zoo3's ``env_wrapper``: a name, ``{name: kwargs}``, or a list of those."""
    if value is None:
        return []
    items = value if isinstance(value, list) else [value]
    out = []
    for item in items:
        if isinstance(item, str):
            out.append((item, {}))
        elif isinstance(item, Mapping) and len(item) == 1:
            (name, kwargs), = item.items()
            out.append((str(name), dict(kwargs or {})))
        else:
            raise ValueError(f"env_wrapper: each entry must be a wrapper name or "
                             f"{{name: {{kwargs}}}}, got {item!r}")
    return out


def _check_residual(value: Any, family: str, where: str, source: str,
                    prefix: tuple[str, ...], lines: Lines | None) -> None:
    from octarm_gym.baselines.registry import BASELINES, baseline_tasks

    wrappers = _wrappers(value)
    for i, (name, kwargs) in enumerate(wrappers):
        if name != RESIDUAL_WRAPPER:
            raise ValueError(f"{where}.env_wrapper: unknown wrapper {name!r}; the allowed "
                             f"wrapper is {RESIDUAL_WRAPPER!r}")
        at = (str(i),) if isinstance(value, list) else ()
        validate(ResidualKwargs, kwargs, source, lines, prefix=(*prefix, "env_wrapper", *at, name))
        base = kwargs["residual_to"]
        usable = [b for b in BASELINES if family in baseline_tasks(b)]
        if base not in usable:
            raise ValueError(f"{where}.env_wrapper.{name}.residual_to: {base!r} is not a "
                             f"baseline of the {family!r} task; valid ones are {usable}")
    if len(wrappers) > 1:
        raise ValueError(f"{where}.env_wrapper: at most one residual wrapper, got {len(wrappers)}")


def _check_hyperparams(hp: dict[str, Any], algo: str, family: str, source: str,
                       env_id: str, lines: Lines | None = None) -> None:
    where = f"{source}: {env_id}"
    validate(hyperparams_schema(algo), hp, source, lines, prefix=(env_id,))
    # rl-zoo3's "dict(...)" strings, parsed, then checked as the mappings they stand for
    for key, schema in (("normalize", NormalizeKwargs), ("policy_kwargs", policy_kwargs_schema(algo))):
        value = hp.get(key)
        if isinstance(value, str):
            value = parse_literal(value, f"{where}.{key}")
            if not isinstance(value, Mapping):
                raise ValueError(f"{where}.{key} must be a mapping or a 'dict(...)' string, "
                                 f"got {hp[key]!r}")
        if isinstance(value, Mapping):
            validate(schema, value, source, lines, prefix=(env_id, key))
    _check_residual(hp.get("env_wrapper"), family, where, source, (env_id,), lines)


def parse_agent_config(data: Any, source: str = "agent config", name: str = "agent",
                       lines: Lines | None = None) -> AgentConfig:
    """Validate a parsed YAML mapping (``lines``: of its keys in ``source``, for the errors);
    see the module docstring for the format."""
    if not isinstance(data, Mapping):
        raise ValueError(f"{source}: expected a mapping at the top level, got "
                         f"{type(data).__name__}")
    data = copy.deepcopy(dict(data))
    run = data.pop(RUN_SECTION, None)
    if run is None:
        raise ValueError(f"{source}: missing the {RUN_SECTION!r} block (with at least "
                         f"'algo', one of {list(ALGOS)})")
    if not isinstance(run, Mapping):
        raise ValueError(f"{source}: {RUN_SECTION} must be a mapping, got {run!r}")
    validate(RunSection, run, source, lines, prefix=(RUN_SECTION,))
    run = {**RUN_DEFAULTS, **run}  # as written (an int stays an int), defaults filled in
    env_ids = [k for k in data if k in ENV_FAMILIES]
    others = [k for k in data if k not in ENV_FAMILIES]
    if len(env_ids) != 1:
        raise ValueError(f"{source}: expected exactly one env id block (one of "
                         f"{list(ENV_FAMILIES)}), got {env_ids or 'none'}"
                         + (f"; unknown top-level key(s) {others}" if others else ""))
    if others:
        raise ValueError(f"{source}: unknown top-level key(s) {others}; allowed are one env "
                         f"id of {list(ENV_FAMILIES)} and {RUN_SECTION!r}")
    env_id = env_ids[0]
    hp = data[env_id]
    if not isinstance(hp, Mapping):
        raise ValueError(f"{source}: {env_id} must be a mapping of hyperparameters, got {hp!r}")
    hp = dict(hp)
    _check_hyperparams(hp, run["algo"], env_family(env_id), source, env_id, lines)
    return AgentConfig(env_id=env_id, hyperparams=hp, run=run, name=name, source=source)


# ------------------------------------------------------------------ files and overrides
def agent_config_names() -> list[str]:
    """The packaged configs (``configs/agents/*.yml``), by name."""
    folder = config_path("agents/__init__.py").parent
    return sorted(p.stem for p in folder.glob("*.yml"))


def _resolve(path_or_name: str | Path) -> Path:
    path = Path(path_or_name)
    if path.is_dir():
        if (path / "config.yml").is_file():  # a run directory
            return path / "config.yml"
        raise ValueError(f"{path} is a folder, not an agent config (nor a run directory with "
                         f"a config.yml)")
    if path.is_file():
        return path
    if path.suffix in ("", ".yml") and "/" not in str(path_or_name):
        try:
            return config_path(f"agents/{path.stem}.yml")
        except FileNotFoundError:
            pass
    raise ValueError(f"agent config {str(path_or_name)!r} not found (neither a file nor a "
                     f"packaged config; packaged ones are {agent_config_names()})")


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """``key=value`` settings on a parsed config mapping (values parsed as YAML).

    ``key`` is a hyperparameter of the env block (``n_timesteps``, ``env_kwargs.trajectory``,
    ``policy_kwargs.net_arch``) or ``octarm.<key>`` (``octarm.eval_freq``)."""
    data = copy.deepcopy(data)
    env_ids = [k for k in data if k in ENV_FAMILIES]
    for item in overrides:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set {item!r}: expected key=value")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ValueError(f"--set {item!r}: the value is not valid YAML ({exc})") from None
        if isinstance(value, str) and _NUMBER.fullmatch(value.strip()):
            value = float(value)  # YAML 1.1 reads 2e5 as a string
        parts = key.split(".")
        if parts[0] == RUN_SECTION:
            node = data.setdefault(RUN_SECTION, {})
            parts = parts[1:]
        elif len(env_ids) == 1:
            node = data[env_ids[0]]
        else:
            raise ValueError(f"--set {item!r}: the config has no single env id block")
        if not parts:
            raise ValueError(f"--set {item!r}: expected {RUN_SECTION}.<key>=value")
        for p in parts[:-1]:
            child = node.get(p)
            if isinstance(child, str) and p == "policy_kwargs":
                child = parse_literal(child, "policy_kwargs")
            if child is None:
                child = {}
            if not isinstance(child, dict):
                raise ValueError(f"--set {item!r}: {p} is not a mapping")
            node[p] = child
            node = child
        node[parts[-1]] = value
    return data


def agent_config_name(path_or_name: str | Path) -> str:
    """The name of an agent config: its file's stem, a run directory's name for the run's
    ``config.yml`` (ValueError as :func:`load_agent_config` if there is no such config)."""
    path = _resolve(path_or_name)
    return path.parent.name if path.name == "config.yml" else path.stem


def _override_keys(data: dict[str, Any], overrides: Sequence[str]) -> None:
    """A ValueError blaming ``--set`` for a key the config does not have (with the nearest
    valid key): the env block's keys, ``policy_kwargs.*``, ``normalize.*`` and
    ``octarm.*``. Keys inside ``env_kwargs`` are the env's to check."""
    run = data.get(RUN_SECTION)
    algo = run.get("algo") if isinstance(run, Mapping) else None
    env_ids = [k for k in data if k in ENV_FAMILIES]
    for item in overrides:
        key = item.partition("=")[0].strip()
        parts = key.split(".")
        if parts[0] == RUN_SECTION:
            path, allowed, where = parts[1:2], set(RUN_DEFAULTS), RUN_SECTION
        elif algo in ALGOS and len(env_ids) == 1:
            allowed = set(hyperparams_schema(algo).model_fields)
            path, where = parts[:1], env_ids[0]
            if len(parts) > 1 and parts[0] == "policy_kwargs":
                path, allowed = parts[1:2], set(policy_kwargs_schema(algo).model_fields)
                where = f"{env_ids[0]}.policy_kwargs"
            elif len(parts) > 1 and parts[0] == "normalize":
                path, allowed = parts[1:2], set(NORMALIZE_KEYS)
                where = f"{env_ids[0]}.normalize"
        else:
            continue  # the config's own error says what is wrong
        if path and path[0] not in allowed:
            near = difflib.get_close_matches(path[0], sorted(allowed), n=1)
            hint = f"did you mean {near[0]}?" if near else f"allowed keys are {sorted(allowed)}"
            raise ValueError(f"--set {key}: unknown key {path[0]!r} of {where}; {hint}")


def _parse_with_overrides(data: dict[str, Any], overrides: Sequence[str], source: str,
                          name: str) -> AgentConfig:
    """Validate ``data`` with ``overrides`` applied; an error only the overrides cause names
    the ``--set`` that causes it, not the file."""
    _override_keys(apply_overrides(data, overrides), overrides)
    try:
        return parse_agent_config(apply_overrides(data, overrides), source=source, name=name)
    except ValueError as exc:
        error = exc
    try:
        parse_agent_config(data, source=source, name=name)
    except ValueError:
        raise error from None  # the file is invalid by itself: its own error
    culprits = []
    for i in range(len(overrides)):
        try:
            parse_agent_config(apply_overrides(data, [*overrides[:i], *overrides[i + 1:]]),
                               source=source, name=name)
            culprits.append(overrides[i])
        except ValueError:
            continue
    text = str(error).removeprefix(f"{source}: ")
    raise ValueError(f"--set {' --set '.join(culprits or overrides)}: {text}") from None


def load_agent_config(path_or_name: str | Path, overrides: Sequence[str] = ()) -> AgentConfig:
    """Read, override (``key=value`` strings) and validate an agent config.

    ``path_or_name``: a YAML file, a packaged config's name (``ppo_tracking``), or a run
    directory (its ``config.yml``). Raises ValueError for a missing file, bad YAML (file,
    line and column) or an invalid config; an error the overrides cause names the ``--set``.
    """
    path = _resolve(path_or_name)
    try:
        data, lines = read_yaml(path)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f":{mark.line + 1}:{mark.column + 1}" if mark is not None else ""
        raise ValueError(f"{path}{at}: invalid YAML ({getattr(exc, 'problem', exc)})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping at the top level, got "
                         f"{type(data).__name__}")
    name = agent_config_name(path)
    if overrides:
        return _parse_with_overrides(data, list(overrides), str(path), name)
    return parse_agent_config(data, source=str(path), name=name, lines=lines)
