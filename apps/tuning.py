"""Hyperparameter search for ``octarm tune``: Optuna samples, each trial is one training.

The search space is a YAML file (``configs/tune/<algo>.yaml`` by default): config keys as
written for ``--set`` (``learning_rate``, ``policy_kwargs.net_arch``, ``octarm.x``), each
with a distribution::

    learning_rate: {type: float, low: 1.0e-5, high: 2.0e-3, log: true}
    n_epochs: {type: int, low: 1, high: 20}
    gamma: {type: categorical, choices: [0.95, 0.98, 0.99]}

A trial is one training of the config with the sampled values (:func:`~octarm_gym.apps.
training_job.train_job`, the code of ``octarm train``), scored by its final evaluation on
the leaderboard's episodes (``--metric``, default the mean return, its direction from the
leaderboard's metrics). Optuna's TPE sampler chooses the values; this module writes no
search algorithm of its own:

- ``process`` backend: an Optuna study asked for as many trials at a time as there are
  worker processes (ask-and-tell), each batch run on the process pool.
- ``ray`` backend: Ray Tune, with Ray Tune's ``OptunaSearch`` (the same sampler) and one
  Ray Tune trial per training.

Outputs (in the tuning's run folder, rewritten atomically after every trial, so Ctrl-C keeps
what finished): ``trials/trial_<k>/`` the run directories, ``trials.csv`` the trial table,
``best.yml`` the config with the best trial's values (``octarm train best.yml``),
``tune.json`` the search (space, metric, direction, sampler seed, best trial).
"""

from __future__ import annotations

import csv
import io
import logging
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import AfterValidator, ConfigDict, Field, RootModel, model_validator

from octarm_gym.files import atomic_write_text, to_jsonable, write_json
from octarm_gym.schema import Lines, Schema, read_yaml, validate

__all__ = ["Param", "SearchSpace", "load_space", "TrialRecord", "TuneOutputs", "OPTUNA_INSTALL",
           "require_optuna", "run_process_study", "run_ray_study", "trial_dir_name"]

log = logging.getLogger(__name__)

OPTUNA_INSTALL = "pip install 'octarm-gym[train]'"
TYPES = ("float", "int", "categorical")
TRIALS_DIR = "trials"


def require_optuna() -> Any:
    """The optuna module; ValueError saying how to install it."""
    try:
        import optuna
    except ImportError:
        raise ValueError(f"octarm tune needs Optuna, which is not installed: "
                         f"{OPTUNA_INSTALL}") from None
    return optuna


def trial_dir_name(number: int) -> str:
    return f"trial_{number:04d}"


# ------------------------------------------------------------------ the search space
def is_scalar(v: Any) -> bool:
    return v is None or isinstance(v, (bool, int, float, str))


def yaml_text(v: Any) -> str:
    return yaml.safe_dump(v, default_flow_style=True, width=10_000).strip().removesuffix("...")\
        .strip()


@dataclass(frozen=True)
class Param:
    """One searched config key and its distribution."""

    key: str
    type: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    step: float | None = None
    choices: tuple[Any, ...] = ()

    def distribution(self) -> Any:
        """The Optuna distribution (categorical choices that are not scalars as YAML text)."""
        optuna = require_optuna()
        d = optuna.distributions
        if self.type == "float":
            return d.FloatDistribution(self.low, self.high, log=self.log, step=self.step)
        if self.type == "int":
            return d.IntDistribution(int(self.low), int(self.high), log=self.log,
                                     step=int(self.step or 1))
        return d.CategoricalDistribution([c if is_scalar(c) else yaml_text(c) for c in self.choices])

    def value(self, sampled: Any) -> Any:
        """The config value of a sampled one (YAML text of a non-scalar choice parsed)."""
        if self.type == "categorical":
            for c in self.choices:
                if not is_scalar(c) and yaml_text(c) == sampled:
                    return c
        if self.type == "int":
            return int(sampled)
        return sampled

    def examples(self) -> list[Any]:
        """Values that cover the distribution (checked before the search starts)."""
        if self.type == "categorical":
            return list(self.choices)
        return [int(self.low) if self.type == "int" else self.low,
                int(self.high) if self.type == "int" else self.high]


@dataclass(frozen=True)
class SearchSpace:
    params: tuple[Param, ...]
    source: str = ""

    def distributions(self) -> dict[str, Any]:
        return {p.key: p.distribution() for p in self.params}

    def overrides(self, sampled: Mapping[str, Any]) -> list[str]:
        """``key=value`` overrides (for :func:`~octarm_gym.agents.config.load_agent_config`)
        of sampled values."""
        return [f"{p.key}={yaml_text(p.value(sampled[p.key]))}" for p in self.params]

    def values(self, sampled: Mapping[str, Any]) -> dict[str, Any]:
        return {p.key: p.value(sampled[p.key]) for p in self.params}

    def to_dict(self) -> dict[str, Any]:
        out = {}
        for p in self.params:
            d: dict[str, Any] = {"type": p.type}
            if p.type == "categorical":
                d["choices"] = list(p.choices)
            else:
                d.update(low=p.low, high=p.high, log=p.log)
                if p.step is not None:
                    d["step"] = p.step
            out[p.key] = d
        return out


KEY = re.compile(r"[A-Za-z_][\w]*(\.[A-Za-z_]\w*)*")
KIND_KEYS = {"categorical": ("type", "choices"), "float": ("type", "low", "high", "log", "step"),
             "int": ("type", "low", "high", "log", "step")}


def _config_key(key: str) -> str:
    if not KEY.fullmatch(key):
        raise ValueError(f"{key!r} is not a config key (e.g. learning_rate, "
                         f"policy_kwargs.net_arch, octarm.seed)")
    return key


class Distribution(Schema):
    """The distribution of one searched config key."""

    type: Literal["float", "int", "categorical"]
    """``float`` and ``int``: between ``low`` and ``high``; ``categorical``: one of ``choices``"""
    low: float | None = Field(None, allow_inf_nan=False)
    high: float | None = Field(None, allow_inf_nan=False)
    log: bool = False
    """sample on a log scale (``low > 0``)"""
    step: float | None = Field(None, allow_inf_nan=False, gt=0)
    """the grid of the values (not with ``log``)"""
    choices: list[Any] | None = None

    @model_validator(mode="before")
    @classmethod
    def _kind_and_keys(cls, spec: Any) -> Any:
        if not isinstance(spec, Mapping):
            raise ValueError(f"expected a mapping with 'type' ({list(TYPES)}), got {spec!r}")
        kind = spec.get("type")
        if kind not in TYPES:
            raise ValueError(f"type must be one of {list(TYPES)}, got {kind!r}")
        if kind == "categorical" and not (isinstance(spec.get("choices"), list)
                                          and spec["choices"]):
            raise ValueError("choices must be a non-empty list")
        unknown = sorted(set(spec) - set(KIND_KEYS[kind]))
        if unknown:
            raise ValueError(f"unknown key(s) {unknown}; allowed keys are "
                             f"{sorted(KIND_KEYS[kind])}")
        return spec

    @model_validator(mode="after")
    def _range(self) -> Distribution:
        if self.type == "categorical":
            return self
        low, high = self.low, self.high
        if low is None or high is None:
            raise ValueError("low and high must be finite numbers")
        if not low < high:
            raise ValueError(f"low ({low:g}) must be below high ({high:g})")
        if self.log and low <= 0:
            raise ValueError(f"a log scale needs low > 0, got {low:g}")
        if self.step is not None and self.log:
            raise ValueError(f"step must be > 0 and without log, got {self.step!r}")
        if self.type == "int" and (low != int(low) or high != int(high)):
            raise ValueError("an int distribution needs integer low and high")
        return self


class SpaceSchema(RootModel[dict[Annotated[str, AfterValidator(_config_key)], Distribution]]):
    """A search space: config keys as written for ``--set``, each with its distribution."""

    model_config = ConfigDict(strict=True)

    @model_validator(mode="before")
    @classmethod
    def _not_empty(cls, data: Any) -> Any:
        if not isinstance(data, Mapping) or not data:
            raise ValueError("expected a mapping of config keys to distributions")
        return data


def parse_space(data: Any, source: str = "search space", lines: Lines | None = None
                ) -> SearchSpace:
    """A validated :class:`SearchSpace` from a parsed YAML mapping (ValueError naming the
    file, line and key, and what is allowed)."""
    space = validate(SpaceSchema, data, source, lines)
    params = []
    for key, d in space.root.items():
        if d.type == "categorical":
            params.append(Param(key, d.type, choices=tuple(d.choices or ())))
        else:
            params.append(Param(key, d.type, d.low, d.high, d.log, d.step))
    return SearchSpace(tuple(params), source)


def load_space(path_or_algo: str | Path) -> SearchSpace:
    """A search space from a YAML file, or the packaged one of an algorithm
    (``configs/tune/<algo>.yaml``)."""
    from octarm_gym.config import config_path

    path = Path(path_or_algo)
    if not path.is_file():
        if path.exists():
            raise ValueError(f"--space {path}: not a file")
        try:
            path = config_path(f"tune/{path_or_algo}.yaml")
        except FileNotFoundError:
            raise ValueError(f"--space {path_or_algo}: no such file, nor a packaged search "
                             f"space (configs/tune/ has {packaged_spaces()})") from None
    data, lines = read_yaml(path)  # YAML errors name the file, line and column
    return parse_space(data, str(path), lines)


def packaged_spaces() -> list[str]:
    from octarm_gym.config import config_path

    try:
        folder = config_path("tune/__init__.py").parent
    except FileNotFoundError:  # pragma: no cover
        return []
    return sorted(p.stem for p in folder.glob("*.yaml"))


# ------------------------------------------------------------------ trials and outputs
@dataclass
class TrialRecord:
    """One trial: its number, sampled values, and the training's record (``run_record``)."""

    number: int
    params: dict[str, Any]
    record: dict[str, Any]
    objective: float | None = None

    @property
    def ok(self) -> bool:
        return self.objective is not None


def objective_of(record: Mapping[str, Any], metric: str) -> float | None:
    """The trial's score: ``metric`` of its final evaluation, None if it failed or has none."""
    if record.get("status") != "finished":
        return None
    v = (record.get("final_evaluation") or {}).get(metric)
    if v is None or not math.isfinite(float(v)):
        return None
    return float(v)


@dataclass
class TuneOutputs:
    """Writes the trial table, ``best.yml`` and ``tune.json`` of a tuning into ``folder``."""

    folder: Path
    space: SearchSpace
    metric: str
    higher_is_better: bool
    trials: int
    sampler_seed: int
    make_config: Callable[[dict[str, Any]], Any]  # sampled values -> the trial's AgentConfig
    base: Any  # the AgentConfig before the search
    backend: str = "process"
    records: dict[int, TrialRecord] = field(default_factory=dict)

    def best(self) -> TrialRecord | None:
        ok = [r for r in self.records.values() if r.ok]
        if not ok:
            return None
        sign = -1.0 if self.higher_is_better else 1.0
        return min(ok, key=lambda r: (sign * r.objective, r.number))

    def add(self, rec: TrialRecord) -> None:
        self.records[rec.number] = rec
        self.write()

    def table(self) -> str:
        keys = [p.key for p in self.space.params]
        metrics: list[str] = []
        for r in self.records.values():
            for k in r.record.get("final_evaluation") or {}:
                if k not in metrics:
                    metrics.append(k)
        best = self.best()
        cols = ["trial", "status", "best", "objective", *keys, "steps", "wall_seconds",
                *metrics, "run_dir", "error"]
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
        w.writeheader()
        for n in sorted(self.records):
            r = self.records[n]
            ev = r.record.get("final_evaluation") or {}
            row = {"trial": n, "status": r.record.get("status"),
                   "best": best is not None and best.number == n, "objective": r.objective,
                   **{k: (yaml_text(v) if not is_scalar(v) else v) for k, v in r.params.items()},
                   "steps": r.record.get("steps"), "wall_seconds": r.record.get("wall_seconds"),
                   **{k: ev.get(k) for k in metrics},
                   "run_dir": f"{TRIALS_DIR}/{trial_dir_name(n)}", "error": r.record.get("error")}
            w.writerow({k: ("" if v is None else v) for k, v in to_jsonable(row).items()})
        return buf.getvalue()

    def write(self) -> None:
        atomic_write_text(self.folder / "trials.csv", self.table())
        best = self.best()
        if best is not None:
            cfg = self.make_config(best.params)
            head = (f"# octarm tune: the best of {len(self.records)} trial(s) of "
                    f"{self.base.source or self.base.name} by {self.metric} "
                    f"({'higher' if self.higher_is_better else 'lower'} is better): trial "
                    f"{best.number}, {self.metric} {best.objective:.6g}\n"
                    f"# searched: {', '.join(f'{k}={yaml_text(v)}' for k, v in best.params.items())}"
                    f"\n# train it: octarm train {self.folder / 'best.yml'}\n")
            atomic_write_text(self.folder / "best.yml", head + cfg.to_yaml())
        write_json(self.folder / "tune.json", {
            "config": self.base.name, "source": self.base.source, "metric": self.metric,
            "direction": "maximize" if self.higher_is_better else "minimize",
            "trials_planned": self.trials, "trials_done": len(self.records),
            "sampler": "optuna TPESampler", "sampler_seed": self.sampler_seed,
            "backend": self.backend, "space": self.space.to_dict(),
            "best": None if best is None else {"trial": best.number, "objective": best.objective,
                                               "params": best.params}})


# ------------------------------------------------------------------ the two drivers
def run_process_study(backend: Any, space: SearchSpace, n_trials: int, higher_is_better: bool,
                      seed: int, run_trial: Callable[[Any], Any],
                      make_job: Callable[[int, dict[str, Any]], Any],
                      on_trial: Callable[[int, dict[str, Any], dict[str, Any] | None, str | None],
                                         float | None]) -> bool:
    """Optuna ask-and-tell, ``backend.slots`` trials at a time on ``backend``.

    ``make_job(number, values)``: the job of a trial; ``on_trial(number, values, record,
    why)``: records a finished trial and returns its objective (None: failed). Returns
    whether every trial ran (False: a training was interrupted)."""
    import contextlib

    optuna = require_optuna()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(
        direction="maximize" if higher_is_better else "minimize",
        sampler=optuna.samplers.TPESampler(seed=seed))
    dists = space.distributions()
    asked = 0
    while asked < n_trials:
        batch = [study.ask(dists) for _ in range(min(backend.slots, n_trials - asked))]
        asked += len(batch)
        values = [space.values(t.params) for t in batch]
        jobs = [make_job(t.number, v) for t, v in zip(batch, values)]
        told = set()
        with contextlib.closing(backend.map(run_trial, jobs)) as outcomes:
            for i, rec, why in outcomes:
                value = on_trial(batch[i].number, values[i], rec, why)
                state = optuna.trial.TrialState.COMPLETE if value is not None else \
                    optuna.trial.TrialState.FAIL
                study.tell(batch[i], value, state=state)
                told.add(i)
                if rec is not None and rec.get("status") == "interrupted":
                    return False
    return True


TRIAL_KEY = "octarm_trial"  # the trial's number, added to Ray Tune's config


def _ray_trainable(config: dict[str, Any], make_job: Callable[[int, dict[str, Any]], Any],
                   run_trial: Callable[[Any], Any], metric: str) -> None:
    """A Ray Tune function trainable: one training, reported once (its record as JSON)."""
    import json

    from ray import tune

    number = int(config[TRIAL_KEY])
    rec = run_trial(make_job(number, config))
    value = objective_of(rec, metric)
    if value is None:
        raise RuntimeError(f"trial {number}: {rec.get('status')}"
                           + (f" ({rec['error']})" if rec.get("error") else "")
                           + ("" if rec.get("final_evaluation") else ", no final evaluation"))
    tune.report({"objective": value, "record": json.dumps(to_jsonable(rec))})


def run_ray_study(backend: Any, space: SearchSpace, n_trials: int, higher_is_better: bool,
                  seed: int, run_trial: Callable[[Any], Any],
                  make_job: Callable[[int, dict[str, Any]], Any],
                  on_trial: Callable[[int, dict[str, Any], dict[str, Any] | None, str | None],
                                     float | None],
                  storage: Path, metric: str) -> bool:
    """Ray Tune with ``OptunaSearch`` (TPE, ``seed``), at most ``backend.slots`` trials at
    once, one CPU each; Ray Tune's own files in ``storage``. Arguments as
    :func:`run_process_study` (the trial's values arrive as Ray Tune's config)."""
    import json

    optuna = require_optuna()
    from ray import tune
    from ray.tune.search.optuna import OptunaSearch

    backend.start()
    by_key = {p.key: p for p in space.params}

    def values(config: Mapping[str, Any]) -> dict[str, Any]:
        return {k: p.value(config[k]) for k, p in by_key.items() if k in config}

    def job(number: int, config: dict[str, Any]) -> Any:
        return make_job(number, values(config))

    class Numbered(OptunaSearch):
        """OptunaSearch, numbering its suggestions 0, 1, ... (the trials' run folders)."""

        count = 0

        def suggest(self, trial_id: str) -> Any:
            config = super().suggest(trial_id)
            if isinstance(config, dict):
                config = {**config, TRIAL_KEY: Numbered.count}
                Numbered.count += 1
            return config

    class Record(tune.Callback):
        def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            res = trial.last_result or {}
            if "record" in res:
                on_trial(int(trial.config[TRIAL_KEY]), values(trial.config),
                         json.loads(res["record"]), None)

        def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            on_trial(int(trial.config.get(TRIAL_KEY, -1)), values(trial.config), None,
                     _error_line(trial))

    search = Numbered(space=space.distributions(), metric="objective",
                      mode="max" if higher_is_better else "min",
                      sampler=optuna.samplers.TPESampler(seed=seed))
    trainable = tune.with_resources(
        tune.with_parameters(_ray_trainable, make_job=job, run_trial=run_trial, metric=metric),
        {"cpu": 1})
    tuner = tune.Tuner(
        trainable,
        tune_config=tune.TuneConfig(search_alg=search, num_samples=n_trials,
                                    max_concurrent_trials=backend.slots),
        run_config=tune.RunConfig(name="ray_tune", storage_path=str(storage), verbose=0,
                                  callbacks=[Record()],
                                  failure_config=tune.FailureConfig(max_failures=0)))
    tuner.fit()
    return True


def _error_line(trial: Any) -> str:
    """A failed Ray Tune trial's reason, one line."""
    text = ""
    path = getattr(trial, "error_file", None)
    try:
        if path:
            text = Path(path).read_text()
    except OSError:
        text = ""
    lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    last = next((ln for ln in reversed(lines) if "Error" in ln or "Exception" in ln),
                lines[-1] if lines else "the trial failed")
    return " ".join(last.split())[:500]


def top_rows(records: Sequence[TrialRecord], higher_is_better: bool, k: int = 5) -> list[TrialRecord]:
    """The ``k`` best trials, best first."""
    sign = -1.0 if higher_is_better else 1.0
    return sorted((r for r in records if r.ok), key=lambda r: (sign * r.objective, r.number))[:k]
