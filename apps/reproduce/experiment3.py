"""The thesis's own experiment (Section 3.4) on the emulated rig: PD against sliding mode.

Trajectory (3.25) at 1 kHz through the real deploy stack (:func:`~octarm_gym.hardware.rig_env.
make_rig_env`: OctArmEnv, its sensing, the allocation to the 9 regulator voltages, the safety
supervisor and a lockstep in-process link to the emulator), against a hidden plant drawn from
a fixed seed (``configs/reproduce/experiment3.yaml``). The controllers are the baselines with
the thesis's gains, built on the nominal model, with the rig calibration's ``policy_defaults``
as ``octarm deploy`` applies them.

The thesis's claims (Section 3.4, Figures 3.6-3.13) are judged from the numbers
(:func:`verdicts`), for each pair of ``compare`` (a sliding mode against a PD):

1. *converges slightly faster*: the convergence time (the last time any DOF's ``|e_i|`` is
   above ``converge_band`` times the largest ``|e_i|`` of every run) is shorter, and at least
   ``final_window`` before the end of the sliding mode's run;
2. *oscillates less*: the RMS length and curvature errors over the last ``final_window`` s
   are both lower;
3. *significantly lower control voltages*: the RMS voltage about the bias voltage (the part
   the controller commands; the bias holds the rest shape for both) is at least
   ``significant_fraction`` lower on every section.

A sliding mode the supervisor stops fails every claim; a PD stopped early is compared over
what it ran (and has not converged). Figures: per controller the per-section
length and curvature tracking, the errors (Figs 3.6, 3.10) and the voltages of the base, mid
and tip actuators (Figs 3.7-3.9, 3.11-3.13).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import NonNegativeInt, PositiveFloat, model_validator

from octarm_gym.apps.reproduce.chapter3 import Controller
from octarm_gym.apps.reproduce.common import (
    PLANAR_DOF_LABELS,
    PLANAR_ERROR_UNITS,
    new_figure,
    plot_dof_grid,
    save_figure,
)
from octarm_gym.apps.reproduce.study import StudyBase
from octarm_gym.config import load_yaml
from octarm_gym.evaluation.rollout import Rollout, rollout
from octarm_gym.schema import load

log = logging.getLogger(__name__)

CONFIG = "reproduce/experiment3.yaml"
SECTIONS = ("base", "mid", "tip")
CLAIMS = ("converges_faster", "oscillates_less", "lower_voltages")
# thesis figure numbers (errors, base/mid/tip voltages) per controller label
FIGURES = {"pd": ("3.6", "3.7-3.9"), "smc": ("3.10", "3.11-3.13")}
TEXT = {"pd": "C-space PD controller", "smc": "C-space sliding-mode controller",
        "smc_sgn": "C-space sliding mode, sgn(r) law",
        "pd_lag_comp": "C-space PD controller, pressure lag compensated",
        "smc_lag_comp": "C-space sliding mode, pressure lag compensated"}

__all__ = ["run", "load_study", "count_episodes", "run_controller", "section_numbers",
           "verdicts", "CLAIMS", "SECTIONS"]


class Study(StudyBase):
    """``configs/reproduce/experiment3.yaml`` (the file's comments say what each key is)."""

    trajectory: str
    hidden_seed: NonNegativeInt
    seconds: PositiveFloat
    quick_seconds: PositiveFloat
    final_window: PositiveFloat
    converge_band: PositiveFloat
    significant_fraction: PositiveFloat
    controllers: dict[str, Controller]
    compare: dict[str, str]
    """sliding-mode label -> the PD label its claims are judged against"""

    @model_validator(mode="after")
    def _compared(self) -> Study:
        bad = sorted({a for pair in self.compare.items() for a in pair} - set(self.controllers))
        if bad:
            raise ValueError(f"compare names {bad}, not controllers of the study")
        return self


def load_study(path: str | Path = CONFIG) -> dict[str, Any]:
    """The study config (validated by :class:`Study`)."""
    return load(path, Study)[1]


def count_episodes(config: str | Path = CONFIG) -> int:
    return len(load_study(config)["controllers"])


def make_env(cfg: dict[str, Any], seconds: float) -> Any:
    """The rig env of the experiment: (3.25) at ``control_hz``, the fixed hidden plant."""
    from octarm_gym.hardware.rig_env import make_rig_env

    return make_rig_env(cfg["env_id"], seed=int(cfg["seed"]),
                        env_kwargs={"trajectory": cfg["trajectory"],
                                    "control_hz": int(cfg["control_hz"]),
                                    "episode_seconds": float(seconds)},
                        hidden={"seed": int(cfg["hidden_seed"])})


def run_controller(cfg: dict[str, Any], controller: dict[str, Any], seconds: float,
                   env_factory: Callable[..., Any] = make_env) -> tuple[Rollout, dict[str, Any]]:
    """One episode on the rig: the rollout and its series (time, q, q_d, e, voltages)."""
    from octarm_gym.baselines import make_baseline

    env = env_factory(cfg, seconds)
    try:
        u = env.unwrapped
        overrides = u.cal.policy_overrides(controller["baseline"],
                                           controller.get("overrides") or {})
        policy = make_baseline(controller["baseline"], env, **overrides)
        ro = rollout(env, policy, seed=int(cfg["seed"]))
        bias = np.asarray(_bias_voltages(u), float)
        slices = u.obs_slices
    finally:
        env.close()
    obs = ro.obs[1:]
    series = {"t": ro.t, "q": obs[:, slices["q"]], "q_d": obs[:, slices["q_d"]],
              "e": ro.stack("config_error"), "v": ro.stack("voltages"), "bias": bias,
              "failed": bool(ro.terminated),
              "reason": ro.infos[-1].get("termination_reason") if ro.terminated else None,
              "overrides": overrides}
    return ro, series


def _bias_voltages(u: Any) -> np.ndarray:
    """The regulator voltages of the bias pressure (the rest shape) on the rig's calibration."""
    from octarm_gym.hardware.actuation import ActuationChain

    block = load_yaml("tasks/common.yaml")["pneumatic"]
    return ActuationChain(u.cal, u.nominal_params, block).bias_voltages


def section_numbers(series: dict[str, Any], final_window: float) -> dict[str, Any]:
    """Per section: RMS length/curvature error (whole run and final window), RMS voltage
    (absolute and about the bias) of its three regulators."""
    t, e, v = series["t"], np.asarray(series["e"]), np.asarray(series["v"])
    tail = t >= (t[-1] - final_window) if t.size else np.zeros(0, bool)
    dv = v - series["bias"]
    out: dict[str, Any] = {}
    for i, name in enumerate(SECTIONS):
        chans = slice(3 * i, 3 * i + 3)
        out[name] = {
            "rms_length_error": _rms(e[:, 2 * i]), "rms_curvature_error": _rms(e[:, 2 * i + 1]),
            "final_rms_length_error": _rms(e[tail, 2 * i]),
            "final_rms_curvature_error": _rms(e[tail, 2 * i + 1]),
            "rms_voltage": _rms(v[:, chans]), "rms_voltage_about_bias": _rms(dv[:, chans]),
        }
    return out


def _rms(x: np.ndarray) -> float:
    x = np.asarray(x, float)
    return float(np.sqrt(np.mean(x ** 2))) if x.size else float("nan")


def convergence_time(t: np.ndarray, e: np.ndarray, scale: np.ndarray, band: float) -> float:
    """The last time any ``|e_i| > band * scale_i`` (0 if never)."""
    over = np.any(np.abs(e) > band * scale, axis=1)
    return float(t[np.flatnonzero(over)[-1]]) if over.any() else 0.0


def _overall(sec: dict[str, Any], key: str) -> float:
    return float(np.sqrt(np.mean([sec[s][key] ** 2 for s in SECTIONS])))


def verdicts(pd: dict[str, Any], smc: dict[str, Any], significant: float,
             final_window: float) -> dict[str, dict[str, Any]]:
    """The three claims, each ``{"verdict": "HELD"|"REFUTED", "why": ...}``, from the two
    controllers' numbers (``failed``, ``seconds``, ``convergence_time``, ``sections``).

    A sliding mode the supervisor stopped fails every claim. Otherwise the numbers decide,
    over what each run lasted (a PD stopped early is said in the reason); "converges" needs
    the sliding mode's errors inside the band for the last ``final_window`` s of its run,
    and faster means before the PD's (a PD that was stopped or never converged is slower).
    """
    if smc["failed"]:
        why = f"the sliding mode was stopped at t = {smc['seconds']:.3f} s ({smc['reason']})"
        return {c: {"verdict": "REFUTED", "why": why} for c in CLAIMS}
    note = f" (the PD was stopped at t = {pd['seconds']:.3f} s)" if pd["failed"] else ""
    out: dict[str, dict[str, Any]] = {}
    a, b = smc["convergence_time"], pd["convergence_time"]
    smc_converged = a <= smc["seconds"] - final_window
    pd_converged = not pd["failed"] and b <= pd["seconds"] - final_window
    held = smc_converged and (not pd_converged or a < b)
    out["converges_faster"] = {
        "verdict": "HELD" if held else "REFUTED",
        "why": f"convergence time {a:.3f} s (sliding mode, "
               f"{'converged' if smc_converged else 'never converged'}) vs {b:.3f} s (PD, "
               f"{'converged' if pd_converged else 'never converged'}){note}"}
    sa, sb = smc["sections"], pd["sections"]
    la, lb = _overall(sa, "final_rms_length_error"), _overall(sb, "final_rms_length_error")
    ca, cb = (_overall(sa, "final_rms_curvature_error"),
              _overall(sb, "final_rms_curvature_error"))
    out["oscillates_less"] = {"verdict": "HELD" if la < lb and ca < cb else "REFUTED",
                              "why": f"final-window RMS length error {la:.4g} m vs {lb:.4g} m, "
                                     f"curvature {ca:.4g} 1/m vs {cb:.4g} 1/m{note}"}
    ratios = {s: sa[s]["rms_voltage_about_bias"] / sb[s]["rms_voltage_about_bias"]
              if sb[s]["rms_voltage_about_bias"] > 0 else float("inf") for s in SECTIONS}
    held = all(r <= 1.0 - significant for r in ratios.values())
    out["lower_voltages"] = {"verdict": "HELD" if held else "REFUTED",
                             "why": "RMS voltage about the bias, sliding mode / PD: " + ", ".join(
                                 f"{s} {r:.3f}" for s, r in ratios.items())
                             + f" (significant: <= {1.0 - significant:.2f} on every section)"
                             + note}
    return out


# ---------------------------------------------------------------------------- figures
def _figures(out_dir: Path, label: str, text: str, series: dict[str, Any]) -> list[str]:
    nums = FIGURES.get(label, (None, None))
    tag = f"fig3_{nums[0].split('.')[-1]}_{label}" if nums[0] else f"fig3_rig_{label}"
    t = series["t"]
    stop = (f"\nSTOPPED at t = {t[-1]:.3f} s ({series['reason']})" if series["failed"] else "")
    head = f"{text} on the emulated rig, trajectory (3.25), 1 kHz"
    names = []
    # per-section length and curvature tracking
    fig, axes = new_figure(3, 2, figsize=(11.0, 7.5))
    for i, sec in enumerate(SECTIONS):
        for j, (kind, unit) in enumerate((("s", "m"), ("k", "1/m"))):
            ax = axes[i, j]
            ax.plot(t, series["q_d"][:, 2 * i + j], "k--", lw=0.9, label="desired")
            ax.plot(t, series["q"][:, 2 * i + j], lw=0.9, label="measured")
            ax.set_ylabel(f"{kind}{i + 1} ({sec}) [{unit}]")
            ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"{head}: length and curvature tracking{stop}", fontsize=10)
    names.append(f"{tag}_tracking_rig.png")
    save_figure(fig, out_dir / names[-1])
    fig_no = f"Fig. {nums[0]} re-run: " if nums[0] else ""
    names.append(f"{tag}_errors_rig.png")
    plot_dof_grid(out_dir / names[-1], t, {"e = q_d - q": series["e"]},
                  f"{fig_no}{head}: tracking errors{stop}", "e", units=PLANAR_ERROR_UNITS,
                  labels=PLANAR_DOF_LABELS)
    fig, axes = new_figure(3, 1, figsize=(10.0, 7.5))
    for i, sec in enumerate(SECTIONS):
        ax = axes[i, 0]
        for j in range(3):
            ax.plot(t, series["v"][:, 3 * i + j], lw=0.8, label=f"actuator {j + 1}")
        ax.axhline(float(series["bias"][3 * i]), color="k", lw=0.6, ls=":", label="bias")
        ax.set_ylabel(f"{sec} actuators [V]")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8, ncol=4)
    fig_no = f"Figs. {nums[1]} re-run: " if nums[1] else ""
    fig.suptitle(f"{fig_no}{head}: control voltages{stop}", fontsize=10)
    names.append(f"{tag}_voltages_rig.png")
    save_figure(fig, out_dir / names[-1])
    return names


# ---------------------------------------------------------------------------- entry point
def run(out_dir: Path, quick: bool = False, config: str | Path = CONFIG,
        env_factory: Callable[..., Any] = make_env,
        progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run every controller of the study on the rig, write the figures, return the numbers
    and the verdicts."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = load_study(config)
    seconds = float(cfg["quick_seconds"] if quick else cfg["seconds"])
    runs: dict[str, dict[str, Any]] = {}
    series: dict[str, dict[str, Any]] = {}
    figures: list[str] = []
    for label, ctl in cfg["controllers"].items():
        ro, s = run_controller(cfg, ctl, seconds, env_factory)
        series[label] = s
        figures += _figures(out_dir, label, TEXT.get(label, label), s)
        if progress is not None:
            progress(label)
    # one error scale per DOF for every run: the convergence times compare
    scale = np.max([np.max(np.abs(s["e"]), axis=0) for s in series.values()], axis=0)
    for label, s in series.items():
        runs[label] = {
            "baseline": cfg["controllers"][label]["baseline"], "overrides": s["overrides"],
            "failed": s["failed"], "reason": s["reason"],
            "seconds": float(s["t"][-1]) if len(s["t"]) else 0.0,
            "convergence_time": convergence_time(s["t"], s["e"], scale,
                                                 float(cfg["converge_band"])),
            "sections": section_numbers(s, float(cfg["final_window"])),
        }
        log.info("%s: %s", label, "STOPPED: " + str(s["reason"]) if s["failed"] else "ran")
    judged = {f"{smc}_vs_{pd}": verdicts(runs[pd], runs[smc], float(cfg["significant_fraction"]),
                                         float(cfg["final_window"]))
              for smc, pd in cfg["compare"].items()}
    return {"quick": bool(quick), "control_hz": cfg["control_hz"], "seconds": seconds,
            "hidden_seed": cfg["hidden_seed"], "runs": runs, "verdicts": judged,
            "figures": figures}
