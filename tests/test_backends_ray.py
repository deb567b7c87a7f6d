"""The Ray backend on a local Ray instance with 2 CPUs: the leaderboard gives the same JSON
numbers as the process pool, bit for bit; a job that raises and a worker that dies mark
their episodes failed with the reason while the run completes; a tiny tuning runs on Ray
Tune with Optuna's sampler and picks the same trials as the process backend."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import pytest
import yaml
from backend_fakes import breaking_registry
from leaderboard_fakes import fake_config, fake_registry
from rich.console import Console

from octarm_gym.apps import cli
from octarm_gym.apps.backends import RayBackend
from octarm_gym.apps.commands import leaderboard as command
from octarm_gym.apps.leaderboard.config import parse_config
from octarm_gym.apps.leaderboard.runner import build_plan, run_episodes
from octarm_gym.apps.run_dirs import resolve_latest

pytestmark = [pytest.mark.slow, pytest.mark.ray]

ray = pytest.importorskip("ray")  # installed by the dev extra; absent only where Ray has no wheel

TESTS = Path(__file__).resolve().parent


@pytest.fixture(scope="module")
def local_ray():
    """One local Ray instance (2 CPUs) for the module; its workers import the test fakes."""
    path = os.pathsep.join(p for p in (str(TESTS), os.environ.get("PYTHONPATH")) if p)
    ray.init(num_cpus=2, include_dashboard=False, logging_level="WARNING",
             runtime_env={"env_vars": {"PYTHONPATH": path}})
    yield
    ray.shutdown()


def _quiet() -> Console:
    return Console(file=open(os.devnull, "w"), width=200)  # noqa: SIM115


def _numbers(out: Path) -> tuple:
    doc = json.loads((out / "leaderboard.json").read_text())
    return doc["summary"], doc["episodes"], doc["curves"], doc["metadata"]


def test_the_leaderboard_gives_the_same_numbers_on_ray_as_on_the_process_pool(local_ray,
                                                                              tmp_path):
    cfg_path = tmp_path / "lb.yaml"
    cfg_path.write_text(yaml.safe_dump(fake_config(), sort_keys=False))
    outs = {}
    for backend in ("process", "ray"):
        root = tmp_path / backend
        args = cli.build_parser().parse_args(
            ["leaderboard", "--config", str(cfg_path), "--no-progress", "--out", str(root),
             "--scenarios", "nominal", "mismatch", "--episodes", "2", "--policies",
             "p_control", "random", "flaky", "runaway", "--workers", "2", "--backend", backend])
        assert command.run(args, registry=fake_registry(extra=True), console=_quiet()) == 0
        outs[backend] = _numbers(resolve_latest(root))
    (s_p, e_p, c_p, m_p), (s_r, e_r, c_r, m_r) = outs["process"], outs["ray"]
    assert m_p["backend"] == "process" and m_r["backend"] == "ray" and m_r["complete"]
    assert len(e_r) == m_r["episodes_planned"] == 3 * 2 * 4 * 2
    # every number of every episode and every summary row, exactly (JSON text compared)
    assert json.dumps(e_r) == json.dumps(e_p)
    assert json.dumps(s_r) == json.dumps(s_p)
    assert json.dumps(c_r) == json.dumps(c_p)
    assert any(e["status"] == "error" for e in e_r)  # the flaky policy's errors are the same too


def test_a_raising_job_and_a_killed_worker_fail_their_episodes_and_the_run_goes_on(local_ray):
    registry = breaking_registry()
    cfg = parse_config(fake_config(), registry).select(
        registry, tasks=["tracking_sines"], scenarios=["nominal"],
        policies=["zero", "abort", "suicide", "p_control"], seeds=[0, 1, 2])
    plan = build_plan(cfg, registry)
    backend = RayBackend(max_in_flight=2).start()
    try:
        out = run_episodes(plan.specs, progress=False, backend=backend)
    finally:
        backend.close()
    assert not out.interrupted and len(out.results) == len(plan.specs) == 12
    by = {(r.policy, r.seed): r for r in out.results}
    aborted, killed = by[("abort", 1)], by[("suicide", 1)]
    assert aborted.errored and "JobAbort: aborted the job of seed 1" in aborted.metrics["error"]
    assert killed.errored and "Ray worker died" in killed.metrics["error"]
    others = [r for k, r in by.items() if k not in (("abort", 1), ("suicide", 1))]
    assert len(others) == 10 and not any(r.failed or r.errored for r in others)
    # the episodes after the dead worker ran on fresh workers: the same numbers as in-process
    again = run_episodes([s for s in plan.specs if s.policy == "suicide" and s.seed != 1],
                         workers=1, progress=False)
    assert [r.metrics for r in again.results] == [by[("suicide", s)].metrics for s in (0, 2)]


def test_a_tiny_tuning_on_ray_tune_picks_the_trials_the_process_backend_picks(local_ray,
                                                                             tmp_path):
    from agents_fakes import write_evaluated_config

    write_evaluated_config(tmp_path, 256)
    (tmp_path / "space.yml").write_text(
        "learning_rate: {type: float, low: 1.0e-4, high: 1.0e-3, log: true}\n"
        "policy_kwargs.net_arch: {type: categorical, choices: [[16, 16], [8]]}\n")
    code = cli.main(["tune", str(tmp_path / "tiny.yml"), "--trials", "2", "--space",
                     str(tmp_path / "space.yml"), "--out", str(tmp_path / "tune"),
                     "--backend", "ray", "--no-progress", "--seed", "3"])
    assert code == 0
    folder = resolve_latest(tmp_path / "tune")
    rows = list(csv.DictReader((folder / "trials.csv").open()))
    assert [r["trial"] for r in rows] == ["0", "1"]
    assert all(r["status"] == "finished" and r["objective"] for r in rows)
    assert json.loads((folder / "tune.json").read_text())["backend"] == "ray"
    best = max(rows, key=lambda r: float(r["objective"]))
    assert best["best"] == "True"
    best_cfg = yaml.safe_load((folder / "best.yml").read_text())["OctArm/ConfigTracking-v0"]
    assert best_cfg["learning_rate"] == float(best["learning_rate"])
    # Optuna's TPE with the same seed samples the same first trials as the process backend
    from octarm_gym.apps.tuning import load_space

    optuna = pytest.importorskip("optuna")
    study = optuna.create_study(direction="maximize",
                                sampler=optuna.samplers.TPESampler(seed=3))
    dists = load_space(str(tmp_path / "space.yml")).distributions()
    first = [study.ask(dists).params for _ in range(2)]
    assert [float(r["learning_rate"]) for r in rows] == [p["learning_rate"] for p in first]
