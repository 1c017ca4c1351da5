"""`suite report` on a synthetic results store with hand-computed answers."""

from pathlib import Path

import pandas as pd

from conftest import SYNTHETIC_CURVES, suite_cli, write_finished_run as write_run
from suite.run import store


def test_report_of_an_absent_profile_exits_2(synthetic, tmp_path):
    result = suite_cli("report", "--results", str(synthetic), "--profile", "paper", "--out", str(tmp_path / "r"))
    assert result.returncode == 2 and "no runs of profile 'paper'" in result.stderr and "quick" in result.stderr
    assert "nothing to report; `suite run --all --profile paper` runs it" in result.stderr, result.stderr
    assert result.stderr.count("\n") == 1 and not (tmp_path / "r").exists()


def test_the_report_lists_the_planned_runs_not_yet_started(synthetic, tmp_path):
    """Six runs planned (amtd and td3 × seeds 0–2), five stored (td3 seed 2 as running) beside a ddpg run
    outside the plan: the README counts the planned runs finished and names the running one and the one never
    started."""
    from suite.matrix import experiment
    from suite.report.build import build_report
    status = synthetic / "quick" / "Hopper-v5" / "td3" / "seed-2" / "status.json"
    store.write_json(status, {**store.read_status(status.parent), "state": "running"})
    chosen = experiment.parse({"profile": "quick", "seeds": [0, 1, 2],
                               "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"]}]}, "progress-test")
    build_report(synthetic, chosen, tmp_path / "report")
    readme = (tmp_path / "report" / "README.md").read_text()
    assert "Finished: 4 of the experiment's 6 planned runs" in readme
    assert "- Hopper-v5/td3/seed-2: running" in readme
    assert "- not started (1): Hopper-v5/amtd/seed-2" in readme


def test_the_report_warns_when_methods_were_run_on_different_tasks(synthetic, tmp_path):
    """td3 on Hopper and Walker2d, amtd on Hopper only: their IQMs are over different tasks, and the index says so.
    Planned on Hopper only, td3's Walker2d runs stay out of the statistics and are shown as other runs."""
    from suite.matrix import experiment
    from suite.report.build import build_report
    write_run(synthetic, "Walker2d-v5", "td3", 0, [0, 100, 200, 300])
    write_run(synthetic, "Walker2d-v5", "td3", 1, [0, 200, 300, 400])
    blocks = [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"]}, {"envs": ["Walker2d-v5"], "methods": ["td3"]}]
    warning = "The methods of a group were not all run on the same tasks"
    build_report(synthetic, experiment.parse({"profile": "quick", "matrix": blocks}, "tasks-test"), tmp_path / "two")
    assert warning in (tmp_path / "two" / "README.md").read_text()
    build_report(synthetic, experiment.parse({"profile": "quick", "matrix": blocks[:1]}, "tasks-test"), tmp_path / "one")
    readme = (tmp_path / "one" / "README.md").read_text()
    assert warning not in readme
    assert pd.read_csv(tmp_path / "one" / "aggregate.csv").set_index("algo").loc["td3", "tasks"] == 1
    assert set(pd.read_csv(tmp_path / "one" / "final_scores.csv").env) == {"Hopper-v5"}
    others = readme.split("## Other finished runs")[1].split("##")[0]       # a grid with a pair never run
    assert "| DDPG | **70.00** (1 seed, 15,000 steps) | — |" in others            # was a KeyError
    assert "| TD3 | — | **350.00 ± 70.71** (2 seeds, 15,000 steps) |" in others


def test_several_results_directories_are_reported_as_one_and_a_run_in_two_is_refused(synthetic, tmp_path):
    """td3 in one store, amtd and ddpg in another: one report with both Table 1 cells; the same run copied into
    both stores exits 2 naming the two copies."""
    import shutil
    first, second = tmp_path / "first", tmp_path / "second"
    shutil.copytree(synthetic / "quick" / "Hopper-v5" / "td3", first / "quick" / "Hopper-v5" / "td3")
    for algo in ("amtd", "ddpg"):
        shutil.copytree(synthetic / "quick" / "Hopper-v5" / algo, second / "quick" / "Hopper-v5" / algo)
    out = tmp_path / "report"
    suite_cli("report", "--results", str(first), str(second), "--profile", "quick", "--out", str(out), check=True)
    frame = pd.read_csv(out / "table1.csv").query("env == 'Hopper-v5'").set_index("algo")
    assert frame.loc["td3", "max_average_return"] == 300.0 and frame.loc["amtd", "max_average_return"] == 700.0
    shutil.copytree(synthetic / "quick" / "Hopper-v5" / "td3" / "seed-0", second / "quick" / "Hopper-v5" / "td3" / "seed-0")
    result = suite_cli("report", "--results", str(first), str(second), "--profile", "quick", "--out", str(out))
    assert result.returncode == 2 and "the same run is in two of the results directories" in result.stderr
    assert str(first / "quick" / "Hopper-v5" / "td3" / "seed-0") in result.stderr


def test_the_index_states_the_planned_seeds_beside_the_stored_ones(synthetic, tmp_path):
    """A smoke report once said "Seeds: 0" of a profile that plans three: the seeds planned come first."""
    from suite.matrix import experiment
    from suite.report.build import build_report
    chosen = experiment.parse({"profile": "quick", "seeds": [0, 1, 2, 3],
                               "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"]}]}, "seeds-test")
    build_report(synthetic, chosen, tmp_path / "r")
    assert "Seeds planned: 0, 1, 2, 3 (stored: 0, 1, 2)." in (tmp_path / "r" / "README.md").read_text()


def test_a_report_reads_each_file_of_its_runs_once_and_no_other_profiles_tables(synthetic, monkeypatch):
    """A done run's eval.csv is read to trust it and its curve is kept from that read; the episodes of runs of
    another profile (every other experiment of a shared store) are never read. Catches: the report reading
    every eval.csv twice, or the whole store's episodes.csv to keep the profile's."""
    from suite.matrix import experiment
    from suite.report import record
    episodes = [{"episode": i, "step": 1000 * i, "return": 1.0} for i in range(1, 11)]     # the 10 recorded
    for (algo, seed) in SYNTHETIC_CURVES:
        store.write_table(synthetic / "quick" / "Hopper-v5" / algo / f"seed-{seed}" / "episodes.csv", episodes)
    other = write_run(synthetic, "Hopper-v5", "td3", 0, [0, 1], profile="paper")
    store.write_table(other / "episodes.csv", episodes)
    reads = []
    real = store.read_bytes
    monkeypatch.setattr(store, "read_bytes", lambda path, *a, **k: reads.append(Path(path)) or real(path, *a, **k))
    chosen = experiment.parse({"profile": "quick", "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"]}]},
                              "reads-test")
    got = record.read([synthetic], chosen)
    assert len(got.done) == len(SYNTHETIC_CURVES) and len(got.evaluations) == sum(map(len, SYNTHETIC_CURVES.values()))
    assert len(got.episodes) == 10 * len(SYNTHETIC_CURVES)
    tables = [path for path in reads if path.suffix == ".csv"]
    assert len(tables) == len(set(tables)), sorted(tables)
    assert other / "episodes.csv" not in tables
