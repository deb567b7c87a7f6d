"""Nonlinear model-predictive control (``mpc``) of the configuration, on the nominal model.

Method: CasADi + IPOPT (the field's common choice), not iLQR on the compiled kernel: the model
is written once in CasADi (:mod:`.mpc_model`, the quadrature of ``PlanarPCC(n_nodes=N)``,
tested equal to the compiled kernel to 1e-12), so the solver gets exact derivatives from
algorithmic differentiation, and the force box is a plain variable bound of an interior-point
solver (iLQR would need derivatives the compiled kernel does not have, and handles bounds
only through squashing or box-DDP). The transcription:

- multiple shooting over ``horizon`` steps of ``sample_time`` (the env's control period at
  100 Hz), one implicit-midpoint step (A-stable, second order) per step on the momentum
  ``p = M(q) qd`` (:class:`~.mpc_model.PlanarModelCasadi`), the force held over the step::

      q_{k+1} = q_k + dt (v_k + v_{k+1}) / 2
      p(q_{k+1}, v_{k+1}) = p(q_k, v_k) + dt [f(q_m, v_m) + action_scale u_k + d]   thesis (3.3)

  with ``f = dT/dq - dV/dq - D qd`` at the step's midpoint; no mass matrix is inverted;
  variables per step the normalized forces ``u_k`` (bounds ``[-1, 1]``: the action box) and
  the next state, the configuration inside the nominal model's limits;
- the cost ``sum_k |q_k - q_r,k|^2_Wq + |v_k - v_r,k|^2_Wv`` (the last step times
  ``terminal_weight``) ``+ |(v_{k+1} - v_k)/dt - qdd_d|^2_Wa``: the acceleration is
  penalized about the reference's, so no force penalty biases the holding forces;
- the reference over the horizon: the observation holds ``q_d, qd_d, qdd_d`` at the current
  time only and the envs expose no trajectory to policies (docs/INTERFACES.md), so it is
  extrapolated at constant acceleration, ``q_r(t + tau) = q_d + qd_d tau + qdd_d tau^2 / 2``;
- offset-free: the plant differs from the nominal model (``mismatch``: masses and
  stiffnesses +-20 %), and on the light curvature DOFs a 20 % stiffness error accelerates the
  arm out of its limits within a few control periods. A disturbance force ``d`` (held over
  the horizon) absorbs it: after each step ``d += disturbance_gain (p_measured -
  p_predicted) / dt``, what the last plan's first step mispredicted, clipped to the box;
- Gauss-Newton: IPOPT gets the cost's (constant) Hessian only; the constraint Jacobian is
  built with its common subexpressions merged. Warm start from the previous solution
  shifted by one step (primal and multipliers), the first from the extrapolated reference;
  ``max_iter`` / ``max_cpu_time`` caps (``configs/baselines/mpc.yaml``). A solve that stops
  early gives its last iterate (clipped to the box); :attr:`NonlinearMPC.solver_failures`
  counts them.

At a control rate above ``1 / sample_time`` (tracking_thesis's 1 kHz) a solve runs every
``hold`` control periods and its force is held in between. The wall time of each solve is
appended to :attr:`NonlinearMPC.solve_times` (seconds, since :meth:`reset`); the
leaderboard reports its p50/p99 per cell. Only the observation and the env's
``nominal_model`` are used; the planar arm (``OctArm/ConfigTracking-v0``) only.
"""

from __future__ import annotations

import time
from functools import lru_cache
from typing import Any

import casadi as ca
import numpy as np

from octarm_gym.baselines.base import TrackingPolicy
from octarm_gym.baselines.mpc_model import PlanarModelCasadi
from octarm_gym.envs.interfaces import TaskEnv
from octarm_gym.model.params import PlanarParams

__all__ = ["NonlinearMPC", "MPCProblem"]


class MPCProblem:
    """The NLP of one arm and one setting, built once (CasADi SX, IPOPT); see the module doc.

    Parameters of a solve: ``[q, qd, q_d, qd_d, qdd_d, d]`` (the observation's blocks and the
    estimated disturbance force ``d``, held over the horizon). The
    decision vector holds, per step ``k``, ``[u_k, q_{k+1}, v_{k+1}]``.
    """

    def __init__(self, params: PlanarParams, scale: tuple[float, ...], dt: float, horizon: int,
                 n_nodes: int, weights: tuple[tuple[float, ...], ...], terminal_weight: float,
                 state_bounds: bool, solver_options: tuple[tuple[str, Any], ...]) -> None:
        n = params.n_dof
        self.n, self.horizon, self.dt = n, horizon, dt
        self.scale = np.asarray(scale, dtype=float)
        self.model = model = PlanarModelCasadi(params, n_nodes)
        wq, wv, wa = (ca.DM(np.asarray(w, dtype=float)) for w in weights)
        par = ca.SX.sym("p", 6 * n)
        q, v = par[:n], par[n:2 * n]
        q_d, qd_d, qdd_d, dist = (par[j * n:(j + 1) * n] for j in range(2, 6))
        w, g, cost = [], [], ca.SX(0)
        p_k = model.momentum(q, v)
        for k in range(horizon):
            u = ca.SX.sym(f"u{k}", n)
            q1, v1 = ca.SX.sym(f"q{k + 1}", n), ca.SX.sym(f"v{k + 1}", n)
            w += [u, q1, v1]
            p_1 = model.momentum(q1, v1)
            # implicit midpoint on (q, M qd): the impulse of the held force over the step
            g += [q1 - q - 0.5 * dt * (v + v1),
                  p_1 - p_k - dt * (model.force(0.5 * (q + q1), 0.5 * (v + v1))
                                    + ca.DM(self.scale) * u + dist)]
            tau = (k + 1) * dt
            eq = q1 - (q_d + qd_d * tau + 0.5 * qdd_d * tau ** 2)
            ev = v1 - (qd_d + qdd_d * tau)
            ea = (v1 - v) / dt - qdd_d
            stage = ca.dot(wq * eq, eq) + ca.dot(wv * ev, ev)
            cost += (terminal_weight if k == horizon - 1 else 1.0) * stage + ca.dot(wa * ea, ea)
            q, v, p_k = q1, v1, p_1
        x, gv = ca.vertcat(*w), ca.cse(ca.vertcat(*g))
        nlp = {"x": x, "p": par, "f": cost, "g": gv}
        # the constraint Jacobian with its common subexpressions merged (~5x fewer operations
        # than the one nlpsol derives)
        jac_g = ca.Function("nlp_jac_g", [x, par], [gv, ca.cse(ca.jacobian(gv, x))],
                            ["x", "p"], ["g", "jac_g_x"])
        opts: dict[str, Any] = {"print_time": False, "jac_g": jac_g,
                                "ipopt": {"print_level": 0, "sb": "yes", **dict(solver_options)}}
        # Gauss-Newton: the cost's Hessian alone (constant), no model curvature (the exact
        # Hessian differentiates the model once more and is several times slower)
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", 2 * n * horizon)
        hess = lam_f * ca.triu(ca.hessian(cost, x)[0])
        opts["hess_lag"] = ca.Function("nlp_hess_l", [x, par, lam_f, lam_g], [hess],
                                       ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
        self.solver = ca.nlpsol("mpc", "ipopt", nlp, opts)
        self.width = 3 * n  # decision variables per step
        self.g_width = 2 * n
        free = np.full(n, np.inf)
        lo_q = np.asarray(params.q_min) if state_bounds else -free
        hi_q = np.asarray(params.q_max) if state_bounds else free
        self.lbx = np.tile(np.concatenate([-np.ones(n), lo_q, -free]), horizon)
        self.ubx = np.tile(np.concatenate([np.ones(n), hi_q, free]), horizon)

    def reference_guess(self, params: np.ndarray) -> np.ndarray:
        """A decision vector on the extrapolated reference, its forces the inverse dynamics."""
        n, dt = self.n, self.dt
        q_d, qd_d, qdd_d, dist = (params[j * n:(j + 1) * n] for j in range(2, 6))
        out = []
        for k in range(self.horizon):
            tau = (k + 1) * dt
            q1 = q_d + qd_d * tau + 0.5 * qdd_d * tau ** 2
            v1 = qd_d + qdd_d * tau
            f = np.asarray(self.model.inverse_dynamics(q1, v1, qdd_d)).reshape(-1)
            out += [np.clip((f - dist) / self.scale, -1.0, 1.0), q1, v1]
        return np.concatenate(out)

    def shift(self, vec: np.ndarray, width: int) -> np.ndarray:
        """``vec`` (``horizon`` blocks of ``width``) one step on, the last block repeated."""
        blocks = vec.reshape(self.horizon, width)
        return np.concatenate([blocks[1:], blocks[-1:]]).reshape(-1)


@lru_cache(maxsize=8)
def _problem(*key: Any) -> MPCProblem:
    """One :class:`MPCProblem` per arm and setting in a process (building one takes seconds)."""
    return MPCProblem(*key)


def _tuple(values: np.ndarray) -> tuple[float, ...]:
    return tuple(float(x) for x in np.asarray(values, dtype=float).reshape(-1))


class NonlinearMPC(TrackingPolicy):
    """Nonlinear MPC on the nominal model (``mpc``); the method in the module docstring.

    Args:
        env: an ``OctArm/ConfigTracking-v0`` env (only its policy attributes are read).
        horizon: prediction steps of ``sample_time`` each (>= 1).
        n_nodes: Gauss-Legendre nodes per section of the CasADi model (>= 2).
        q_weight, qd_weight: stage weights of the configuration and velocity errors (>= 0),
            a number or one per DOF in the order ``[s1, k1, s2, k2, s3, k3]``.
        acc_weight: weight of the acceleration's deviation from ``qdd_d``, likewise (> 0).
        terminal_weight: factor on the last step's state weights (> 0).
        state_bounds: keep the predicted configurations inside the model's limits.
        disturbance_gain: the update fraction of the disturbance force in [0, 1] (0: off).
        sample_time: the plan's step and the period of the solves [s], rounded to a multiple
            of the env's control period (at least one).
        max_iter, max_cpu_time: IPOPT's caps per solve (iterations, seconds).
        tol: IPOPT's convergence tolerance.
        ipopt_options: further IPOPT options (name -> value), over the warm-start settings.
    """

    name = "mpc"
    tasks = ("tracking",)

    def __init__(self, env: TaskEnv, horizon: int = 10, n_nodes: int = 4,
                 q_weight: Any = 1.0, qd_weight: Any = 0.0, acc_weight: Any = 1e-4,
                 terminal_weight: float = 1.0, state_bounds: bool = True,
                 disturbance_gain: float = 0.5,
                 sample_time: float = 0.01, max_iter: int = 20,
                 max_cpu_time: float = 0.05, tol: float = 1e-6,
                 ipopt_options: dict[str, Any] | None = None) -> None:
        super().__init__(env)
        params = getattr(self.nominal_model, "params", None)
        if not isinstance(params, PlanarParams):
            raise ValueError(f"{self.name} needs a planar nominal model (PlanarPCC), "
                             f"got {type(self.nominal_model).__name__}")
        if int(horizon) != horizon or horizon < 1:
            raise ValueError(f"{self.name}: horizon must be an integer >= 1, got {horizon!r}")
        if int(n_nodes) != n_nodes or n_nodes < 2:
            raise ValueError(f"{self.name}: n_nodes must be an integer >= 2, got {n_nodes!r}")
        if not terminal_weight > 0:
            raise ValueError(f"{self.name}: terminal_weight must be > 0, got {terminal_weight!r}")
        if not isinstance(state_bounds, bool):
            raise ValueError(f"{self.name}: state_bounds must be true or false, "
                             f"got {state_bounds!r}")
        if not 0.0 <= disturbance_gain <= 1.0:
            raise ValueError(f"{self.name}: disturbance_gain must be in [0, 1], "
                             f"got {disturbance_gain!r}")
        self.disturbance_gain = float(disturbance_gain)
        if int(max_iter) != max_iter or max_iter < 1 or not max_cpu_time > 0 or not tol > 0:
            raise ValueError(f"{self.name}: max_iter must be an integer >= 1, max_cpu_time and "
                             f"tol > 0, got {max_iter!r}, {max_cpu_time!r}, {tol!r}")
        weights = (self.dof_gain("q_weight", q_weight, positive=False),
                   self.dof_gain("qd_weight", qd_weight, positive=False),
                   self.dof_gain("acc_weight", acc_weight))
        ipopt_options = {} if ipopt_options is None else ipopt_options
        if not isinstance(ipopt_options, dict):
            raise ValueError(f"{self.name}: ipopt_options must be a mapping of IPOPT options, "
                             f"got {ipopt_options!r}")
        options = {"max_iter": int(max_iter), "max_cpu_time": float(max_cpu_time),
                   "tol": float(tol), "warm_start_init_point": "yes",
                   "warm_start_bound_push": 1e-6, "warm_start_mult_bound_push": 1e-6,
                   "hessian_constant": "yes",
                   **ipopt_options}
        if not sample_time > 0:
            raise ValueError(f"{self.name}: sample_time must be > 0, got {sample_time!r}")
        # solve every `hold` control periods (the plan's step), the force held in between
        self.hold = max(1, int(round(float(sample_time) / self.control_dt)))
        self.sample_time = self.hold * self.control_dt
        self.horizon = int(horizon)
        self.problem = _problem(params, _tuple(self.action_scale), self.sample_time,
                                self.horizon, int(n_nodes), tuple(_tuple(w) for w in weights),
                                float(terminal_weight), state_bounds,
                                tuple(sorted(options.items())))
        self.solve_times: list[float] = []
        self.solver_failures = 0
        self._warm: list[dict[str, np.ndarray] | None] = []
        self._disturbance: list[np.ndarray] = []
        self._held = np.zeros((0, self.n_dof))
        self._steps = 0

    def _reset_state(self, seed: int | None) -> None:
        self.solve_times = []
        self.solver_failures = 0
        self._warm = []
        self._disturbance = []
        self._steps = 0

    def predict(self, observation: Any, state: Any = None,
                episode_start: np.ndarray | None = None, deterministic: bool = True
                ) -> tuple[np.ndarray, Any]:
        """As :meth:`BaselinePolicy.predict`; ``episode_start`` rows also drop their warm start
        and their disturbance estimate (and when all rows start, this step solves)."""
        if episode_start is not None:
            start = np.asarray(episode_start, dtype=bool).reshape(-1)
            if start.shape[0] == len(self._warm):
                for b in np.flatnonzero(start):
                    self._warm[b] = None
                    self._disturbance[b] = np.zeros(self.n_dof)
                if start.all():  # every row starts over: solve now, not at the next sample
                    self._steps = 0
        return super().predict(observation, state, episode_start, deterministic)

    def command(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        if len(self._warm) != obs.shape[0]:
            self._warm = [None] * obs.shape[0]
            self._disturbance = [np.zeros(self.n_dof) for _ in range(obs.shape[0])]
            self._steps = 0
        self._steps += 1
        if (self._steps - 1) % self.hold:
            return self._held.copy()
        out = np.empty((obs.shape[0], self.n_dof))
        self._held = out
        for b in range(obs.shape[0]):
            start = time.perf_counter()
            parts = np.concatenate(self.tracking_parts(obs[b:b + 1]), axis=1)[0]
            out[b] = self._solve_row(b, np.concatenate([parts, self._estimate(b, parts)]))
            self.solve_times.append(time.perf_counter() - start)
        return out

    def _estimate(self, b: int, parts: np.ndarray) -> np.ndarray:
        """The disturbance force ``d`` after this step's update: the momentum the last plan
        predicted for now missed the measured one by ``dt (d_true - d)`` (thesis (3.3))."""
        warm, n = self._warm[b], self.n_dof
        if warm is None or self.disturbance_gain == 0.0:
            return self._disturbance[b]
        model = self.problem.model
        measured = np.asarray(model.momentum(parts[:n], parts[n:2 * n])).reshape(-1)
        predicted = np.asarray(model.momentum(warm["x"][n:2 * n], warm["x"][2 * n:3 * n])
                               ).reshape(-1)
        d = self._disturbance[b] + self.disturbance_gain * (measured - predicted) / self.sample_time
        # a disturbance beyond the action bound cannot be rejected: keep the estimate within it
        self._disturbance[b] = np.clip(d, -self.action_scale, self.action_scale)
        return self._disturbance[b]

    def _solve_row(self, b: int, params: np.ndarray) -> np.ndarray:
        """The first force of the optimal plan from the state and reference ``params``."""
        pb, n = self.problem, self.n_dof
        warm = self._warm[b]
        if warm is None:
            args = {"x0": pb.reference_guess(params)}
        else:
            args = {"x0": pb.shift(warm["x"], pb.width), "lam_x0": pb.shift(warm["lam_x"], pb.width),
                    "lam_g0": pb.shift(warm["lam_g"], pb.g_width)}
        sol = pb.solver(p=params, lbx=pb.lbx, ubx=pb.ubx, lbg=0.0, ubg=0.0, **args)
        if not pb.solver.stats()["success"]:
            self.solver_failures += 1
        x = np.asarray(sol["x"]).reshape(-1)
        if not np.all(np.isfinite(x)):  # keep nothing of a diverged solve
            self._warm[b] = None
            return np.zeros(n)
        self._warm[b] = {"x": x, "lam_x": np.asarray(sol["lam_x"]).reshape(-1),
                         "lam_g": np.asarray(sol["lam_g"]).reshape(-1)}
        return np.clip(x[:n], -1.0, 1.0) * self.action_scale
