"""Thesis Chapter 5 re-run: bilateral teleoperation of the continuum slave by a 2-link master.

Every run of ``configs/reproduce/chapter5.yaml`` is one episode of ``OctArm/Teleop-v0`` on
trajectory (5.36) at the thesis's 1 kHz loop rate. The master runs inside the env under
(5.8)-(5.9); the slave is driven by the ``teleop_feedback_linearization`` baseline from the
observation only. Runs: ``noisy`` (40 dB sensor noise, the thesis's Figures 5.1-5.4),
``noiseless`` (the exponential decay of ``e1`` and ``e2`` compared with the poles of (5.11) and
(5.17)) and ``thesis_subtask`` (the sub-task (5.29) without the baseline's joint-limit term).

Figures (PNG, in ``out_dir``):

- ``fig5_1_master_error.png``: master error ``e1 = x_d - x_master`` (5.7), X and Z;
- ``fig5_2_slave_error.png``: coordination error ``e2 = x_master - x_slave`` (5.12);
- ``fig5_3_y_a.png``: the sub-task function ``y_a = exp(-k_y beta)`` (5.25);
- ``fig5_4_beta.png``: the manipulability ``beta = sqrt(det(J2 J2^T))`` (5.37);
- ``fig5_decay.png``: ``|e1|``, ``|e2|`` of the noiseless run on a log scale with the fitted
  rates and the closed-loop poles;
- ``fig5_control.png``: the slave's generalized forces (noisy run).

The summary holds per run the RMS and final ``e1``, ``e2`` per axis, the minimum ``beta`` and
maximum ``y_a``, the control effort, the saturation rate and how the episode ended, plus the
decay-rate fits against the predicted poles.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import PositiveFloat, ValidationInfo, field_validator

from octarm_gym.apps.reproduce.common import (
    PLANAR_FORCE_UNITS,
    new_figure,
    plot_dof_grid,
    save_figure,
)
from octarm_gym.apps.reproduce.study import StudyBase
from octarm_gym.evaluation.rollout import Rollout, rollout
from octarm_gym.schema import Schema, load

log = logging.getLogger(__name__)

CONFIG = "reproduce/chapter5.yaml"
AXES = ("X", "Z")

__all__ = ["run", "load_study", "make_env", "run_case", "decay_fits", "count_episodes"]


# ---------------------------------------------------------------------------- config
class Run(Schema):
    """One run: the sensor noise, the baseline's overrides, the durations."""

    noise_snr_db: float | None
    """additive white Gaussian sensor noise (dB), null: none"""
    overrides: dict[str, Any] = {}
    seconds: PositiveFloat
    quick_seconds: PositiveFloat


class Study(StudyBase):
    """``configs/reproduce/chapter5.yaml`` (the file's comments say what each key is)."""

    trajectory: str
    baseline: str
    final_window: PositiveFloat
    runs: dict[str, Run]
    figure_run: str
    reference_run: str
    e2_fit_window: list[float]

    @field_validator("figure_run", "reference_run")
    @classmethod
    def _a_run(cls, v: str, info: ValidationInfo) -> str:
        runs = info.data.get("runs", {})
        if v not in runs:
            raise ValueError(f"{info.field_name} {v!r} is not one of the runs {list(runs)}")
        return v


def load_study(path: str | Path = CONFIG) -> dict[str, Any]:
    """The study config (validated by :class:`Study`)."""
    return load(path, Study)[1]


def make_env(cfg: dict[str, Any], spec: dict[str, Any], seconds: float) -> Any:
    """The teleoperation env of one run."""
    import gymnasium as gym  # the ids are registered on `import octarm_gym`

    return gym.make(cfg["env_id"], trajectory=cfg["trajectory"], control_hz=cfg["control_hz"],
                    episode_seconds=float(seconds), noise_snr_db=spec["noise_snr_db"],
                    init="thesis")


# ---------------------------------------------------------------------------- numbers
def _axes(v: np.ndarray) -> dict[str, float]:
    return {a: float(x) for a, x in zip(AXES, v)}


def run_case(cfg: dict[str, Any], spec: dict[str, Any], seconds: float
             ) -> tuple[Rollout, dict[str, Any]]:
    """One closed-loop episode and its numbers."""
    from octarm_gym.baselines import make_baseline
    from octarm_gym.evaluation.metrics import episode_metrics

    env = make_env(cfg, spec, seconds)
    try:
        policy = make_baseline(cfg["baseline"], env, **spec.get("overrides", {}))
        ro = rollout(env, policy, seed=int(cfg["seed"]))
        ro.extra["obs_slices"] = dict(env.unwrapped.obs_slices)
    finally:
        env.close()
    e1, e2 = ro.stack("e1"), ro.stack("e2")
    beta, y_a, tau = ro.stack("beta"), ro.stack("y_a"), ro.stack("tau")
    window = max(1, int(round(float(cfg["final_window"]) / ro.control_dt)))
    metrics = episode_metrics("teleop", ro.infos, ro.rewards, ro.actions, ro.control_dt,
                              ro.action_scale, ro.terminated)
    numbers = {
        "noise_snr_db": spec["noise_snr_db"],
        "overrides": dict(spec.get("overrides", {})),
        "gains": policy.gains.as_dict(),
        "seconds": float(ro.t[-1]) if len(ro.t) else 0.0,
        "steps": len(ro.infos),
        "termination_reason": ro.infos[-1].get("termination_reason") if ro.infos else None,
        "rms_e1": _axes(np.sqrt(np.mean(e1**2, axis=0))),
        "rms_e2": _axes(np.sqrt(np.mean(e2**2, axis=0))),
        "initial_e1": _axes(e1[0]),
        "initial_e2": _axes(e2[0]),
        "final_e1": _axes(np.max(np.abs(e1[-window:]), axis=0)),
        "final_e2": _axes(np.max(np.abs(e2[-window:]), axis=0)),
        "min_beta": float(beta.min()),
        "max_y_a": float(y_a.max()),
        "rms_control": {lab: float(v) for lab, v in
                        zip(("s1", "k1", "s2", "k2", "s3", "k3"),
                            np.sqrt(np.mean(tau**2, axis=0)))},
        "control_effort": metrics["control_effort"],
        "control_effort_normalized": metrics["control_effort_normalized"],
        "policy_saturation_rate": ro.policy_saturation_rate,
        "final_q": ro.obs[-1, :6].tolist(),
    }
    return ro, numbers


def _slope(t: np.ndarray, y: np.ndarray) -> float:
    return float(np.polyfit(t, np.log(y), 1)[0])


def decay_fits(ro: Rollout, gains: dict[str, float], e2_window: tuple[float, float]
               ) -> dict[str, Any]:
    """Decay rates of ``|e1|`` and ``|e2|`` from the log of the error norms, and the poles.

    ``e1``: (5.11) is underdamped, ``|e1|^2 = exp(-2 sigma t)(a + b cos(2 omega t + c))``, so
    the slope through the peaks of ``|e1|`` is the envelope's rate ``-sigma = -k1/2``.
    ``e2``: (5.17) is overdamped; after the fast pole has died the slope is the slow pole.
    Also the largest deviation of ``e2(t)`` from the solution of (5.17) from ``e2(0)``,
    ``e2d(0) = xd_master(0) - J2 qd2(0)`` (the slave starts at rest).
    """
    from scipy.integrate import solve_ivp

    from octarm_gym.model.planar_kinematics import planar_tip

    k1, k2, k3, k4 = (float(gains[k]) for k in ("k1", "k2", "k3", "k4"))
    e1, e2 = ro.stack("e1"), ro.stack("e2")
    t = ro.t
    n1, n2 = np.linalg.norm(e1, axis=1), np.linalg.norm(e2, axis=1)
    poles1, poles2 = np.roots([1.0, k1, k2]), np.roots([1.0, k3, k4])
    peaks = np.flatnonzero((n1[1:-1] > n1[:-2]) & (n1[1:-1] >= n1[2:])) + 1
    out: dict[str, Any] = {
        "master_poles": [[float(p.real), float(p.imag)] for p in poles1],  # [re, im]
        "slave_poles": sorted(float(p.real) for p in poles2),
        "e1_rate_predicted": float(max(p.real for p in poles1)),
        "e1_rate_fitted_peaks": _slope(t[peaks], n1[peaks]) if len(peaks) >= 2 else None,
        "e1_peak_times": t[peaks].tolist(),
        "e2_rate_predicted": float(max(p.real for p in poles2)),
    }
    m = (t >= e2_window[0]) & (t <= e2_window[1]) & (n2 > 0)
    out["e2_rate_fitted"] = _slope(t[m], n2[m]) if m.sum() > 2 else None
    out["e2_fit_window_s"] = list(e2_window)
    # the ideal error trajectory of (5.17) from the reset state (e2 at t = 0: x_master(0) -
    # x_slave(0), from the reset observation; e2d(0) = xd_master(0) since qd2(0) = 0)
    sl = ro.extra["obs_slices"]
    obs0 = ro.obs[0]
    e2_0 = obs0[sl["x_master"]] - planar_tip(obs0[sl["q"]])
    ed2_0 = obs0[sl["xd_master"]]
    sol = solve_ivp(lambda _, y: np.r_[y[2:], -k3 * y[2:] - k4 * y[:2]], (0.0, float(t[-1])),
                    np.r_[e2_0, ed2_0], t_eval=t, rtol=1e-10, atol=1e-13)
    dev = np.linalg.norm(sol.y[:2].T - e2, axis=1)
    out["e2_max_deviation_from_5_17_m"] = float(dev.max())
    out["e2_initial_norm_m"] = float(np.linalg.norm(e2_0))
    return out


# ---------------------------------------------------------------------------- figures
def _axis_figure(path: Path, runs: dict[str, Rollout], key: str, title: str, ylabel: str
                 ) -> None:
    fig, axes = new_figure(2, 1, figsize=(10.0, 6.0))
    for label, ro in runs.items():
        y = ro.stack(key)
        style = {"lw": 0.8} if "noise" in label and "noiseless" not in label else \
            {"lw": 1.2, "ls": "--"}
        for j, ax in enumerate(axes[:, 0]):
            ax.plot(ro.t, y[:, j], label=label, **style)
    for j, ax in enumerate(axes[:, 0]):
        ax.set_ylabel(f"{ylabel} {AXES[j]} [m]")
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title, fontsize=11)
    save_figure(fig, path)


def _scalar_figure(path: Path, runs: dict[str, Rollout], key: str, title: str, ylabel: str,
                   zero_line: bool = False) -> None:
    fig, axes = new_figure(1, 1, figsize=(10.0, 4.0))
    ax = axes[0, 0]
    for label, ro in runs.items():
        style = {"lw": 0.8} if "noiseless" not in label else {"lw": 1.2, "ls": "--"}
        ax.plot(ro.t, ro.stack(key), label=label, **style)
    if zero_line:
        ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=11)
    save_figure(fig, path)


def _decay_figure(path: Path, ro: Rollout, fits: dict[str, Any]) -> None:
    fig, axes = new_figure(2, 1, figsize=(10.0, 6.5))
    t = ro.t
    for ax, key, rate_key, fit_key in ((axes[0, 0], "e1", "e1_rate_predicted",
                                        "e1_rate_fitted_peaks"),
                                       (axes[1, 0], "e2", "e2_rate_predicted",
                                        "e2_rate_fitted")):
        n = np.linalg.norm(ro.stack(key), axis=1)
        ax.semilogy(t, np.maximum(n, 1e-12), lw=1.0, label=f"|{key}| (noiseless)")
        pred = fits[rate_key]
        i0 = int(np.searchsorted(t, 0.7)) if key == "e2" else 0
        ax.semilogy(t, n[i0] * np.exp(pred * (t - t[i0])), "k--", lw=0.9,
                    label=f"pole {pred:.3f} /s")
        fitted = fits[fit_key]
        ax.set_title(f"|{key}|: fitted rate {fitted:.4f} /s vs predicted {pred:.4f} /s"
                     if fitted is not None else f"|{key}|", fontsize=9)
        ax.set_ylim(max(1e-9, n.min() / 3), n.max() * 3)
        ax.set_ylabel(f"|{key}| [m]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle("Chapter 5 re-run: exponential decay of the master error (5.11) and the "
                 "coordination error (5.17), no sensor noise", fontsize=10)
    save_figure(fig, path)


# ---------------------------------------------------------------------------- entry point
def count_episodes(config: str | Path = CONFIG) -> int:
    """Episodes :func:`run` runs: one per run of the config."""
    return len(load_study(config)["runs"])


def run(out_dir: Path, quick: bool = False, config: str | Path = CONFIG,
        progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the teleoperation studies, write Figures 5.1-5.4 (and two more), return the numbers."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = load_study(config)
    rollouts: dict[str, Rollout] = {}
    runs: dict[str, Any] = {}
    for name, spec in cfg["runs"].items():
        seconds = float(spec["quick_seconds"] if quick else spec["seconds"])
        ro, numbers = run_case(cfg, spec, seconds)
        rollouts[name], runs[name] = ro, numbers
        if progress is not None:
            progress(name)
        log.info("%s: rms e2 %s m, min beta %.3f%s", name, numbers["rms_e2"],
                 numbers["min_beta"], f", TERMINATED: {numbers['termination_reason']}"
                 if numbers["termination_reason"] else "")
    ref = cfg["reference_run"]
    gains = runs[ref]["gains"]
    fits = decay_fits(rollouts[ref], gains, tuple(cfg["e2_fit_window"]))

    fig_name, ref_name = cfg["figure_run"], cfg["reference_run"]
    snr = cfg["runs"][fig_name]["noise_snr_db"]
    noise_text = f"{snr:g} dB sensor noise" if snr is not None else "no sensor noise"
    shown = {f"{fig_name} ({noise_text})": rollouts[fig_name],
             f"{ref_name} (no noise)": rollouts[ref_name]}
    head = (f"trajectory (5.36), {cfg['control_hz']:g} Hz, gains (5.35)")
    figures = []
    for fname, key, title, ylabel in (
            ("fig5_1_master_error.png", "e1",
             f"Fig. 5.1 re-run: master tracking error e1 = x_d - x_1 (5.7), {head}", "e1"),
            ("fig5_2_slave_error.png", "e2",
             f"Fig. 5.2 re-run: slave coordination error e2 = x_1 - x_2 (5.12), {head}",
             "e2")):
        _axis_figure(out_dir / fname, shown, key, title, ylabel)
        figures.append(fname)
    _scalar_figure(out_dir / "fig5_3_y_a.png", shown, "y_a",
                   f"Fig. 5.3 re-run: sub-task function y_a = exp(-k_y beta) (5.25), {head}",
                   "y_a")
    _scalar_figure(out_dir / "fig5_4_beta.png", shown, "beta",
                   f"Fig. 5.4 re-run: manipulability beta = sqrt(det(J2 J2^T)) (5.37), {head}"
                   f"\nmin beta = {runs[fig_name]['min_beta']:.3f} (the straight planar arm is "
                   "not singular in this model)", "beta", zero_line=True)
    figures += ["fig5_3_y_a.png", "fig5_4_beta.png"]
    _decay_figure(out_dir / "fig5_decay.png", rollouts[ref], fits)
    figures.append("fig5_decay.png")
    ro = rollouts[fig_name]
    plot_dof_grid(out_dir / "fig5_control.png", ro.t, {"tau2": ro.stack("tau")},
                  f"Chapter 5 re-run: slave generalized forces (5.13), {noise_text}, {head}",
                  "tau", units=PLANAR_FORCE_UNITS)
    figures.append("fig5_control.png")
    return {
        "quick": bool(quick),
        "control_hz": cfg["control_hz"],
        "trajectory": cfg["trajectory"],
        "gains": gains,
        "runs": runs,
        "decay": fits,
        "figures": figures,
    }
