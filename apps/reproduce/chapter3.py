"""Thesis Chapter 3 re-run: PD vs sliding-mode configuration-space control.

Every (scenario, controller) pair of ``configs/reproduce/chapter3.yaml`` is one closed-loop
episode of ``OctArm/ConfigTracking-v0`` at the thesis's 1 kHz loop rate: the controller is a
baseline policy (:mod:`octarm_gym.baselines`) that sees only the observation and the nominal
model, exactly as on the leaderboard; the plant is either the nominal model ("exact model
knowledge") or the nominal model with masses and stiffnesses scaled by 1.2 ("model
mismatch", the ``plant_scale`` env option).

Figures (PNG, in ``out_dir``), ``<scenario>`` in ``sim_exact``, ``sim_mismatch`` (trajectory
(3.24)) and ``exp_exact``, ``exp_mismatch`` (the experiment trajectory (3.25), simulated):

- ``fig3_1_pd_errors_<sim>``, ``fig3_2_pd_control_<sim>``: thesis Figures 3.1, 3.2 (PD);
- ``fig3_3_smc_errors_<sim>``, ``fig3_4_smc_control_<sim>``: Figures 3.3, 3.4 (sliding mode);
- ``fig3_6_pd_errors_<exp>``, ``fig3_7_pd_control_<exp>``, ``fig3_10_smc_errors_<exp>``,
  ``fig3_11_smc_control_<exp>``: the configuration-space counterparts of Figures 3.6-3.13;
- ``fig3_compare_errors_<scenario>``: ``|e|`` of every controller of the config (also the
  sliding mode with a boundary layer and the printed form of (3.9)), log scale;
- ``fig3_summary_rms``: RMS error per DOF of every controller in every scenario.

The summary (returned, and written to ``summary.json`` by ``octarm reproduce``) holds per run
the RMS and final errors per DOF, the RMS control per DOF, the leaderboard's episode metrics
(:func:`octarm_gym.evaluation.metrics.episode_metrics`) and the policy's saturation rate,
and per scenario the comparison sliding mode vs PD.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import PositiveFloat

from octarm_gym.apps.reproduce.common import (
    PLANAR_DOF_LABELS,
    PLANAR_ERROR_UNITS,
    PLANAR_FORCE_UNITS,
    new_figure,
    plot_dof_grid,
    save_figure,
)
from octarm_gym.apps.reproduce.study import StudyBase
from octarm_gym.envs.config import MODELS
from octarm_gym.evaluation.rollout import Rollout, rollout
from octarm_gym.schema import Schema, load

log = logging.getLogger(__name__)

CONFIG = "reproduce/chapter3.yaml"
# thesis figure numbers (errors, control) per controller label and trajectory
THESIS_FIGURES = {
    ("pd", "thesis_sim"): ("3.1", "3.2"),
    ("smc", "thesis_sim"): ("3.3", "3.4"),
    ("pd", "thesis_exp"): ("3.6", "3.7"),
    ("smc", "thesis_exp"): ("3.10", "3.11"),
}
TRAJECTORY_EQ = {"thesis_sim": "(3.24)", "thesis_exp": "(3.25)"}
LABEL_TEXT = {
    "pd": "computed-torque PD",
    "smc": "sliding mode (3.9)",
    "smc_boundary_layer": "sliding mode, boundary layer",
    "smc_printed": "sliding mode, printed (3.9) form",
}

MODEL_TEXT = {"pcc": "PCC model", "appendix_d": "printed Appendix D model"}  # keys: MODELS

__all__ = ["run", "load_study", "run_case", "make_env", "count_episodes", "MODELS"]


# ---------------------------------------------------------------------------- config
class Scenario(Schema):
    """One scenario: the reference trajectory, the plant, the durations."""

    trajectory: str
    mismatch: bool
    """the plant scaled by ``mismatch_plant_scale`` (else the nominal model)"""
    seconds: PositiveFloat
    quick_seconds: PositiveFloat
    """the episode of ``--quick``"""


class Controller(Schema):
    """One controller: a baseline and its overrides of the baseline's YAML defaults."""

    baseline: str
    overrides: dict[str, Any] = {}


class Study(StudyBase):
    """``configs/reproduce/chapter3.yaml`` (the file's comments say what each key is)."""

    final_window: PositiveFloat
    mismatch_plant_scale: dict[str, PositiveFloat]
    scenarios: dict[str, Scenario]
    controllers: dict[str, Controller]


def load_study(path: str | Path = CONFIG) -> dict[str, Any]:
    """The study config (validated by :class:`Study`): scenarios, controllers, loop rate,
    mismatch."""
    return load(path, Study)[1]


def count_episodes(config: str | Path = CONFIG) -> int:
    """Episodes :func:`run` runs: every scenario x controller."""
    cfg = load_study(config)
    return len(cfg["scenarios"]) * len(cfg["controllers"])


def _scenario_text(cfg: dict[str, Any], sc: dict[str, Any]) -> str:
    if not sc["mismatch"]:
        return "exact model knowledge"
    scale = cfg["mismatch_plant_scale"]
    parts = ", ".join(f"{k} x{v:g}" for k, v in scale.items())
    pct = {round(100 * (v - 1)) for v in scale.values()}
    if len(pct) == 1:
        return (f"MODEL MISMATCH: plant masses and stiffnesses {pct.pop():+d} % "
                f"({parts})")
    return f"MODEL MISMATCH: plant {parts}"


# ---------------------------------------------------------------------------- running
def make_env(cfg: dict[str, Any], scenario: dict[str, Any], seconds: float) -> Any:
    """The tracking env of one scenario (Gymnasium id of the config, 1 kHz control; the env's
    ``model`` from ``cfg["model"]`` if set by :func:`run`)."""
    import gymnasium as gym  # the ids are registered on `import octarm_gym`

    kwargs: dict[str, Any] = {
        "trajectory": scenario["trajectory"],
        "control_hz": cfg["control_hz"],
        "episode_seconds": float(seconds),
    }
    if cfg.get("model", "pcc") != "pcc":  # the plant and the controllers' nominal model
        kwargs["model"] = cfg["model"]
    if scenario["mismatch"]:
        kwargs["plant_scale"] = dict(cfg["mismatch_plant_scale"])
    return gym.make(cfg["env_id"], **kwargs)


def _model_text(cfg: dict[str, Any]) -> str:
    return "" if cfg.get("model", "pcc") == "pcc" else f", {MODEL_TEXT[cfg['model']]}"


def _per_dof(values: np.ndarray) -> dict[str, float]:
    return {lab: float(v) for lab, v in zip(PLANAR_DOF_LABELS, values)}


def run_case(cfg: dict[str, Any], scenario: dict[str, Any], controller: dict[str, Any],
             seconds: float, env_factory: Callable[..., Any] = make_env
             ) -> tuple[Rollout, dict[str, Any]]:
    """One closed-loop episode and its numbers."""
    from octarm_gym.baselines import make_baseline
    from octarm_gym.evaluation.metrics import episode_metrics

    env = env_factory(cfg, scenario, seconds)
    try:
        policy = make_baseline(controller["baseline"], env, **controller.get("overrides", {}))
        ro = rollout(env, policy, seed=int(cfg["seed"]))
    finally:
        env.close()
    e = ro.stack("config_error")
    tau = ro.stack("tau")
    window = max(1, int(round(float(cfg["final_window"]) / ro.control_dt)))
    metrics = episode_metrics("tracking", ro.infos, ro.rewards, ro.actions, ro.control_dt,
                              ro.action_scale, ro.terminated)
    keep = ("rms_config_error", "max_config_error", "rms_length_error", "rms_curvature_error",
            "control_effort", "control_effort_normalized", "chattering", "saturation_rate",
            "failed", "failure_reason", "seconds", "steps")
    numbers = {
        "baseline": controller["baseline"],
        "overrides": dict(controller.get("overrides", {})),
        "trajectory": scenario["trajectory"],
        "plant_scale": dict(cfg["mismatch_plant_scale"]) if scenario["mismatch"] else None,
        "rms_error": _per_dof(np.sqrt(np.mean(e**2, axis=0))),
        "final_error": _per_dof(np.max(np.abs(e[-window:]), axis=0)),
        "initial_error": _per_dof(np.abs(e[0])),
        "rms_control": _per_dof(np.sqrt(np.mean(tau**2, axis=0))),
        "policy_saturation_rate": ro.policy_saturation_rate,
        "metrics": {k: metrics[k] for k in keep},
    }
    return ro, numbers


# ---------------------------------------------------------------------------- figures
def _case_figures(out_dir: Path, cfg: dict[str, Any], scenario_name: str,
                  scenario: dict[str, Any], label: str, ro: Rollout) -> list[str]:
    """The thesis's error and control figures of one run (only for ``pd`` and ``smc``)."""
    traj = scenario["trajectory"]
    nums = THESIS_FIGURES.get((label, traj))
    if nums is None:
        return []
    err_name, ctl_name = (f"fig{n.replace('.', '_')}_{label}_{kind}_{scenario_name}.png"
                          for n, kind in zip(nums, ("errors", "control")))
    head = (f"{LABEL_TEXT.get(label, label)}, trajectory {TRAJECTORY_EQ.get(traj, traj)}, "
            f"{cfg['control_hz']:g} Hz control{_model_text(cfg)}")
    cond = _scenario_text(cfg, scenario)
    if ro.terminated:
        cond += (f"; episode TERMINATED at t = {ro.t[-1]:.3f} s "
                 f"({ro.infos[-1].get('termination_reason')})")
    plot_dof_grid(out_dir / err_name, ro.t, {"e = q_d - q": ro.stack("config_error")},
                  f"Fig. {nums[0]} re-run: C-space {head}: tracking errors\n{cond}", "e",
                  units=PLANAR_ERROR_UNITS)
    plot_dof_grid(out_dir / ctl_name, ro.t, {"tau": ro.stack("tau")},
                  f"Fig. {nums[1]} re-run: C-space {head}: control signals\n{cond}", "tau",
                  units=PLANAR_FORCE_UNITS)
    return [err_name, ctl_name]


def _comparison_figure(out_dir: Path, cfg: dict[str, Any], scenario_name: str,
                       scenario: dict[str, Any], rollouts: dict[str, Rollout]) -> str:
    """``|e|`` per DOF of every controller of one scenario, log scale."""
    name = f"fig3_compare_errors_{scenario_name}.png"
    traj = scenario["trajectory"]
    series = {}
    for lab, ro in rollouts.items():
        text = LABEL_TEXT.get(lab, lab)
        if ro.terminated:
            text += f" (terminated at {ro.t[-1]:.2f} s)"
        series[text] = (ro.t, np.maximum(np.abs(ro.stack("config_error")), 1e-8))
    path = out_dir / name
    plot_dof_grid(path, next(iter(rollouts.values())).t, series,
                  f"Chapter 3 re-run: |tracking error| of every controller, trajectory "
                  f"{TRAJECTORY_EQ.get(traj, traj)}, {cfg['control_hz']:g} Hz control"
                  f"{_model_text(cfg)}\n"
                  f"{_scenario_text(cfg, scenario)}", "|e|", units=PLANAR_ERROR_UNITS,
                  yscale="log")
    return name


def _summary_figure(out_dir: Path, cfg: dict[str, Any], runs: dict[str, dict[str, Any]]
                    ) -> str:
    scen = list(runs)
    labels = list(cfg["controllers"])
    ncols = 2
    nrows = int(math.ceil(len(scen) / ncols))
    fig, axes = new_figure(nrows, ncols, figsize=(12.0, 3.4 * nrows + 0.6), sharex=False)
    x = np.arange(len(PLANAR_DOF_LABELS))
    width = 0.8 / max(1, len(labels))
    for k, sname in enumerate(scen):
        ax = axes[k // ncols, k % ncols]
        for j, label in enumerate(labels):
            rms = [runs[sname][label]["rms_error"][d] for d in PLANAR_DOF_LABELS]
            ax.bar(x + (j - (len(labels) - 1) / 2) * width, np.maximum(rms, 1e-9), width,
                   label=LABEL_TEXT.get(label, label))
        sc = cfg["scenarios"][sname]
        ax.set_title(f"{sname}: trajectory {TRAJECTORY_EQ.get(sc['trajectory'], '')}, "
                     f"{'plant +20 % mass & stiffness' if sc['mismatch'] else 'exact model'}",
                     fontsize=9)
        ax.set_yscale("log")
        ax.set_xticks(x, [f"{d} [{u}]" for d, u in zip(PLANAR_DOF_LABELS, PLANAR_ERROR_UNITS)],
                      fontsize=8)
        ax.set_ylabel("RMS error")
        ax.grid(True, axis="y", alpha=0.3)
    for k in range(len(scen), nrows * ncols):
        axes[k // ncols, k % ncols].set_visible(False)
    axes[0, 0].legend(fontsize=7, loc="upper left")
    fig.suptitle(f"Chapter 3 re-run: RMS configuration errors at {cfg['control_hz']:g} Hz"
                 f"{_model_text(cfg)} (mismatch = plant masses and stiffnesses +20 %)",
                 fontsize=11)
    name = "fig3_summary_rms.png"
    save_figure(fig, out_dir / name)
    return name


def _compare(runs: dict[str, dict[str, Any]], smc: str, pd: str) -> dict[str, Any]:
    a, b = runs[smc], runs[pd]
    ratio = {d: (a["rms_error"][d] / b["rms_error"][d] if b["rms_error"][d] > 0 else None)
             for d in PLANAR_DOF_LABELS}
    better = [d for d in PLANAR_DOF_LABELS if a["rms_error"][d] < b["rms_error"][d]]
    am, bm = a["metrics"], b["metrics"]
    return {
        "rms_ratio": ratio,
        "better_dofs": better,
        "rms_length_error": [am["rms_length_error"], bm["rms_length_error"]],
        "rms_curvature_error": [am["rms_curvature_error"], bm["rms_curvature_error"]],
        "better_overall": bool(am["rms_length_error"] < bm["rms_length_error"]
                               and am["rms_curvature_error"] < bm["rms_curvature_error"]),
    }


# ---------------------------------------------------------------------------- entry point
def run(out_dir: Path, quick: bool = False, config: str | Path = CONFIG,
        env_factory: Callable[..., Any] = make_env,
        progress: Callable[[str], None] | None = None, model: str = "pcc") -> dict[str, Any]:
    """Run every scenario x controller of the study, write the figures, return the numbers.

    Args:
        out_dir: directory for the PNG figures (created).
        quick: the short durations (``quick_seconds``) of the config.
        config: the study config (path or packaged name).
        env_factory: ``(cfg, scenario, seconds) -> env``; the default makes the Gymnasium env.
        progress: called with ``"<scenario>/<controller>"`` after each episode.
        model: the plant and nominal model of every run, ``"pcc"`` (default) or
            ``"appendix_d"`` (the printed Appendix D model; trajectories (3.24), (3.25) keep
            ``|k| >= 0.8`` 1/m, inside its domain; a run that leaves it terminates, with the
            reason in the summary).
    """
    if model not in MODELS:
        raise ValueError(f"model must be one of {list(MODELS)}, got {model!r}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = {**load_study(config), "model": model}
    runs: dict[str, dict[str, Any]] = {}
    figures: list[str] = []
    for sname, sc in cfg["scenarios"].items():
        seconds = float(sc["quick_seconds"] if quick else sc["seconds"])
        runs[sname] = {}
        rollouts: dict[str, Rollout] = {}
        for label, ctl in cfg["controllers"].items():
            ro, numbers = run_case(cfg, sc, ctl, seconds, env_factory)
            runs[sname][label] = numbers
            m = numbers["metrics"]
            log.info("%s / %s: rms length %.3g m, curvature %.3g 1/m, saturation %.3f%s",
                     sname, label, m["rms_length_error"], m["rms_curvature_error"],
                     numbers["policy_saturation_rate"],
                     f", FAILED: {m['failure_reason']}" if m["failed"] else "")
            figures += _case_figures(out_dir, cfg, sname, sc, label, ro)
            rollouts[label] = ro
            if progress is not None:
                progress(f"{sname}/{label}")
        figures.append(_comparison_figure(out_dir, cfg, sname, sc, rollouts))
    figures.append(_summary_figure(out_dir, cfg, runs))
    comparison: dict[str, Any] = {}
    labels = list(cfg["controllers"])
    if "pd" in labels:
        for sname in runs:
            comparison[sname] = {f"{lab}_vs_pd": _compare(runs[sname], lab, "pd")
                                 for lab in labels if lab != "pd"}
    return {
        "quick": bool(quick),
        "model": model,
        "control_hz": cfg["control_hz"],
        "mismatch_plant_scale": dict(cfg["mismatch_plant_scale"]),
        "final_window_s": float(cfg["final_window"]),
        "runs": runs,
        "comparison": comparison,
        "figures": figures,
    }
