"""Which properties does the thesis's printed Appendix D model have? (numbers and a figure)

Along the thesis trajectories (3.24) (simulation, 1 Hz, 2 s) and (3.25) (experiment,
pi/4 rad/s, 8 s), for :class:`~octarm_gym.model.appendix_d.AppendixDModel` (both readings of
the printed ``K`` entries) next to :class:`~octarm_gym.model.dynamics.PlanarPCC`:

1. is ``M`` (from ``K``) symmetric and positive definite;
2. does ``Mdot - 2V`` come out skew-symmetric, and is ``V qd`` the Coriolis vector that
   Lagrange's equations give for the printed ``M``;
3. how does the energy of the unforced model behave (from the trajectory's initial state,
   ``tau = 0``, RK4 at 1 ms; the printed ``M`` is indefinite, so it is solved by LU);
4. how do its inverse-dynamics torques along the trajectories, and its tip motion under the
   PlanarPCC feed-forward torques (open loop, zero-order hold at 1 kHz), compare with PlanarPCC.

Writes ``docs/img/appendix_d_report.png`` and ``docs/img/appendix_d_report.json``.
Run: ``python benchmarks/appendix_d_report.py [--out docs/img] [--seconds 2]``.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from octarm_gym.envs.trajectories import thesis_exp, thesis_sim  # noqa: E402
from octarm_gym.files import atomic_write, write_json  # noqa: E402
from octarm_gym.model.appendix_d import AppendixDModel  # noqa: E402
from octarm_gym.model.dynamics import STATUS_REASONS, PlanarPCC  # noqa: E402
from octarm_gym.model.planar_kinematics import planar_tip  # noqa: E402

log = logging.getLogger("appendix_d_report")
NAMES = ["s1", "k1", "s2", "k2", "s3", "k3"]
TRAJECTORIES = {"(3.24)": (thesis_sim(), 2.0), "(3.25)": (thesis_exp(), 8.0)}


def structure(model: AppendixDModel, q: np.ndarray, qd: np.ndarray) -> dict[str, float]:
    """Positive definiteness of ``M`` and skew-symmetry of ``Mdot - 2V`` over the samples."""
    M = model.mass_matrix(q)
    eig = np.linalg.eigvalsh(M)
    S = model.mass_matrix_dot(q, qd) - 2 * model.coriolis_matrix(q, qd)
    sym = np.abs(S + np.swapaxes(S, -1, -2)).max(axis=(-1, -2)) / np.abs(S).max(axis=(-1, -2))
    vq = np.einsum("tij,tj->ti", model.coriolis_matrix(q, qd), qd)
    lag = model.lagrangian_coriolis(q, qd)
    return {"asymmetry_of_M": float(np.abs(M - np.swapaxes(M, -1, -2)).max()),
            "fraction_pd": float(np.mean(eig[:, 0] > 0)),
            "min_eigenvalue": float(eig[:, 0].min()), "max_eigenvalue": float(eig[:, -1].max()),
            "negative_eigenvalues_max": int((eig < 0).sum(axis=1).max()),
            "skew_defect_max": float(sym.max()),
            "V_qd_vs_lagrange_rel": float(np.abs(vq - lag).max() / np.abs(lag).max())}


def simulate(model, q0: np.ndarray, qd0: np.ndarray, taus: np.ndarray, dt: float
             ) -> tuple[np.ndarray, np.ndarray, dict]:
    """Step under the zero-order-held torques ``taus (T, 6)``; returns the states up to the
    first failing step and ``{"steps": k, "stopped": reason or None}``."""
    qs, qds = [q0], [qd0]
    q, qd = q0, qd0
    for k, tau in enumerate(taus):
        q_new, qd_new, status = model.step(q, qd, tau, dt=dt)
        if status != 0:
            reason = STATUS_REASONS[int(status)]
            if isinstance(model, AppendixDModel) and not model.defined(q + dt * qd):
                reason = f"left the region where the print is defined (|k| < {model.min_curvature})"
            return np.array(qs), np.array(qds), {"steps": k, "stopped": reason}
        q, qd = q_new, qd_new
        qs.append(q)
        qds.append(qd)
    return np.array(qs), np.array(qds), {"steps": len(taus), "stopped": None}


def energies(model, q: np.ndarray, qd: np.ndarray, dt: float) -> dict[str, np.ndarray]:
    """``T + V`` and, for Appendix D, the work of its non-conservative bending terms."""
    E = model.energy(q, qd)
    out = {"E": E}
    if isinstance(model, AppendixDModel):
        power = np.einsum("ti,ti->t", qd, model.bending_forces(q))
        work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * dt)])
        out["E_plus_bending_work"] = E + work
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img"))
    parser.add_argument("--dt", type=float, default=1e-3)
    args = parser.parse_args()
    if args.out.exists() and not args.out.is_dir():
        parser.error(f"--out {args.out} is a file, not a folder")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    dt = args.dt
    pcc = PlanarPCC()
    ad = {"kinetic": AppendixDModel(), "matrix": AppendixDModel(reading="matrix")}
    ad_lu = AppendixDModel(require_pd=False)
    report: dict = {"dt": dt, "trajectories": {}}
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5))
    for ti, (label, (traj, seconds)) in enumerate(TRAJECTORIES.items()):
        t = np.arange(0.0, seconds, dt)
        ref = traj(t)
        q, qd, qdd = ref.q, ref.qd, ref.qdd
        res: dict = {"seconds": seconds}
        log.info("trajectory %s, %.0f s", label, seconds)
        # 1-2. structure
        for reading, model in ad.items():
            res[f"structure_{reading}"] = structure(model, q[::10], qd[::10])
            log.info("  AppendixD (%s): %s", reading, res[f"structure_{reading}"])
        eig_pcc = np.linalg.eigvalsh(pcc.mass_matrix(q[::10]))
        res["structure_pcc"] = {"min_eigenvalue": float(eig_pcc[:, 0].min())}
        # 4a. inverse dynamics
        tau_pcc = pcc.inverse_dynamics(q, qd, qdd)
        tau_ad = ad["kinetic"].inverse_dynamics(q, qd, qdd)
        parts = {"inertial": (ad["kinetic"].mass_matrix(q) @ qdd[..., None])[..., 0],
                 "bending": ad["kinetic"].bending_forces(q),
                 "extension": ad["kinetic"].extension_forces(q)}
        parts_pcc = {"inertial": (pcc.mass_matrix(q) @ qdd[..., None])[..., 0],
                     "bending": pcc.bending_forces(q), "extension": pcc.extension_forces(q)}
        res["torque_rms_pcc"] = dict(zip(NAMES, np.sqrt(np.mean(tau_pcc**2, 0)).tolist()))
        res["torque_rms_appendix_d"] = dict(zip(NAMES, np.sqrt(np.mean(tau_ad**2, 0)).tolist()))
        res["torque_rms_difference"] = dict(zip(NAMES, np.sqrt(np.mean((tau_ad - tau_pcc)**2, 0)).tolist()))
        res["part_rms"] = {f"{k}_{who}": dict(zip(NAMES, np.sqrt(np.mean(v**2, 0)).tolist()))
                           for who, d in (("appendix_d", parts), ("pcc", parts_pcc)) for k, v in d.items()}
        log.info("  torque RMS PCC %s", np.round(np.sqrt(np.mean(tau_pcc**2, 0)), 3))
        log.info("  torque RMS AD  %s", np.round(np.sqrt(np.mean(tau_ad**2, 0)), 3))
        # 4b. open-loop tip motion under the PCC feed-forward
        tip_ref = planar_tip(q)
        runs = {}
        for name, model in (("PlanarPCC", pcc), ("AppendixD (LU)", ad_lu), ("AppendixD (PD)", ad["kinetic"])):
            qs, _, run = simulate(model, q[0], qd[0], tau_pcc[:-1], dt)
            err = np.linalg.norm(planar_tip(qs) - tip_ref[: len(qs)], axis=-1)
            runs[name] = {**run, "tip_error_max_m": float(err.max()),
                          "tip_error_final_m": float(err[-1])}
            log.info("  feed-forward %s: %s", name, runs[name])
            if name != "AppendixD (PD)":
                axes[0, ti].plot(*planar_tip(qs).T, label=f"{name} under PCC feed-forward, "
                                 f"{len(qs) - 1} ms")
        axes[0, ti].plot(*tip_ref.T, "k--", lw=1, label=f"desired {label}")
        axes[0, ti].set(title=f"tip paths, {label}", xlabel="X [m]", ylabel="Z [m]")
        axes[0, ti].axis("equal")
        axes[0, ti].legend(fontsize=7)
        res["feed_forward"] = runs
        # 3. unforced energy
        zero = np.zeros((len(t), 6))
        free = {}
        for name, model in (("PlanarPCC", pcc), ("AppendixD (LU)", ad_lu)):
            qs, qds, run = simulate(model, q[0], qd[0], zero[:-1], dt)
            en = energies(model, qs, qds, dt)
            tt = np.arange(len(qs)) * dt
            scale = max(abs(en["E"][0]), 1e-12)
            free[name] = {**run, "energy_start_J": float(en["E"][0]),
                          "energy_change_max_rel": float(np.abs(en["E"] - en["E"][0]).max() / scale)}
            for key in ("E", "E_plus_bending_work"):
                if key in en:
                    free[name][f"{key}_change_max_rel"] = float(np.abs(en[key] - en[key][0]).max() / scale)
            if model is pcc:
                change = np.abs(en["E"] - en["E"][0]) / scale
                axes[1, ti].loglog(tt[1:], np.maximum(change[1:], 1e-16), label=f"{name}: T + V, dt {dt:g} s")
            log.info("  unforced %s: %s", name, free[name])
        # the same unforced start with 100x finer steps: integration error or the model?
        fine_dt = dt / 100
        qs, qds, run = simulate(ad_lu, q[0], qd[0], np.zeros((round(0.03 / fine_dt), 6)), fine_dt)
        en = energies(ad_lu, qs, qds, fine_dt)
        scale = abs(en["E"][0])
        early = slice(0, round(0.01 / fine_dt) + 1)  # the first 10 ms, before the rates explode
        free["AppendixD (LU), fine steps"] = {
            **run, "dt": fine_dt, "seconds_until_stop": run["steps"] * fine_dt,
            "E_change_max_rel": float(np.abs(en["E"] - en["E"][0]).max() / scale),
            "E_change_first_10ms_rel": float(np.abs(en["E"][early] - en["E"][0]).max() / scale),
            "E_plus_bending_work_change_first_10ms_rel": float(
                np.abs(en["E_plus_bending_work"][early] - en["E_plus_bending_work"][0]).max() / scale),
            "rate_max_first_10ms": float(np.abs(qds[early]).max()),
            "rate_max": float(np.abs(qds).max())}
        log.info("  unforced AppendixD (LU), dt = %g: %s", fine_dt, free["AppendixD (LU), fine steps"])
        tt = np.arange(len(qs)) * fine_dt
        for key, what, style in (("E", "T + V", "-"), ("E_plus_bending_work", "T + V + bending work", ":")):
            change = np.abs(en[key] - en[key][0]) / scale
            axes[1, ti].loglog(tt[1:], np.maximum(change[1:], 1e-16), style,
                               label=f"Appendix D (LU): {what}, dt {fine_dt:g} s")
        axes[1, ti].set(title=f"unforced, from the start of {label}", xlabel="t [s]",
                        ylabel="|E(t) - E(0)| / |E(0)|")
        axes[1, ti].legend(fontsize=7)
        res["unforced"] = free
        report["trajectories"][label] = res
        if ti == 0:
            ax = axes[0, 2]
            for c, col in zip((0, 1, 3), ("C0", "C1", "C2"), strict=True):
                ax.plot(t, tau_pcc[:, c], color=col, label=f"PCC tau_{NAMES[c]}")
                ax.plot(t, tau_ad[:, c], color=col, ls="--", label=f"App. D tau_{NAMES[c]}")
            ax.set(title=f"inverse dynamics along {label}", xlabel="t [s]",
                   ylabel="generalized force [N, N m^2]")
            ax.legend(fontsize=7, ncol=2)
            ax = axes[1, 2]
            eig = np.linalg.eigvalsh(ad["kinetic"].mass_matrix(q))
            ax.plot(t, eig[:, 0], label="App. D, min eigenvalue of M")
            ax.plot(t, np.linalg.eigvalsh(pcc.mass_matrix(q))[:, 0], label="PlanarPCC, min eigenvalue")
            ax.axhline(0.0, color="k", lw=0.5)
            ax.set(title=f"positive definiteness along {label}", xlabel="t [s]")
            ax.legend(fontsize=7)
    fig.suptitle("Thesis Appendix D as printed vs the PCC Lagrangian (PlanarPCC)")
    fig.tight_layout()
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write(args.out / "appendix_d_report.png", lambda p: fig.savefig(p, dpi=90, format="png"))
    write_json(args.out / "appendix_d_report.json", report)
    log.info("wrote %s and %s", args.out / "appendix_d_report.png", args.out / "appendix_d_report.json")


if __name__ == "__main__":
    main()
