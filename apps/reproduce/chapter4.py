"""Thesis Chapter 4 re-run: self-motion of a 2-section extensible continuum arm with its tip held.

Every case of ``configs/reproduce/chapter4.yaml`` is one episode of ``OctArm/SelfMotion-v0`` at
the kinematic level (spatial 2-section arm ``q = [s1, k1, phi1, s2, k2, phi2]``), started from
the case's ``q0`` (a reset option) and driven by the ``resolved_rate_self_motion`` baseline,
which sees only the observation: resolved rate (4.5)-(4.9) with the columns the case holds
fixed removed from the Jacobian, the secondary objective (the env's goal shape on the same
self-motion manifold) fed through ``epsilon``, and ``xdot = -K (tip - tip_target)``.

Figures (PNG, in ``out_dir``), time lapses of the backbone (``spatial_backbone``), panels
clockwise from the top left as in the thesis:

- ``fig4_4_self_motion_cc.png``: Figure 4.4, planar, constant 2nd-section curvature (4.10);
- ``fig4_5_self_motion_cl.png``: Figure 4.5, planar, constant 2nd-section length (4.12);
- ``fig4_6_self_motion_co.png``: Figure 4.6, spatial, constant 2nd-section orientation (4.14);
- ``fig4_7_self_motion_general.png``: Figure 4.7, the general case (4.20), from a configuration
  solved by least squares for the thesis's tip ``[0, 0.5274, -0.0921]``;
- ``fig4_variables.png``: the configuration variables of every case against time.

The summary holds per case the maximum tip drift (and that of the plain first-order law
without the corrector, for comparison), the range of every free variable, the shape error
toward the goal at the start and the end, and the initial configuration.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import PositiveFloat, field_validator, model_validator

from octarm_gym.apps.reproduce.common import new_figure, save_figure
from octarm_gym.apps.reproduce.study import StudyBase
from octarm_gym.evaluation.rollout import Rollout, rollout
from octarm_gym.schema import Schema, load

log = logging.getLogger(__name__)

CONFIG = "reproduce/chapter4.yaml"
Q_NAMES = ("s1", "k1", "phi1", "s2", "k2", "phi2")
Q_UNITS = ("m", "1/m", "rad", "m", "1/m", "rad")
THESIS_FIGURE = {"cc": "4.4", "cl": "4.5", "co": "4.6", "general": "4.7"}
# clockwise from the top left on a 2 x 3 grid (thesis: "clockwise starting from the top left")
CLOCKWISE_2x3 = ((0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (1, 0))

__all__ = ["run", "load_study", "make_env", "solve_initial_configuration", "run_case",
           "count_episodes"]


# ---------------------------------------------------------------------------- config
class Case(Schema):
    """One self-motion case: the mode and the initial configuration (``q0``, or a ``tip`` to
    reach from ``q0_guess``)."""

    mode: str
    title: str
    q0: list[float] | None = None
    tip: list[float] | None = None
    q0_guess: list[float] | None = None
    seconds: PositiveFloat
    quick_seconds: PositiveFloat

    @model_validator(mode="after")
    def _start(self) -> Case:
        if (self.q0 is None) == (self.tip is None):
            raise ValueError("needs exactly one of 'q0' or 'tip' (with 'q0_guess')")
        if self.tip is not None and self.q0_guess is None:
            raise ValueError("gives a 'tip' but no 'q0_guess'")
        return self


class Study(StudyBase):
    """``configs/reproduce/chapter4.yaml`` (the file's comments say what each key is)."""

    goal_distance: list[float]
    snapshots: int
    """time-lapse panels: 6, the thesis's 2 x 3 grid"""
    baseline: str
    overrides: dict[str, Any]
    compare_first_order: bool
    cases: dict[str, Case]

    @field_validator("snapshots")
    @classmethod
    def _six(cls, v: int) -> int:
        if v != 6:
            raise ValueError(f"snapshots must be 6 (the thesis's 2 x 3 time lapse), got {v!r}")
        return v


def load_study(path: str | Path = CONFIG) -> dict[str, Any]:
    """The study config (validated by :class:`Study`)."""
    return load(path, Study)[1]


def count_episodes(config: str | Path = CONFIG) -> int:
    """Episodes :func:`run` runs: every case, twice with ``compare_first_order``."""
    cfg = load_study(config)
    return len(cfg["cases"]) * (2 if cfg["compare_first_order"] else 1)


def make_env(cfg: dict[str, Any], case: dict[str, Any], seconds: float) -> Any:
    """The kinematic self-motion env of one case (its mode, the study's goal distance)."""
    import gymnasium as gym  # the ids are registered on `import octarm_gym`

    return gym.make(cfg["env_id"], level="kinematic", mode=case["mode"],
                    control_hz=cfg["control_hz"], episode_seconds=float(seconds),
                    config={"goal": {"distance": list(cfg["goal_distance"])}})


def solve_initial_configuration(tip: np.ndarray, guess: np.ndarray, q_min: np.ndarray,
                                q_max: np.ndarray) -> tuple[np.ndarray, float]:
    """A configuration inside ``[q_min, q_max]`` whose tip is ``tip`` (upright base).

    Bounded least squares on ``|spatial_tip(q) - tip|^2 + (1e-3 |q - guess|)^2`` from
    ``guess``, then minimum-norm Newton steps on the tip alone. Returns ``(q, tip error)``.
    """
    from scipy.optimize import least_squares

    from octarm_gym.model.spatial_kinematics import spatial_jacobian, spatial_tip

    tip, guess = np.asarray(tip, float), np.asarray(guess, float)
    lo, hi = np.asarray(q_min, float), np.asarray(q_max, float)
    res = least_squares(lambda q: np.r_[spatial_tip(q) - tip, 1e-3 * (q - guess)],
                        np.clip(guess, lo, hi), bounds=(lo, hi), xtol=1e-15, ftol=1e-15,
                        gtol=1e-15)
    q = res.x
    for _ in range(5):
        J = spatial_jacobian(q)
        q = q - J.T @ np.linalg.solve(J @ J.T, spatial_tip(q) - tip)
    err = float(np.linalg.norm(spatial_tip(q) - tip))
    if np.any(q < lo) or np.any(q > hi):
        raise ValueError(f"the configuration reaching the tip {tip.tolist()} from the guess "
                         f"{guess.tolist()} leaves the limits: {q.tolist()}")
    return q, err


# ---------------------------------------------------------------------------- running
def run_case(cfg: dict[str, Any], name: str, case: dict[str, Any], seconds: float,
             corrector_iterations: int | None = None) -> tuple[Rollout, dict[str, Any]]:
    """One episode of a case; ``corrector_iterations`` overrides the baseline's."""
    from octarm_gym.baselines import make_baseline

    env = make_env(cfg, case, seconds)
    u = env.unwrapped
    try:
        solved = None
        if "tip" in case:
            q0, err = solve_initial_configuration(case["tip"], case["q0_guess"], u.q_min,
                                                  u.q_max)
            solved = {"tip": list(case["tip"]), "guess": list(case["q0_guess"]),
                      "tip_error_m": err}
        else:
            q0 = np.asarray(case["q0"], float)
        overrides = dict(cfg["overrides"])
        if corrector_iterations is not None:
            overrides["corrector_iterations"] = int(corrector_iterations)
        policy = make_baseline(cfg["baseline"], env, **overrides)
        ro = rollout(env, policy, seed=int(cfg["seed"]), options={"q": q0})
    finally:
        env.close()
    sl = u.obs_slices
    qs = ro.obs[:, sl["q"]]
    free = np.asarray(u.free, bool)
    rng = u.q_max - u.q_min
    goal, mask = ro.obs[0, sl["shape_goal"]], ro.obs[0, sl["goal_mask"]]
    e0 = (qs[0] - goal) / rng
    shape0 = float(np.sqrt(np.sum(mask * e0**2) / max(float(mask.sum()), 1.0)))
    drift = ro.stack("tip_drift")
    numbers = {
        "mode": case["mode"],
        "thesis_figure": THESIS_FIGURE[case["mode"]],
        "q0": qs[0].tolist(),
        "tip_target": ro.obs[0, sl["tip_target"]].tolist(),
        "solved_q0": solved,
        "seconds": float(ro.t[-1]) if len(ro.t) else 0.0,
        "steps": len(ro.infos),
        "termination_reason": ro.infos[-1].get("termination_reason") if ro.infos else None,
        "max_tip_drift_m": float(drift.max()) if drift.size else 0.0,
        "final_tip_drift_m": float(drift[-1]) if drift.size else 0.0,
        "shape_error_initial": shape0,
        "shape_error_final": float(ro.infos[-1]["shape_error"]) if ro.infos else shape0,
        "free_variables": {
            Q_NAMES[i]: {"min": float(qs[:, i].min()), "max": float(qs[:, i].max()),
                         "range": float(np.ptp(qs[:, i])),
                         "range_fraction_of_limits": float(np.ptp(qs[:, i]) / rng[i]),
                         "unit": Q_UNITS[i]}
            for i in np.flatnonzero(free)},
        "held_variables_max_change": {Q_NAMES[i]: float(np.ptp(qs[:, i]))
                                      for i in np.flatnonzero(~free)},
        "policy_saturation_rate": ro.policy_saturation_rate,
    }
    return ro, numbers


# ---------------------------------------------------------------------------- figures
def _figure_3d(figsize: tuple[float, float]) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)  # fixed margins: constrained layout is slow with 3-D axes
    fig.subplots_adjust(left=0.05, right=0.97, bottom=0.06, top=0.86, wspace=0.3, hspace=0.38)
    FigureCanvasAgg(fig)
    return fig


def _time_lapse(path: Path, ro: Rollout, numbers: dict[str, Any], title: str, pps: int = 30
                ) -> None:
    """Six backbone snapshots (sections coloured), the initial shape as a ghost, the held tip."""
    from octarm_gym.model.spatial_kinematics import spatial_backbone

    qs = ro.obs[:, :6]
    t_all = np.r_[0.0, ro.t]
    idx = np.linspace(0, len(qs) - 1, 6).round().astype(int)
    bones = spatial_backbone(qs[idx], pps)  # (6, 2 pps + 1, 3)
    ghost = bones[0]
    target = np.asarray(numbers["tip_target"])
    planar = numbers["mode"] in ("cc", "cl")
    fig = _figure_3d((12.0, 7.4))
    cols = (0, 2) if planar else (0, 1, 2)
    pts = bones.reshape(-1, 3)[:, cols]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    lo, hi = np.minimum(lo, 0.0), np.maximum(hi, 0.0)
    half = 0.55 * float(np.max(hi - lo))
    mid = 0.5 * (lo + hi)
    for k, (r, c) in enumerate(CLOCKWISE_2x3):
        kw = {} if planar else {"projection": "3d"}
        ax = fig.add_subplot(2, 3, 3 * r + c + 1, **kw)
        b = bones[k]
        seg1, seg2 = b[: pps + 1], b[pps:]
        if planar:
            ax.plot(ghost[:, 0], ghost[:, 2], color="0.8", lw=1.5)
            ax.plot(seg1[:, 0], seg1[:, 2], color="tab:blue", lw=3, label="section 1")
            ax.plot(seg2[:, 0], seg2[:, 2], color="tab:orange", lw=3, label="section 2")
            ax.plot([0], [0], "ks", ms=6)
            ax.plot([target[0]], [target[2]], "rx", ms=10, mew=2, label="held tip")
            ax.set_xlim(mid[0] - half, mid[0] + half)
            ax.set_ylim(mid[1] - half, mid[1] + half)
            ax.set_aspect("equal")
            ax.set_xlabel("X [m]")
            ax.set_ylabel("Z [m]")
            ax.grid(True, alpha=0.3)
        else:
            ax.plot(ghost[:, 0], ghost[:, 1], ghost[:, 2], color="0.8", lw=1.5)
            ax.plot(seg1[:, 0], seg1[:, 1], seg1[:, 2], color="tab:blue", lw=3,
                    label="section 1")
            ax.plot(seg2[:, 0], seg2[:, 1], seg2[:, 2], color="tab:orange", lw=3,
                    label="section 2")
            ax.scatter([0], [0], [0], color="k", marker="s", s=25)
            ax.scatter([target[0]], [target[1]], [target[2]], color="r", marker="x", s=60,
                       label="held tip")
            for setter, m in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), mid):
                setter(m - half, m + half)
            ax.set_box_aspect((1, 1, 1))
            ax.set_xlabel("X [m]")
            ax.set_ylabel("Y [m]")
            ax.set_zlabel("Z [m]")
            ax.view_init(elev=20, azim=-60)
        q = qs[idx[k]]
        ax.set_title(f"({k + 1}) t = {t_all[idx[k]]:.2f} s\n"
                     + ", ".join(f"{n}={v:.3g}" for n, v in zip(Q_NAMES, q)), fontsize=7.5)
        if k == 0:
            ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"Fig. {numbers['thesis_figure']} re-run: {title}\n"
                 f"time lapse clockwise from the top left; max tip drift "
                 f"{numbers['max_tip_drift_m']:.2e} m over {numbers['seconds']:.1f} s "
                 f"(grey: initial shape)", fontsize=10)
    save_figure(fig, path)


def _variables_figure(path: Path, rollouts: dict[str, Rollout], numbers: dict[str, Any]
                      ) -> None:
    fig, axes = new_figure(2, 3, figsize=(12.0, 6.0))
    for name, ro in rollouts.items():
        t = np.r_[0.0, ro.t]
        label = f"{numbers[name]['mode']} (Fig. {numbers[name]['thesis_figure']})"
        for i in range(6):
            ax = axes[i // 3, i % 3]
            ax.plot(t, ro.obs[:, i], lw=1.1, label=label)
            ax.set_ylabel(f"{Q_NAMES[i]} [{Q_UNITS[i]}]")
            ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Chapter 4 re-run: configuration variables during self-motion "
                 "(held variables stay flat)", fontsize=11)
    save_figure(fig, path)


# ---------------------------------------------------------------------------- entry point
def run(out_dir: Path, quick: bool = False, config: str | Path = CONFIG,
        progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run every self-motion case, write the time-lapse figures, return the numbers.

    ``progress`` is called with the case's name after each episode."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = load_study(config)
    cases: dict[str, Any] = {}
    rollouts: dict[str, Rollout] = {}
    figures: list[str] = []
    for name, case in cfg["cases"].items():
        seconds = float(case["quick_seconds"] if quick else case["seconds"])
        ro, numbers = run_case(cfg, name, case, seconds)
        if progress is not None:
            progress(name)
        if cfg["compare_first_order"]:
            _, plain = run_case(cfg, name, case, seconds, corrector_iterations=0)
            numbers["max_tip_drift_first_order_m"] = plain["max_tip_drift_m"]
            if progress is not None:
                progress(f"{name} (first order)")
        log.info("%s (%s): max tip drift %.3g m, shape error %.3g -> %.3g%s", name,
                 case["mode"], numbers["max_tip_drift_m"], numbers["shape_error_initial"],
                 numbers["shape_error_final"],
                 f", TERMINATED: {numbers['termination_reason']}"
                 if numbers["termination_reason"] else "")
        fig_name = f"{name}_self_motion_{case['mode']}.png"
        _time_lapse(out_dir / fig_name, ro, numbers, case["title"])
        figures.append(fig_name)
        cases[name] = numbers
        rollouts[name] = ro
    _variables_figure(out_dir / "fig4_variables.png", rollouts, cases)
    figures.append("fig4_variables.png")
    return {
        "quick": bool(quick),
        "control_hz": cfg["control_hz"],
        "baseline": cfg["baseline"],
        "max_tip_drift_m": max(c["max_tip_drift_m"] for c in cases.values()),
        "cases": cases,
        "figures": figures,
    }
