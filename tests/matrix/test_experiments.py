"""Experiments as data: named variants beside their base, experiment files, and a matrix that never takes
a stored run with another configuration for one of its own."""

import json
from pathlib import Path

import pandas as pd
import pytest

from conftest import suite_cli
from suite.core.errors import UsageError
from suite.matrix import experiment

TINY = ["actor_hidden=[16]", "critic_hidden=[16]"]


def test_a_one_off_budget_is_a_conflict_for_the_matrix_not_a_finished_run(results):
    suite_cli("run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--steps", "600", "--profile", "smoke",
              "--results", str(results), check=True)
    matrix = ["run", "--all", "--profile", "smoke", "--envs", "InvertedPendulum-v5", "--algos", "td3",
              "--seeds", "0", "--results", str(results)]
    dry = suite_cli(*matrix, "--dry-run", check=True)
    assert " conflict " in dry.stdout and " done " not in dry.stdout
    assert "differs in: budget" in dry.stderr and "--name" in dry.stderr
    stored = (results / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0" / "eval.csv").read_bytes()
    ran = suite_cli(*matrix)
    assert ran.returncode == 1 and "conflict" in ran.stderr
    assert (results / "smoke" / "InvertedPendulum-v5" / "td3" / "seed-0" / "eval.csv").read_bytes() == stored
    status = suite_cli("status", "--experiment", "paper", "--profile", "smoke", "--results", str(results))
    assert "InvertedPendulum-v5/td3/seed-0" in status.stdout and "conflict" in status.stdout


def test_a_variant_is_stored_beside_its_base_and_both_are_reported(results, tmp_path):
    common = ["--env", "InvertedPendulum-v5", "--profile", "smoke", "--results", str(results)]
    suite_cli("run", "--algo", "amtd", *common, "--set", *TINY, check=True)
    suite_cli("run", "--algo", "amtd", *common, "--name", "amtd-random", "--display", "amtd, random",
              "--set", *TINY, "selection=random", check=True)
    variant_dir = results / "smoke" / "InvertedPendulum-v5" / "amtd-random" / "seed-0"
    config = json.loads((variant_dir / "config.json").read_text())
    assert config["method"] == {"name": "amtd-random", "algo": "amtd", "display": "amtd, random",
                                "overrides": {"actor_hidden": "[16]", "critic_hidden": "[16]",
                                              "selection": "random"}}
    assert config["run"]["algo"] == "amtd" and config["run"]["algo_config"]["selection"] == "random"
    spec = tmp_path / "mine.toml"
    spec.write_text('profile = "smoke"\n[methods.amtd-random]\nalgo = "amtd"\ndisplay = "amtd, random"\n'
                    'set = { selection = "random", actor_hidden = [16], critic_hidden = [16] }\n'
                    '[[matrix]]\nenvs = ["InvertedPendulum-v5"]\nmethods = ["amtd", "amtd-random"]\n'
                    '[[figures]]\nname = "fig_mine"\ntitle = "Mine"\nenvs = ["InvertedPendulum-v5"]\n'
                    'methods = ["amtd", "amtd-random"]\n')
    out = tmp_path / "report"
    suite_cli("report", "--experiment", str(spec), "--results", str(results), "--out", str(out), check=True)
    table = pd.read_csv(out / "table1.csv")
    assert sorted(table["method"]) == ["Active Multi-step TD", "amtd, random"]
    assert table["max_average_return"].notna().all()
    assert (out / "fig_mine.png").exists()


def test_a_plain_report_after_a_plain_run_shows_that_run(tmp_path):
    """No --profile on either command means the same profile; a run outside the paper's experiment (here any
    gymnasium id, at the profile's default budget) is listed among the other runs, not dropped."""
    suite_cli("run", "--algo", "td3", "--env", "Pendulum-v1", "--set", *TINY, "--results", "r", cwd=tmp_path,
              check=True)
    result = suite_cli("report", "--results", "r", cwd=tmp_path, check=True)
    assert "profile quick" in result.stdout
    index = (tmp_path / "reports" / "quick" / "README.md").read_text()
    assert "Other finished runs" in index and "Pendulum-v1" in index.split("Other finished runs")[1]


def test_experiment_files_name_the_bad_entry_and_the_valid_choices(tmp_path):
    cases = [('[[matrix]]\nenvs = ["Hopper-v5"]\nmethods = ["no-such-algorithm"]\n', "unknown method"),
             ('[[matrix]]\nenvs = ["Hopper-v5"]\nmethods = ["dqn"]\n', "cannot run on Hopper-v5"),
             ('profile = "huge"\n[[matrix]]\nenvs = ["Hopper-v5"]\nmethods = ["td3"]\n', "unknown profile"),
             ('colour = 1\n', "unknown key"),
             ('[[matrix]]\nenvs = ["Hopper-v5"]\nmethods = ["td3"]\ncompare = [["td3", "td3"]]\n',
              "must come before the first"), ('description = "no matrix"\n', "at least one [[matrix]]"),
             ('[methods.x]\ndisplay = "no algo"\n[[matrix]]\nenvs = ["Hopper-v5"]\nmethods = ["x"]\n', "needs algo"),
             ('[[matrix]]\nenvs = ["Hopper-v5"]\nmethods = ["td3", "ddpg"]\n[[claims]]\nenv = "Hopper-v5"\n'
              'method = "td3"\nbaseline = "ddpg"\npaper = "gain"\nfamily = ""\n', "family is a one-line name")]
    for text, message in cases:
        path = tmp_path / "bad.toml"
        path.write_text(text)
        with pytest.raises(UsageError, match=message.replace("[", r"\[")):
            experiment.load(path)
    result = suite_cli("run", "--all", "--experiment", "nonexistent", "--dry-run")
    assert result.returncode == 2 and "ablations" in result.stderr and "claims" in result.stderr


def test_the_shipped_experiments_load_and_plan(results):
    for name in ("paper", "ablations", "k-sweep", "claims", "discrete-equal-updates"):
        result = suite_cli("run", "--all", "--experiment", name, "--dry-run", "--results", str(results))
        assert result.returncode == 0, result.stderr
    claims = experiment.load("claims")
    assert claims.profile.name == "claims" and claims.seeds == (0, 1, 2, 3, 4)
    from suite.envs.registry import plan_env
    assert plan_env("Walker2d-v5", claims.profile).budget == 100_000
    assert plan_env("Walker2d-v5", claims.profile).eval_every == 5000


def test_a_method_the_report_code_never_heard_of_is_drawn_or_marked_missing(tmp_path, monkeypatch):
    """An algorithm registered here, in the test, and named by an experiment: its panel marks it missing."""
    from suite.methods import registry as algos
    from suite.report.build import build_report
    monkeypatch.setitem(algos.algorithms(), "td3-copy", algos.Algorithm(
        "td3-copy", "continuous", "baselines.td3:TD3", "TD3 (copy)", "TD3 under another name"))
    results = tmp_path / "results"
    suite_cli("run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--results",
              str(results), "--set", *TINY, check=True)
    chosen = experiment.parse({"profile": "smoke", "matrix": [{"envs": ["InvertedPendulum-v5"],
                                                               "methods": ["td3", "td3-copy"]}],
                               "figures": [{"name": "fig_x", "title": "X", "envs": ["InvertedPendulum-v5"],
                                            "methods": ["td3", "td3-copy"]}]}, "x")
    build_report(results, chosen, tmp_path / "out")
    index = (tmp_path / "out" / "README.md").read_text()
    assert "no finished run: InvertedPendulum: TD3 (copy)" in index
    assert (tmp_path / "out" / "fig_x.png").exists()


def test_provenance_is_clean_after_a_report_and_names_changed_code(tmp_path):
    """Results and reports are not code: writing them leaves the commit clean; a code change is named."""
    import importlib.util
    import subprocess
    repo = tmp_path / "repo"
    for folder in ("suite/run", "reports"):
        (repo / folder).mkdir(parents=True)
    (repo / "suite" / "x.py").write_text("a = 1\n")
    (repo / "suite" / "run" / "provenance.py").write_text((Path(__file__).resolve().parents[2] / "suite" / "run" / "provenance.py")
                                                  .read_text())
    (repo / "reports" / "index.md").write_text("old\n")
    git = lambda *args: subprocess.run(["git", "-c", "user.email=t@t", "-c", "user.name=t", *args], cwd=repo,
                                       check=True, capture_output=True)
    git("init", "-q")
    git("add", ".")
    git("commit", "-qm", "init")

    def state():
        spec = importlib.util.spec_from_file_location("provenance_copy", repo / "suite" / "run" / "provenance.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module.git_commit(), module.changed_code()

    (repo / "reports" / "index.md").write_text("a report was written\n")
    commit, changed = state()
    assert not commit.endswith("-dirty") and changed == []
    (repo / "suite" / "x.py").write_text("a = 2\n")
    commit, changed = state()
    assert commit.endswith("-dirty") and changed == ["suite/x.py"]


def test_env_kwargs_reach_gymnasium_are_stored_and_a_rejected_one_exits_2(results):
    common = ["run", "--algo", "td3", "--env", "Hopper-v5", "--profile", "smoke", "--steps", "300",
              "--results", str(results), "--set", *TINY]
    suite_cli(*common, "--name", "td3-no-termination", "--env-kwargs", "terminate_when_unhealthy=false",
              check=True)
    stored = json.loads((results / "smoke" / "Hopper-v5" / "td3-no-termination" / "seed-0" / "config.json")
                        .read_text())["run"]
    assert stored["env_kwargs"] == {"terminate_when_unhealthy": False}
    from suite.run.policy import stored_run
    from suite.envs.registry import make_env
    _, spec = stored_run(results / "smoke" / "Hopper-v5" / "td3-no-termination" / "seed-0")
    assert make_env(spec).unwrapped._terminate_when_unhealthy is False     # what gymnasium was given
    rejected = suite_cli(*common, "--env-kwargs", "colour=3")
    assert rejected.returncode == 2 and "rejects --env-kwargs" in rejected.stderr and "colour" in rejected.stderr


def test_docs_describe_every_key_the_experiment_parser_accepts_and_no_other():
    import re
    from conftest import ROOT
    from suite.matrix.experiment import KEYS
    rows = re.findall(r"^\| ([a-z.]+) \| `([a-z_]+)` \|", (ROOT / "docs" / "experiments.md").read_text(), re.M)
    documented = {}
    for table, key in rows:
        documented.setdefault(table, set()).add(key)
    assert documented == {table: set(keys) for table, keys in KEYS.items()}


def test_the_minimal_experiment_in_the_docs_parses():
    import re
    import tomllib
    from conftest import ROOT
    from suite.matrix import experiment
    block = re.search(r"```toml\n(.*?)```", (ROOT / "docs" / "experiments.md").read_text(), re.S).group(1)
    parsed = experiment.parse(tomllib.loads(block), "minimal")
    assert parsed.method_names() == ["td3", "ddpg"] and parsed.envs() == ["Hopper-v5"]
