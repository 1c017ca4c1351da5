"""A report in a reader's order: what it found first, then the figures, then power and provenance; a smoke
report (a profile that measures nothing) marks no best and has no power section; with no run of the
experiment, its first line says so with the command that fills it, and it shows the profile's other runs only
(or, with nothing finished at all, one line and nothing written)."""

from conftest import suite_cli, write_finished_run
from suite.matrix import experiment
from suite.report.build import build_report

HOPPER = {"compare": [["amtd", "td3"]], "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"]}],
          "claims": [{"env": "Hopper-v5", "method": "amtd", "baseline": "td3", "paper": "gain"}],
          "figures": [{"name": "fig_hopper", "envs": ["Hopper-v5"]}]}


def runs(results, profile: str, budget: int, step: int) -> None:
    for seed in range(3):
        write_finished_run(results, "Hopper-v5", "amtd", seed, [0, 500, 600 + seed, 700], step, profile, budget)
        write_finished_run(results, "Hopper-v5", "td3", seed, [0, 100, 200 + seed, 300], step, profile, budget)


def test_a_report_opens_with_what_it_found_and_ends_with_power_and_provenance(tmp_path):
    runs(tmp_path / "results", "quick", 20_000, 5000)
    build_report(tmp_path / "results", experiment.parse({"profile": "quick", **HOPPER}, "order"), tmp_path / "out")
    readme = (tmp_path / "out" / "README.md").read_text()
    headings = ["## The paper's claims", "## Max Average Return (measured)", "## Figures",
                "## What more seeds would resolve", "## Code identity"]
    assert [readme.index(h) for h in headings] == sorted(readme.index(h) for h in headings)
    assert "**" in next(line for line in readme.splitlines() if line.startswith("| Active Multi-step TD |"))


def test_a_smoke_report_marks_no_best_and_has_no_power_section(tmp_path):
    runs(tmp_path / "results", "smoke", 1000, 250)
    build_report(tmp_path / "results", experiment.parse({"profile": "smoke", **HOPPER}, "smoke-order"), tmp_path / "out")
    readme = (tmp_path / "out" / "README.md").read_text()
    assert "## What more seeds would resolve" not in readme and not (tmp_path / "out" / "power.csv").exists()
    table = readme[readme.index("## Max Average Return (measured)"):readme.index("### The untrained policy")]
    assert "**" not in table and "Active Multi-step TD" in table


def test_with_no_run_of_the_experiment_the_report_says_so_first_and_shows_only_the_other_runs(tmp_path):
    write_finished_run(tmp_path / "results", "Pendulum-v1", "td3", 0, [0, 1, 2], profile="quick")   # not planned
    suite_cli("report", "--results", str(tmp_path / "results"), "--out", str(tmp_path / "out"), check=True)
    readme = (tmp_path / "out" / "README.md").read_text()
    first = [line for line in readme.splitlines() if line.strip()][1]
    assert first.startswith("**Nothing of this experiment is stored yet**: `suite run --all --profile quick` runs it")
    assert "Other finished runs" in readme and "missing" not in readme and "## Max Average Return" not in readme


def test_with_nothing_finished_and_nothing_planned_the_report_is_one_line_and_writes_nothing(tmp_path):
    run_dir = write_finished_run(tmp_path / "results", "Pendulum-v1", "td3", 0, [0, 1, 2], profile="quick")
    (run_dir / "status.json").write_text('{"state": "stopped", "env_steps": 10, "episodes": 1}')
    outcome = suite_cli("report", "--results", str(tmp_path / "results"), "--out", str(tmp_path / "out"))
    assert outcome.returncode == 2 and outcome.stdout == ""
    assert outcome.stderr.startswith("error: nothing to report: no stored run of experiment 'paper'")
    assert "suite run --all --profile quick" in outcome.stderr and not (tmp_path / "out").exists()
