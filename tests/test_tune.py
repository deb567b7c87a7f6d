"""``octarm tune`` on the process backend: a tiny search (3 trials of 256 steps) writes the
trial table, the best trial's config as a loadable YAML, and the search's record; Optuna's
sampler picks the values (the same ones for the same seed); search spaces are validated."""

from __future__ import annotations

import csv
import json

import pytest
import yaml
from agents_fakes import write_evaluated_config

from octarm_gym.agents.config import load_agent_config
from octarm_gym.apps import cli
from octarm_gym.apps.run_dirs import resolve_latest
from octarm_gym.apps.tuning import load_space, packaged_spaces, parse_space

optuna = pytest.importorskip("optuna")

SPACE = ("learning_rate: {type: float, low: 1.0e-4, high: 1.0e-3, log: true}\n"
         "n_epochs: {type: int, low: 1, high: 3}\n"
         "policy_kwargs.net_arch: {type: categorical, choices: [[16, 16], [8]]}\n")


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tune")
    write_evaluated_config(tmp, 256)
    (tmp / "space.yml").write_text(SPACE)
    code = cli.main(["tune", str(tmp / "tiny.yml"), "--trials", "3", "--space",
                     str(tmp / "space.yml"), "--out", str(tmp / "tune"), "--workers", "1",
                     "--seed", "5", "--no-progress"])
    assert code == 0
    return tmp, resolve_latest(tmp / "tune")


@pytest.mark.slow
@pytest.mark.training
def test_a_tiny_tuning_writes_the_trial_table_and_the_best_config(tuned):
    tmp, folder = tuned
    rows = list(csv.DictReader((folder / "trials.csv").open()))
    assert [r["trial"] for r in rows] == ["0", "1", "2"]
    assert all(r["status"] == "finished" for r in rows)
    assert all(r["objective"] == r["return"] for r in rows)  # --metric return, the default
    for r in rows:  # sampled inside the space, each trial a run directory of its own
        assert 1e-4 <= float(r["learning_rate"]) <= 1e-3 and r["n_epochs"] in ("1", "2", "3")
        assert r["policy_kwargs.net_arch"] in ("[16, 16]", "[8]")
        assert (folder / r["run_dir"] / "model.zip").is_file()
    best = max(rows, key=lambda r: float(r["objective"]))
    assert [r["best"] for r in rows].count("True") == 1 and best["best"] == "True"
    # best.yml: the base config with the best trial's values, loadable and trainable
    cfg = load_agent_config(folder / "best.yml")
    hp = cfg.hyperparams
    assert hp["learning_rate"] == float(best["learning_rate"])
    assert hp["n_epochs"] == int(best["n_epochs"])
    assert hp["policy_kwargs"]["net_arch"] == yaml.safe_load(best["policy_kwargs.net_arch"])
    assert hp["policy_kwargs"]["log_std_init"] == -2.0  # the rest of policy_kwargs is kept
    base = load_agent_config(tmp / "tiny.yml")
    assert cfg.policy_kwargs() == {**base.policy_kwargs(), "net_arch": hp["policy_kwargs"]
                                   ["net_arch"]}
    diffs = {d.split(".", 1)[1] for d in cfg.differences(base)}  # below the env id
    assert diffs - {"policy_kwargs", "policy_kwargs.net_arch", "policy_kwargs.log_std_init"} \
        <= {"learning_rate", "n_epochs"}  # (policy_kwargs: a mapping now, not a string)
    record = json.loads((folder / "tune.json").read_text())
    assert record["best"]["trial"] == int(best["trial"]) and record["trials_done"] == 3
    assert record["direction"] == "maximize" and record["sampler_seed"] == 5
    # the values are Optuna's TPE samples for seed 5, in the order asked (one at a time)
    study = optuna.create_study(direction="maximize",
                                sampler=optuna.samplers.TPESampler(seed=5))
    dists = load_space(str(tmp / "space.yml")).distributions()
    for r in rows:
        trial = study.ask(dists)
        assert float(r["learning_rate"]) == trial.params["learning_rate"]
        study.tell(trial, float(r["objective"]))


def test_the_packaged_search_spaces_fit_the_packaged_configs():
    from octarm_gym.apps.commands.tune import _check_space, _trial_config

    assert {"ppo", "sac"} <= set(packaged_spaces())
    for name in ("ppo_tracking", "sac_residual_tracking"):
        base = load_agent_config(name)
        space = load_space(base.algo)
        data = yaml.safe_load(open(base.source).read())
        _check_space(lambda v, d=data, b=base, s=space: _trial_config(d, b.source, b.name, [],
                                                                        s, v), space)


@pytest.mark.parametrize(("text", "why"), [
    ("lr: 3", "expected a mapping with 'type'"),
    ("lr: {type: uniform}", "type must be one of"),
    ("lr: {type: float, low: 1, high: 0}", "must be below high"),
    ("lr: {type: float, low: 0, high: 1, log: true}", "log scale needs low > 0"),
    ("lr: {type: int, low: 0.5, high: 3}", "integer low and high"),
    ("lr: {type: categorical, choices: []}", "non-empty list"),
    ("lr: {type: float, low: 0, high: 1, lo: 3}", "unknown key"),
    ("'a b': {type: float, low: 0, high: 1}", "not a config key"),
])
def test_bad_search_spaces_name_the_problem(text, why):
    with pytest.raises(ValueError, match=why):
        parse_space(yaml.safe_load(text))


def test_a_bad_search_space_file_names_file_line_and_key(tmp_path):
    path = tmp_path / "space.yml"
    path.write_text(SPACE.replace("n_epochs: {type: int, low: 1,", "n_epochs: {type: int, low: 1.5,"))
    with pytest.raises(ValueError, match=rf"^{path}:2: key 'n_epochs': an int distribution needs"):
        load_space(str(path))
    path.write_text(SPACE.replace("high: 1.0e-3", "high: .inf"))
    with pytest.raises(ValueError, match=rf"^{path}:1: key 'learning_rate.high': Input should be"):
        load_space(str(path))
