"""Bad input gets one line naming the problem and exit 2 (a failed run exits 1), never a traceback, a silent
acceptance, or a half-written result: experiment files of the wrong shape, names and values a filesystem or a
run cannot use, and outputs that cannot be written."""

import json
import shutil
from pathlib import Path

import pytest

from conftest import suite_cli
from suite.core.errors import UsageError
from suite.matrix import experiment
from conftest import ARGS, ENV

BLOCK = '[[matrix]]\nenvs = ["CartPole-v1"]\nmethods = ["dqn"]\n'


def experiment_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "study.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, words", [
    ('[profile]\nname = "p"\nextends = "smoke"\nbudgets = 5\n' + BLOCK, "[profile] budgets must be a table"),
    ('[methods.x]\nalgo = "dqn"\nset = "lr=1"\n[[matrix]]\nenvs = ["CartPole-v1"]\nmethods = ["x"]\n',
     "[methods.x] set must be a table"),
    ("methods = 5\n" + BLOCK, "methods must be a table"),
    ("[methods]\nx = 5\n" + BLOCK, "[methods.x] must be a table"),
    ("matrix = 5\n", "matrix must be an array of tables"),
    (BLOCK + "env_kwargs = 5\n", "env_kwargs must be a table"),
    ("figures = [5]\n" + BLOCK, "figures must be an array of tables"),
    ("claims = [5]\n" + BLOCK, "claims must be an array of tables"),
    ("compare = 5\n" + BLOCK, "compare must be a list of pairs"),
    ("factorial = 5\n" + BLOCK, "[factorial] must be a table"),
    ("seeds = " + "[" * 5000 + "]" * 5000 + "\n" + BLOCK, "nested too deeply"),
    ("description = 5\n" + BLOCK, "description must be a string"),
    (BLOCK + '[[figures]]\nname = "f"\ntitle = 5\nenvs = ["CartPole-v1"]\n', "title must be a string"),
    ("seeds = [true]\n" + BLOCK, "seeds must be a non-empty list of seeds (integers >= 0)"),
    ('[[matrix]]\nenvs = ["CartPole-v1"]\nmethods = ["dqn"]\nseeds = [0, true]\n', "seeds must be a non-empty list"),
    (BLOCK + '[[figures]]\nname = "f"\nenvs = ["Acrobot-v1"]\nmethods = ["dqn"]\n',
     "unknown environment of figure 'f'"),
    (BLOCK + '[[figures]]\nname = "f"\nenvs = ["CartPole-v1"]\n[[figures]]\nname = "f"\nenvs = ["CartPole-v1"]\n',
     "two figures are named 'f'"),
])
def test_an_experiment_file_of_the_wrong_shape_is_one_error_naming_the_key(tmp_path, text, words):
    with pytest.raises(UsageError) as error:
        experiment.load(experiment_file(tmp_path, text))
    assert words in str(error.value)


def test_a_wrongly_typed_table_is_exit_2_and_one_line_on_the_command_line(tmp_path):
    path = experiment_file(tmp_path, "matrix = 5\n")
    result = suite_cli("run", "--all", "--experiment", str(path), "--dry-run", "--results", str(tmp_path / "r"))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_a_block_larger_than_the_run_limit_is_refused_before_a_method_is_built(tmp_path):
    names = [f"m{i}" for i in range(experiment.MAX_PLANNED_RUNS + 1)]
    tables = "".join(f'[methods.{name}]\nalgo = "dqn"\n' for name in names)
    path = experiment_file(tmp_path, tables + BLOCK)
    with pytest.raises(UsageError, match="defines 10,001 methods"):
        experiment.load(path)
    listed = ", ".join(f'"dqn-{i}"' for i in range(experiment.MAX_PLANNED_RUNS + 1))
    path = experiment_file(tmp_path, f'[[matrix]]\nenvs = ["CartPole-v1"]\nmethods = [{listed}]\n')
    with pytest.raises(UsageError, match="plan 30,003 runs"):    # the quick profile's 3 seeds
        experiment.load(path)                                  # refused before any unknown name is looked up


def test_a_100_kilobyte_value_is_cut_in_the_error(tmp_path):
    path = experiment_file(tmp_path, '[[matrix]]\nenvs = ["' + "x" * 100_000 + '"]\nmethods = ["dqn"]\n')
    with pytest.raises(UsageError) as error:
        experiment.load(path)
    assert len(str(error.value)) < 1_000 and "100,002 characters" in str(error.value)


def test_a_name_too_long_for_a_folder_is_refused_and_leaves_no_folder(tmp_path):
    results = tmp_path / "results"
    result = suite_cli("run", "--algo", "dqn", "--env", "CartPole-v1", "--episodes", "2", "--name", "a" * 300,
                       "--results", str(results))
    assert result.returncode == 2 and "300 bytes long" in result.stderr and "Traceback" not in result.stderr
    assert not results.exists()


@pytest.mark.parametrize("overrides, words", [
    (["gamma=0.9", "gamma=0.8"], "is given twice"),
    (["batch_size=1000000000000"], "exceeds buffer_size"),
    (["batch_size=5000", "buffer_size=10000"], "the run would learn nothing"),
])
def test_an_override_a_run_can_never_use_is_refused(tmp_path, overrides, words):
    result = suite_cli("run", *ARGS, "--results", str(tmp_path / "r"), "--set", *overrides)
    assert result.returncode == 2 and words in result.stderr, result.stderr
    assert not (tmp_path / "r").exists()


def test_dqn_learning_after_its_budget_is_refused(tmp_path):
    result = suite_cli("run", "--algo", "dqn", "--env", "CartPole-v1", "--profile", "smoke", "--episodes", "2",
                       "--results", str(tmp_path / "r"), "--set", "learning_starts=5000")
    assert result.returncode == 2 and "first updates after 5,000 environment steps" in result.stderr


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    results = tmp_path_factory.mktemp("finished")
    suite_cli("run", *ARGS, "--results", str(results), check=True)
    return results / "smoke" / ENV / "td3" / "seed-0"


def test_eval_with_a_negative_seed_is_a_usage_error(finished):
    result = suite_cli("eval", str(finished), "--seed", "-1")
    assert result.returncode == 2 and "--seed must be >= 0" in result.stderr


def test_eval_of_a_foreign_directory_with_a_config_json_names_what_it_lacks(tmp_path):
    (tmp_path / "model").mkdir()
    (tmp_path / "model" / "config.json").write_text('{"model_type": "bert"}')
    (tmp_path / "model" / "manifest.json").write_text("{}")
    result = suite_cli("eval", str(tmp_path / "model"))
    assert result.returncode == 2 and "is not a run's configuration" in result.stderr
    assert "Traceback" not in result.stderr


def test_eval_of_a_checkpoint_under_another_environment_is_refused_as_another_runs(finished, tmp_path):
    copy = tmp_path / "smoke" / "Hopper-v5" / "td3" / "seed-0"
    shutil.copytree(finished, copy)
    config = json.loads((copy / "config.json").read_text())
    config["run"]["env"] = "Hopper-v5"
    (copy / "config.json").write_text(json.dumps(config))
    result = suite_cli("eval", str(copy), "--episodes", "1")
    assert result.returncode == 1 and "does not fit the td3 agent on Hopper-v5" in result.stderr
    assert "Traceback" not in result.stderr


def test_report_out_naming_a_file_is_refused_before_anything_is_read(finished, tmp_path):
    (tmp_path / "a-file").write_text("mine\n")
    result = suite_cli("report", "--results", str(finished.parents[3]), "--profile", "smoke", "--out",
                       str(tmp_path / "a-file"))
    assert result.returncode == 2 and "is a file, not a folder" in result.stderr
    assert (tmp_path / "a-file").read_text() == "mine\n"


def test_an_interrupted_report_leaves_the_previous_one_whole(finished, tmp_path, monkeypatch):
    from suite.report import build
    from suite.report.sections import header
    results, out = finished.parents[3], tmp_path / "report"
    chosen = experiment.load(None).with_profile("smoke")
    build.build_report(results, chosen, out)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    monkeypatch.setattr(header, "write", interrupted)           # every report writes its header
    with pytest.raises(KeyboardInterrupt):
        build.build_report(results, chosen, out)
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["report"]          # no staging folder left behind


def test_a_viewer_that_cannot_be_reached_does_not_fail_a_finished_run(tmp_path):
    result = suite_cli("run", "--algo", "dqn", "--env", "CartPole-v1", "--profile", "smoke", "--episodes", "2",
                       "--results", str(tmp_path / "r"), "--rerun", "connect", "--rerun-addr",
                       "rerun+http://127.0.0.1:9/proxy")
    assert result.returncode == 0, result.stderr
    assert "did not receive this run's data" in result.stdout
    status = json.loads((tmp_path / "r" / "smoke" / "CartPole-v1" / "dqn" / "seed-0" / "status.json").read_text())
    assert status["state"] == "done"
