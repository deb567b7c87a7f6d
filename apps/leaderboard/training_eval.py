"""Evaluation during training with the leaderboard's episodes and metrics, on validation seeds.

:class:`LeaderboardEvaluator` is the evaluator ``octarm train`` injects into
:func:`octarm_gym.agents.train.train`: every ``eval_freq`` steps the current policy runs the
first ``eval_episodes`` episodes of the leaderboard's ``validation_seeds`` (never its test
``seeds``) of one leaderboard task and scenario (the config's
``octarm.eval_task`` / ``eval_scenario``) through the leaderboard's runner, and is scored
with its metrics and ranking (failure rate first, then the task's ``rank_by``). The
strongest baseline on the same episodes (computed once, cached in the run directory) is
logged beside it as ``ref_<metric>``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
from pathlib import Path
from typing import Any

from octarm_gym.apps.leaderboard.config import load_config
from octarm_gym.apps.leaderboard.policies import PolicyEntry, PolicyRegistry, default_registry
from octarm_gym.apps.leaderboard.runner import build_plan, default_workers, run_episodes
from octarm_gym.evaluation.metrics import METRICS
from octarm_gym.evaluation.ranking import summarize_results
from octarm_gym.files import write_json

__all__ = ["LeaderboardEvaluator", "choose_task"]

log = logging.getLogger(__name__)


def choose_task(agent_cfg: Any, lb_cfg: Any) -> str:
    """The config's ``eval_task``, checked to fit the agent's env; else the first
    leaderboard task that fits. ValueError naming the tasks otherwise."""
    from octarm_gym.agents.interface import env_interface, interface_mismatch
    from octarm_gym.agents.training_env import make_policy_env
    from octarm_gym.apps.leaderboard.user_policies import fitting_tasks

    env = make_policy_env(agent_cfg)
    try:
        interface = env_interface(env)
    finally:
        env.close()
    task = agent_cfg.run["eval_task"]
    if task is None:
        fits = fitting_tasks(interface, lb_cfg)
        if not fits:
            raise ValueError(f"octarm.eval_task: no leaderboard task fits the agent's env "
                             f"({agent_cfg.env_id}, control_dt {interface['control_dt']:g} s); "
                             f"tasks are {list(lb_cfg.tasks)} (octarm.eval_freq=0 trains "
                             f"without evaluation)")
        return fits[0]
    if task not in lb_cfg.tasks:
        raise ValueError(f"octarm.eval_task: unknown leaderboard task {task!r}; valid ones "
                         f"are {list(lb_cfg.tasks)}")
    import gymnasium as gym

    tc = lb_cfg.tasks[task]
    env = gym.make(tc.env_id, **{**tc.kwargs, "episode_seconds": lb_cfg.episode_seconds})
    try:
        why = interface_mismatch(interface, env)
    finally:
        env.close()
    if why is not None:
        raise ValueError(f"octarm.eval_task {task!r} does not fit the agent's env: {why} "
                         f"(set env_kwargs to the task's kwargs {tc.kwargs})")
    return task


def _scores(row: dict[str, Any], rank_by: str) -> dict[str, float]:
    m = row["metrics"]

    def mean(name: str) -> float:
        agg = m.get(name) or {}
        return math.nan if agg.get("mean") is None else float(agg["mean"])

    out = {"return": mean("return"), "failure_rate": mean("failure_rate")}
    out[rank_by] = mean(rank_by)
    return out


class LeaderboardEvaluator:
    """``evaluator(make_policy) -> Evaluation`` on one leaderboard (task, scenario).

    Args:
        agent_cfg: the agent's config (``octarm.eval_task``, ``eval_scenario``,
            ``eval_episodes``, ``eval_episode_seconds``).
        leaderboard_config: a leaderboard YAML (None: the packaged one).
        cache: a JSON file for the baselines' reference scores (reused when it matches).
        workers: processes for the baselines' reference episodes.
    """

    def __init__(self, agent_cfg: Any, leaderboard_config: str | Path | None = None,
                 cache: str | Path | None = None, workers: int | None = None) -> None:
        registry = default_registry()
        lb = load_config(leaderboard_config, registry)
        task = choose_task(agent_cfg, lb)
        scenario = agent_cfg.run["eval_scenario"]
        episodes = int(agent_cfg.run["eval_episodes"])
        if len(lb.validation_seeds) < episodes:
            raise ValueError(f"{lb.source}: octarm.eval_episodes={episodes} needs at least "
                             f"{episodes} validation_seeds, got {list(lb.validation_seeds)}")
        self.selection = lb.select(registry, tasks=[task], scenarios=[scenario],
                                   episodes=episodes, seeds=lb.validation_seeds,
                                   episode_seconds=agent_cfg.run["eval_episode_seconds"])
        self.task, self.scenario = task, scenario
        self.rank_by = self.selection.tasks[task].rank_by
        self.higher_is_better = METRICS[self.rank_by].higher_is_better
        self.family = agent_cfg.family
        self.reference_name: str | None = None
        self.reference: dict[str, float] = {}
        self._load_reference(registry, cache, workers)

    # ---------------------------------------------------------------- the baselines
    def _key(self) -> dict[str, Any]:
        s = self.selection
        return {"task": self.task, "scenario": self.scenario, "seeds": list(s.episode_seeds),
                "episode_seconds": s.episode_seconds}

    def _load_reference(self, registry: PolicyRegistry, cache: str | Path | None,
                        workers: int | None) -> None:
        if cache is not None and Path(cache).is_file():
            try:
                data = json.loads(Path(cache).read_text())
            except json.JSONDecodeError:
                data = {}
            if data.get("key") == self._key():
                self.reference_name, self.reference = data["policy"], data["scores"]
                return
        names = [e.name for e in registry if e.kind == "baseline"
                 and e.applies_to(self.family, self.task)]
        if not names:
            return
        sel = dataclasses.replace(self.selection, policies={n: self.selection.policies.get(n, {})
                                                            for n in names})
        plan = build_plan(sel, registry)
        log.info("reference: %d baseline episodes on %s/%s", len(plan.specs), self.task,
                 self.scenario)
        outcome = run_episodes(plan.specs, workers=workers or default_workers(), progress=False)
        rows = [r for r in summarize_results(plan, outcome.results) if r["rank"] is not None]
        if not rows:  # none ran, or every baseline raised
            return
        best = min(rows, key=lambda r: r["rank"])  # the leaderboard's own ranking
        self.reference_name = best["policy"]
        self.reference = _scores(best, self.rank_by)
        if cache is not None:
            write_json(cache, {"key": self._key(), "policy": self.reference_name,
                               "scores": self.reference})

    # ---------------------------------------------------------------- the agent
    def __call__(self, make_policy: Any) -> Any:
        from octarm_gym.agents.callbacks import Evaluation

        entry = PolicyEntry("agent", lambda env, **_: make_policy(env), tasks=(self.family,),
                            kind="trained")
        sel = dataclasses.replace(self.selection, policies={"agent": {}})
        plan = build_plan(sel, PolicyRegistry([entry]))
        outcome = run_episodes(plan.specs, workers=1, progress=False)
        rows = summarize_results(plan, outcome.results)
        scores = _scores(rows[0], self.rank_by) if rows else {}
        metrics = dict(scores)
        metrics.update({f"ref_{k}": v for k, v in self.reference.items()})
        value = scores.get(self.rank_by, math.nan)
        key = -value if self.higher_is_better else value
        rank = (scores.get("failure_rate", math.inf), key if math.isfinite(key) else math.inf)
        n = len(outcome.results)
        failed = sum(r.failed for r in outcome.results)
        raised = sum(r.errored for r in outcome.results)
        if raised:  # an agent that raises is never the best checkpoint
            rank = (math.inf, math.inf)
        ref = ""
        if self.reference_name is not None:
            ref = f" ({self.reference_name} {self.reference.get(self.rank_by, math.nan):.3g})"
        summary = (f"{self.rank_by} {value:.3g}{ref}, return {scores.get('return', math.nan):.4g},"
                   f" failed {failed}/{n}" + (f", raised {raised}/{n}" if raised else ""))
        return Evaluation(metrics, rank, summary)
