"""The agents trained for the rig against the baselines on the emulated rig (a benchmark).

    python benchmarks/rig_agents.py tracking_sines computed_torque_pd agents/zoo/ppo_residual_tracking_rig
    python benchmarks/rig_agents.py self_motion_dynamic zero agents/zoo/ppo_self_motion_dynamic_rig

Each policy (a baseline name, with the calibration's ``policy_defaults`` as ``octarm deploy``
applies them, or an agent directory) runs the leaderboard task's episodes of ``--seeds``
(default: the leaderboard's first 10 test seeds) for ``--seconds`` on
:func:`~octarm_gym.hardware.rig_env.make_rig_env` (lockstep, in-process, a hidden plant drawn
per seed). Prints one JSON line per policy: the task's metric (mean, min, max over the
episodes), the failures and their reasons.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from octarm_gym.apps.leaderboard.config import load_config
from octarm_gym.apps.leaderboard.policies import default_registry
from octarm_gym.evaluation.metrics import episode_metrics
from octarm_gym.evaluation.rollout import rollout
from octarm_gym.hardware.rig_env import make_rig_env


def make_policy(name: str, env: Any) -> Any:
    """A baseline (with the rig calibration's defaults) or an agent directory, for ``env``."""
    if Path(name).is_dir():
        from octarm_gym.agents.policy import load_policy

        return load_policy(name, env)
    from octarm_gym.baselines.registry import make_baseline
    from octarm_gym.hardware.calibration import load_calibration

    return make_baseline(name, env, **load_calibration().policy_overrides(name))


def measure(task: str, policy: str, seeds: list[int], seconds: float) -> dict[str, Any]:
    """``policy`` on the rig episodes of leaderboard task ``task``, one per seed."""
    lb = load_config(None, default_registry())
    tc = lb.tasks[task]
    values, failures = [], []
    for seed in seeds:
        env = make_rig_env(tc.env_id, seed, {**tc.kwargs, "episode_seconds": seconds})
        try:
            ro = rollout(env, make_policy(policy, env), seed)
        finally:
            env.close()
        m = episode_metrics(env.unwrapped.task, ro.infos, ro.rewards, ro.actions,
                            ro.control_dt, ro.action_scale, ro.terminated)
        values.append(float(m[tc.rank_by]))
        if ro.terminated:
            failures.append(f"seed {seed}: {ro.infos[-1].get('termination_reason')}")
    v = np.array(values)
    return {"task": task, "policy": policy, "metric": tc.rank_by, "mean": float(v.mean()),
            "min": float(v.min()), "max": float(v.max()), "episodes": len(seeds),
            "failures": len(failures), "reasons": failures}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", help="a leaderboard task the rig runs")
    parser.add_argument("policies", nargs="+", help="baseline names or agent directories")
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)))
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    for policy in args.policies:
        print(json.dumps(measure(args.task, policy, args.seeds, args.seconds)), flush=True)


if __name__ == "__main__":
    main()
