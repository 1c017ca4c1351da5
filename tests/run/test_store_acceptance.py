"""What the store accepts as a run, in both directions: a run whose files agree with each other and with its
place is read with its key and numbers; one that disagrees is `corrupt` with a reason naming the file and the
disagreement, counted, never dropped and never trusted."""

import json
import os
import platform
import subprocess

import pytest

from conftest import write_finished_run
from suite.run import store


def _edit(path, **change):
    data = json.loads(path.read_text())
    for key, value in change.items():
        if isinstance(value, dict) and isinstance(data.get(key), dict):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    path.write_text(json.dumps(data))


def _only(results):
    [row] = store.load_runs(results).to_dict("records")
    return row


def _placed(results, seed=0):
    """A finished run whose config.json names the run its directory holds."""
    run_dir = write_finished_run(results, "Hopper-v5", "td3", seed, [0, 1, 2, 3])
    _edit(run_dir / "config.json", run={"profile": "quick", "env": "Hopper-v5", "seed": seed},
          method={"name": "td3", "display": "TD3 (ours)"})
    return run_dir


def test_a_run_whose_files_agree_is_read_with_its_key_and_numbers(tmp_path):
    """Catches: a field read from the wrong key of status.json or config.json, the algorithm or display lost."""
    run_dir = _placed(tmp_path)
    _edit(run_dir / "status.json", reason=None, starts=2, episodes_to_max_return=7)
    row = _only(tmp_path)
    assert {k: row[k] for k in ("profile", "env", "algo", "seed", "algorithm", "display", "state", "budget",
                                "unit", "env_steps", "episodes", "wall_time_s", "steps_per_second", "starts",
                                "episodes_to_max_return", "commit", "path")} == {
        "profile": "quick", "env": "Hopper-v5", "algo": "td3", "seed": 0, "algorithm": "td3",
        "display": "TD3 (ours)", "state": "done", "budget": 20_000, "unit": "steps", "env_steps": 15_000,
        "episodes": 10, "wall_time_s": 1.0, "steps_per_second": 15_000, "starts": 2, "episodes_to_max_return": 7,
        "commit": "abc123", "path": str(run_dir)}
    assert list(store.load_evaluations(tmp_path).return_mean) == [0, 1, 2, 3]


@pytest.mark.parametrize("field, value, named", [
    ("profile", "paper", "profile 'paper' (its directory: 'quick')"),
    ("env", "Walker2d-v5", "env 'Walker2d-v5' (its directory: 'Hopper-v5')"),
    ("name", "ddpg", "method 'ddpg' (its directory: 'td3')"),
    ("seed", 3, "seed '3' (its directory: '0')"),
])
def test_a_config_that_describes_another_run_than_its_directory_is_corrupt_and_names_the_field(tmp_path, field,
                                                                                             value, named):
    """A copied or renamed run. Catches: a field compared with the wrong part of the path, the seed compared
    as a number with the directory's text (every run corrupt) or not at all."""
    run_dir = _placed(tmp_path)
    assert _only(tmp_path)["state"] == "done"
    _edit(run_dir / "config.json", **({"method": {"name": value}} if field == "name" else {"run": {field: value}}))
    row = _only(tmp_path)
    assert row["state"] == "corrupt"
    assert row["reason"] == f"{run_dir / 'config.json'} describes another run than its directory: {named}"


def test_the_stores_layout_names_each_run_and_a_directory_that_is_no_seed_is_skipped_with_a_warning(tmp_path,
                                                                                                    capsys):
    """Catches: the seed read from the wrong part of `seed-<n>`, a skipped directory ending the walk (the runs
    after it lost), a key whose seed is not the directory's."""
    for seed in (0, 12):
        write_finished_run(tmp_path, "Hopper-v5", "td3", seed, [0, 1])
    for name in ("seed-1-2", "seed-x"):
        odd = tmp_path / "quick" / "Hopper-v5" / "td3" / name
        odd.mkdir()
        (odd / "status.json").write_text('{"state": "done"}')
    write_finished_run(tmp_path, "Walker2d-v5", "td3", 3, [0, 1])
    keys = [key for key, _ in store.iter_run_dirs(tmp_path)]
    assert keys == [store.RunKey("quick", "Hopper-v5", "td3", 0), store.RunKey("quick", "Hopper-v5", "td3", 12),
                    store.RunKey("quick", "Walker2d-v5", "td3", 3)]
    warned = capsys.readouterr().err
    assert "seed-1-2: not a seed-<n> directory" in warned and "seed-x: not a seed-<n> directory" in warned


def test_nested_runs_are_found_at_any_depth_keyed_by_their_config_or_else_by_their_place(tmp_path):
    """A tuning study's trials. Catches: nested runs looked for at the store's depth only, the walk ended
    after the first, a config's key ignored, an unreadable config ending the walk instead of naming the run."""
    for trial, seed in (("trial-0", 4), ("trial-1", 5)):
        run_dir = tmp_path / "tune" / "study" / "Hopper-v5" / trial / f"seed-{seed}"
        run_dir.mkdir(parents=True)
        store.write_json(run_dir / "config.json", {"run": {"profile": "tune", "env": "Hopper-v5", "seed": seed}})
    broken = tmp_path / "tune" / "study" / "Hopper-v5" / "trial-2" / "seed-6"
    broken.mkdir(parents=True)
    (broken / "config.json").write_text("{not json")
    shallow = tmp_path / "trial-9" / "seed-7"                  # two levels down: a copied trial
    shallow.mkdir(parents=True)
    store.write_json(shallow / "config.json", {"run": {"profile": "tune", "env": "Pendulum-v1", "seed": 7}})
    assert [key for key, _ in store.iter_run_dirs(tmp_path, nested=True)] == [
        store.RunKey("tune", "Pendulum-v1", "trial-9", 7),
        store.RunKey("tune", "Hopper-v5", "trial-0", 4), store.RunKey("tune", "Hopper-v5", "trial-1", 5),
        store.RunKey("study", "Hopper-v5", "trial-2", 6)]
    assert list(store.iter_run_dirs(tmp_path)) == []           # none at the store's own depth
    assert len(store.load_runs(tmp_path, nested=True)) == 4 and store.load_runs(tmp_path).empty
    assert store.read_runs(tmp_path).runs.empty


@pytest.mark.parametrize("config, reason", [
    ([1, 2], "config.json holds a list ([1, 2]), not a run's configuration"),
    ({"run": 5}, "config.json holds a table ({'run': 5}), not a run's configuration"),
    ({"provenance": {}}, "config.json holds a table ({'provenance': {}}), not a run's configuration"),
])
def test_a_config_that_is_no_runs_configuration_makes_the_run_corrupt(tmp_path, config, reason):
    """Catches: either check of the configuration's shape dropped (the run then fails later, on another
    reason, or is read as done)."""
    run_dir = _placed(tmp_path)
    (run_dir / "config.json").write_text(json.dumps(config))
    row = _only(tmp_path)
    assert row["state"] == "corrupt" and reason in row["reason"], row["reason"]


def test_a_status_without_its_config_is_corrupt_and_names_the_way_back(tmp_path):
    run_dir = _placed(tmp_path)
    (run_dir / "config.json").unlink()
    row = _only(tmp_path)
    assert row["state"] == "corrupt" and row["reason"] == store.LOST_CONFIG.format(run_dir=run_dir)
    assert "--retry-failed" in row["reason"]


def _dead_pid() -> int:
    child = subprocess.Popen(["true"])
    child.wait()
    return child.pid


def test_a_live_runs_process_is_only_asked_whether_it_lives(tmp_path):
    """Catches: the probe sending a real signal (SIGHUP ends a run started without nohup) instead of 0."""
    import signal
    child = subprocess.Popen(["sleep", "30"], preexec_fn=lambda: signal.signal(signal.SIGHUP, signal.SIG_DFL))
    try:
        assert store.alive_here({"host": platform.node(), "pid": child.pid})
        with pytest.raises(subprocess.TimeoutExpired):      # it lives on: the probe did not end it
            child.wait(timeout=0.5)
    finally:
        child.kill()
        child.wait()


@pytest.mark.parametrize("status, state", [
    ({"host": platform.node(), "pid": os.getpid()}, "running"),
    ({"host": platform.node(), "pid": "dead"}, "stale"),
    ({"host": "another-machine", "pid": "dead"}, "running"),      # its process can be seen only there
    ({"host": platform.node()}, "running"),
])
def test_a_running_run_whose_process_is_gone_here_is_stale_and_any_other_stays_running(tmp_path, status, state):
    """Catches: a live run called stale (the matrix would run it twice), a dead one called running (never
    resumed), a run of another host judged by a pid of this one."""
    run_dir = _placed(tmp_path)
    if status.get("pid") == "dead":
        status = {**status, "pid": _dead_pid()}
    (run_dir / "status.json").write_text(json.dumps({"state": "running", "env_steps": 5, **status}))
    assert _only(tmp_path)["state"] == state
    assert store.alive_here(status) is (state == "running")


@pytest.mark.parametrize("table, reason", [
    ("step,episode\n0,0\n5000,1\n10000,2\n15000,3\n", "eval.csv has no return_mean column (its columns: step, episode)"),
    ("step,episode,return_mean\n0,0,0\n5000,1,1\n10000,2,nan\n15000,3,3\n",
     "eval.csv: return_mean in row 3 is 'nan', not a finite number"),
    ("step,episode,return_mean\n0,0,0\n5000,1,x\n", "eval.csv: return_mean in row 2 is 'x', not a finite number"),
    ("step,episode,return_mean\n0,0,0\n5000,1,1\n10000,2,2\n",
     "eval.csv has 3 rows, but the finished run recorded 4: the file was cut or changed after it was written"),
    ('step,"episode\n', "eval.csv is not a readable table"),
])
def test_a_finished_runs_evaluations_are_trusted_only_whole_and_finite(tmp_path, table, reason):
    """Catches: a damaged eval.csv of a done run reaching the report's numbers: a column lost, a NaN, text, a
    row cut (the status records how many it wrote)."""
    run_dir = _placed(tmp_path)
    _edit(run_dir / "status.json", evaluations=4)
    assert _only(tmp_path)["state"] == "done"
    (run_dir / "eval.csv").write_text(table)
    row = _only(tmp_path)
    assert row["state"] == "corrupt" and reason in row["reason"], row["reason"]
    assert store.load_evaluations(tmp_path).empty


def test_an_unfinished_runs_table_is_not_judged_and_an_empty_or_absent_one_is_nothing(tmp_path):
    """Catches: a partial run's half-written eval.csv making it corrupt, an empty table read as a damaged one,
    a link followed."""
    run_dir = _placed(tmp_path)
    (run_dir / "eval.csv").write_text("step,episode,return_mean\n0,0,nan\n")
    _edit(run_dir / "status.json", state="stopped")
    assert _only(tmp_path)["state"] == "stopped"
    (run_dir / "eval.csv").write_text("")
    assert store.read_table(run_dir, "eval.csv") is None
    (run_dir / "eval.csv").unlink()
    assert store.read_table(run_dir, "eval.csv") is None
    (tmp_path / "elsewhere.csv").write_text("step,episode,return_mean\n0,0,1\n")
    (run_dir / "eval.csv").symlink_to(tmp_path / "elsewhere.csv")
    with pytest.raises(store.UnreadableFile, match="is a symbolic link"):
        store.read_table(run_dir, "eval.csv")


def test_the_evaluations_of_a_store_are_one_tidy_table_keyed_per_row_and_a_damaged_one_is_skipped_by_name(
        tmp_path, capsys):
    """Catches: a damaged table ending the read (the runs after it lost), rows keyed by the wrong run or an
    index that repeats (pandas' concatenation keeps each frame's), the report's and `load_evaluations`' tables
    differing."""
    damaged = write_finished_run(tmp_path, "Hopper-v5", "td3", 0, [0, 1])
    (damaged / "eval.csv").write_text("step,episode,return_mean\n0,0,inf\n5000,1,1\n")
    write_finished_run(tmp_path, "Hopper-v5", "td3", 1, [10, 11])
    write_finished_run(tmp_path, "Walker2d-v5", "ddpg", 2, [20, 21, 22])
    evaluations = store.load_evaluations(tmp_path)
    assert f"skipping {damaged}: {damaged / 'eval.csv'}: return_mean in row 1 is 'inf'" in capsys.readouterr().err
    assert evaluations[["env", "algo", "seed", "step", "return_mean"]].values.tolist() == [
        ["Hopper-v5", "td3", 1, 0, 10], ["Hopper-v5", "td3", 1, 5000, 11],
        ["Walker2d-v5", "ddpg", 2, 0, 20], ["Walker2d-v5", "ddpg", 2, 5000, 21], ["Walker2d-v5", "ddpg", 2, 10000, 22]]
    assert list(evaluations.index) == [0, 1, 2, 3, 4] and set(evaluations.profile) == {"quick"}
    read = store.read_runs(tmp_path)
    assert read.evaluations.equals(evaluations)
    assert sorted(read.runs.state) == ["corrupt", "done", "done"]


def test_a_config_that_names_no_algorithm_is_its_methods_and_one_without_a_budget_is_corrupt_by_that_key(tmp_path):
    """Catches: the algorithm of an older config (no `algo`) left empty, a missing field's reason losing the
    kind of error (`KeyError: 'budget'`); a table no reader checks read as anything but itself."""
    run_dir = _placed(tmp_path)
    config = json.loads((run_dir / "config.json").read_text())
    del config["run"]["algo"]
    (run_dir / "config.json").write_text(json.dumps(config))
    assert _only(tmp_path)["algorithm"] == "td3"
    del config["run"]["budget"]
    (run_dir / "config.json").write_text(json.dumps(config))
    assert _only(tmp_path)["reason"] == "KeyError: 'budget'"
    (run_dir / "probe.csv").write_text("a,b\n1,x\n")
    assert store.read_table(run_dir, "probe.csv").values.tolist() == [[1, "x"]]


def test_a_variants_run_is_keyed_by_the_variant_and_names_its_algorithm(tmp_path):
    """Catches: the algorithm column read from the directory (a variant's name) instead of the config."""
    write_finished_run(tmp_path, "Hopper-v5", "td3-wide", 0, [0, 1])
    _edit(tmp_path / "quick" / "Hopper-v5" / "td3-wide" / "seed-0" / "config.json", run={"algo": "td3"})
    row = _only(tmp_path)
    assert (row["algo"], row["algorithm"], row["state"]) == ("td3-wide", "td3", "done")
