"""`suite tune`: the search space, the objectives, and studies shared by workers that prune, crash and resume."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pandas as pd
import pytest
from optuna.trial import TrialState

from algorithms.amtd import AMTDConfig
from baselines.td3 import TD3Config
from conftest import ROOT, SMALL_NETS, suite_cli
from suite.core.errors import UsageError
from suite.report.metrics import area_under_curve
from suite.tune.space import build_space, parse_dimension, to_overrides
from suite.tune.study import trial_value

# Tiny trials: TD3-family runs of 1,000 steps on InvertedPendulum (smoke profile: evaluation every 500 steps).
TRIAL = ["--env", "InvertedPendulum-v5", "--profile", "smoke", "--set", *SMALL_NETS, "batch_size=32"]
"""A minibatch that K = 16 (the default space's largest) still fills within 1,000 steps."""


def tune(*args: str, results: Path) -> subprocess.CompletedProcess:
    return suite_cli("tune", *args, "--results", str(results), "--out", str(results / "out"))


def load(journal: Path, name: str) -> optuna.Study:
    return optuna.load_study(study_name=name, storage=optuna.storages.JournalStorage(
        optuna.storages.journal.JournalFileBackend(str(journal))))


def test_space_strings_are_parsed_and_checked_against_the_config():
    assert parse_dimension("beta=loguniform(1e-3, 10)").arguments == (1e-3, 10.0)
    assert parse_dimension("intervals=int(1,16)").name == "K"
    assert parse_dimension("selection=choice('score','random')").arguments == ("score", "random")
    assert to_overrides({"K": 5, "beta": 0.5}) == {"intervals": [5], "beta": 0.5}
    assert [d.name for d in build_space(AMTDConfig, None, [])] == ["K", "beta"]
    for bad, words in (("beta=lognormal(1,2)", "unknown distribution"), ("beta=loguniform(0,1)", "low > 0"),
                       ("beta=uniform(2,1)", "below high"), ("beta", "NAME=DISTRIBUTION"),
                       ("gamma=uniform(0.5,1.5)", "out of range"), ("nope=uniform(0,1)", "no field 'nope'"),
                       ("K=int(0,4)", "out of range")):
        with pytest.raises(UsageError, match=words):
            build_space(AMTDConfig, [], [bad])
    with pytest.raises(UsageError, match="default space"):
        build_space(TD3Config, None, [])


def test_bad_tune_input_exits_2_and_writes_nothing(tmp_path):
    results = tmp_path / "results"
    for args, words in ((["--space", "beta=lognormal(1,2)"], "unknown distribution"),
                        (["--sampler", "grid"], "finite space"),
                        (["--trials", "0"], "--trials"),
                        (["--storage", "nowhere"], "bad --storage"),
                        (["--set", "beta=0.5"], "both searched and fixed")):
        result = tune("--algo", "amtd", *TRIAL, "--steps", "1000", *args, results=results)
        assert result.returncode == 2 and words in result.stderr, (args, result.stderr)
    assert not results.exists()


def test_a_stored_study_with_another_definition_is_refused(tmp_path):
    journal = tmp_path / "study.journal"
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(journal)))
    study = optuna.create_study(study_name="taken", storage=storage, direction="maximize")
    study.set_user_attr("definition", {"algo": "td3", "env": "Hopper-v5"})
    result = tune("--algo", "amtd", *TRIAL, "--steps", "1000", "--storage", f"journal:{journal}", "--study", "taken",
                  results=tmp_path / "results")
    assert result.returncode == 2 and "different definition" in result.stderr and "algo" in result.stderr
    assert len(load(journal, "taken").trials) == 0


def test_objectives_by_hand():
    curve = [{"step": 0, "return_mean": 0.0}, {"step": 500, "return_mean": 10.0}, {"step": 1000, "return_mean": 20.0}]
    # trapezoids: (0+10)/2*500 + (10+20)/2*500 = 10000 over a span of 1000 → 10
    assert area_under_curve(curve, "step") == pytest.approx(10.0)
    other = [{"step": 0, "return_mean": 0.0}, {"step": 500, "return_mean": 30.0}, {"step": 1000, "return_mean": 0.0}]
    assert trial_value("auc", [curve, other], "step") == pytest.approx((10.0 + 15.0) / 2)
    # Max Average Return: seed means (10+30)/2 = 20 at 500 and (20+0)/2 = 10 at 1000, untrained point excluded
    assert trial_value("max-average-return", [curve, other], "step") == pytest.approx(20.0)


def test_two_workers_share_one_journal_study_and_run_exactly_the_requested_trials(tmp_path):
    results, journal = tmp_path / "results", tmp_path / "study.journal"
    command = [sys.executable, "-m", "suite", "tune", "--algo", "amtd", *TRIAL, "--steps", "1000", "--trials", "4",
               "--storage", f"journal:{journal}", "--study", "shared", "--pruner", "none",
               "--results", str(results), "--out", str(tmp_path / "out")]
    workers = [subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
               for _ in range(2)]
    outputs = [w.communicate(timeout=600)[0] for w in workers]
    assert [w.returncode for w in workers] == [0, 0], outputs
    study = load(journal, "shared")
    complete = [t for t in study.trials if t.state == TrialState.COMPLETE]
    assert len(complete) == 4 and not [t for t in study.trials if t.state == TrialState.RUNNING]
    for trial in complete:
        status = json.loads((Path(trial.user_attrs["results"]) / "smoke" / "InvertedPendulum-v5" / "amtd" / "seed-0"
                             / "status.json").read_text())
        assert status["state"] == "done" and status["env_steps"] == 1000
    assert {f"trial {t.number} complete" for t in complete} <= {line.split(":")[0] for o in outputs
                                                                for line in o.splitlines()}
    best = json.loads((tmp_path / "out" / "best.json").read_text())
    assert best["command"].startswith("suite run --algo amtd --env InvertedPendulum-v5") and "intervals=[" in best["command"]
    assert len(pd.read_csv(tmp_path / "out" / "trials.csv")) >= 4
    assert (tmp_path / "out" / "contour_K_beta.png").stat().st_size > 0


def test_the_median_pruner_stops_a_bad_trial_and_marks_its_run_pruned(tmp_path):
    results, journal = tmp_path / "results", tmp_path / "study.journal"
    storage = optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend(str(journal)))
    study = optuna.create_study(study_name="prune", storage=storage, direction="maximize")
    study.enqueue_trial({"actor_lr": 1e-3})   # learns: its running mean return climbs above the untrained one
    study.enqueue_trial({"actor_lr": 1e-9})   # its actor stays where it started, below the median from then on
    result = tune("--algo", "td3", *TRIAL, "--steps", "3000", "--space", "actor_lr=loguniform(1e-9,1e-2)",
                  "--trials", "2", "--storage", f"journal:{journal}", "--study", "prune", "--pruner", "median",
                  "--startup-trials", "1", results=results)
    assert result.returncode == 0, result.stdout + result.stderr
    states = [t.state for t in load(journal, "prune").trials]
    assert states == [TrialState.COMPLETE, TrialState.PRUNED]
    status = json.loads((results / "tune" / "prune" / "trial-1" / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0"
                         / "status.json").read_text())
    assert status["state"] == "pruned" and status["env_steps"] < 3000 and "pruned by the median pruner" in status["reason"]


def test_a_killed_worker_leaves_no_running_trial_and_the_study_completes(tmp_path):
    results, journal = tmp_path / "results", tmp_path / "study.journal"
    command = [sys.executable, "-m", "suite", "tune", "--algo", "amtd", *TRIAL, "--steps", "3000", "--trials", "2",
               "--storage", f"journal:{journal}", "--study", "crash", "--pruner", "none", "--checkpoint-every", "0",
               "--results", str(results), "--out", str(tmp_path / "out")]
    worker = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)
    status = results / "tune" / "crash" / "trial-0" / "smoke" / "InvertedPendulum-v5" / "amtd" / "seed-0" / "status.json"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        if status.exists() and json.loads(status.read_text()).get("env_steps", 0) >= 1000:
            break
        time.sleep(0.2)
    os.killpg(worker.pid, signal.SIGKILL)
    worker.wait()
    assert [t.state for t in load(journal, "crash").trials] == [TrialState.RUNNING]
    restarted = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert restarted.returncode == 0, restarted.stdout + restarted.stderr
    assert "trial 0 was interrupted" in restarted.stdout
    trials = load(journal, "crash").trials
    assert [t.state for t in trials].count(TrialState.COMPLETE) == 2
    assert not [t for t in trials if t.state == TrialState.RUNNING]
    assert trials[0].state == TrialState.FAIL and "interrupted" in trials[0].user_attrs["failed_reason"]
    retry = next(t for t in trials if t.user_attrs.get("retry_of") == 0)
    assert retry.params == trials[0].params and retry.state == TrialState.COMPLETE
    final = json.loads(status.read_text())
    assert final["state"] == "done" and final["starts"] == 2          # the retry resumed the killed run


def test_a_resumed_study_draws_new_parameters_and_the_same_ones_on_every_replay(tmp_path):
    """A sampler seeded once per process replayed its start-up suggestions after each restart (trials 8-10 of
    the first Walker2d study repeated trials 0-2): each trial's sampler is seeded from the study's size."""
    from suite.tune.study import TuneSpec, ask, open_study

    def draws(journal: Path) -> list[dict]:
        spec = TuneSpec(algo="amtd", env="Walker2d-v5", profile="quick", steps=30000, episodes=None, seeds=(0,),
                        dimensions=tuple(build_space(AMTDConfig, None, [])), fixed={}, study="s",
                        storage=f"journal:{journal}", sampler="tpe", pruner="median", objective="auc", trials=6,
                        results=tmp_path, sampler_seed=0)
        params = []
        for start in range(2):                        # a worker that stops after 3 trials, then a second start
            study = open_study(spec)
            for _ in range(3):
                trial = ask(study, spec)
                values = {d.name: d.suggest(trial) for d in spec.dimensions}
                study.tell(trial, float(values["K"]))
                params.append(values)
        return params

    first = draws(tmp_path / "a.journal")
    assert len({(p["K"], p["beta"]) for p in first}) == 6
    assert draws(tmp_path / "b.journal") == first


def test_the_report_names_trials_that_repeated_an_earlier_setting():
    from suite.tune.report import repeated_settings
    study = optuna.create_study(direction="maximize")
    for params, state in [({"K": 9}, TrialState.COMPLETE), ({"K": 3}, TrialState.FAIL), ({"K": 3}, TrialState.PRUNED),
                          ({"K": 9}, TrialState.COMPLETE), ({"K": 3}, TrialState.PRUNED)]:
        trial = study.ask()
        trial.suggest_int("K", params["K"], params["K"])
        study.tell(trial, 1.0 if state == TrialState.COMPLETE else None, state=state)
    assert repeated_settings(study) == [(3, 0), (4, 2)]


def test_the_tune_plots_name_the_objective_and_count_trials_in_whole_numbers():
    """Optuna labels every axis "Objective Value" and puts ticks at 0.5 trials: the report names the objective
    and its budget, and ticks trials at integers."""
    import matplotlib.pyplot as plt
    from suite.tune.report import relabel
    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.RandomSampler(seed=0))
    study.optimize(lambda t: t.suggest_int("K", 1, 16) + t.suggest_float("beta", 0.01, 100, log=True), n_trials=3)
    ax = optuna.visualization.matplotlib.plot_optimization_history(study)
    assert ax.get_ylabel() == "Objective Value" and any(not float(t).is_integer() for t in ax.get_xticks())
    relabel(ax.figure, "AUC of the evaluation return, 200 episodes", "AUC of the evaluation return", True)
    assert ax.get_ylabel() == "AUC of the evaluation return, 200 episodes"
    assert "AUC of the evaluation return" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert all(float(t).is_integer() for t in ax.get_xticks())
    plt.close(ax.figure)


def test_the_tune_readme_shows_its_plots_inline_with_what_each_measures(tmp_path):
    from suite.tune.report import write_outputs
    from suite.tune.space import build_space
    from suite.tune.study import TuneSpec
    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.RandomSampler(seed=0))
    for value in (3.0, 5.0, 4.0):
        trial = study.ask()
        trial.suggest_int("K", 1, 16)
        trial.suggest_float("beta", 0.01, 100, log=True)
        trial.report(value / 2, step=5)
        study.tell(trial, value)
    spec = TuneSpec(algo="amtd", env="Hopper-v5", profile="smoke", steps=2000, episodes=None, seeds=(0,),
                    dimensions=tuple(build_space(AMTDConfig, None, [])), fixed={},
                    study="s", storage="journal:x", sampler="random", pruner="median", objective="auc", trials=3,
                    results=tmp_path)
    write_outputs(study, spec, tmp_path / "out")
    readme = (tmp_path / "out" / "README.md").read_text()
    for name in ("history", "intermediate", "importances", "contour_K_beta"):
        assert f"![{name}]({name}.png)" in readme and (tmp_path / "out" / f"{name}.png").is_file()
    assert "AUC of the evaluation return (its mean over training) at 2000 steps" in readme
