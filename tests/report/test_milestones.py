"""The milestones section: each claim compared on its runs cut at each budget point, hand-computed."""

import shutil
from pathlib import Path

import pandas as pd
import pytest

from suite.matrix import experiment
from suite.report.build import build_report, read_stored
from suite.report.sections import milestones
from conftest import write_finished_run as write_run

STEP = 100_000
# evaluations at 0, 100k, ..., 1M (11 points): amtd starts lower and ends level with td3
AMTD = {seed: [0] + [100 * i + 10 * seed for i in range(1, 6)] + [1000 + 10 * seed] * 5 for seed in range(3)}
TD3 = {seed: [0] + [400 + 100 * i + 10 * seed for i in range(1, 6)] + [1000 + 10 * seed] * 5 for seed in range(3)}

BUDGET = {"profile": {"name": "quick", "extends": "quick", "budgets": {"HalfCheetah-v5": 20_000}},
          "milestones": [300_000, 1_000_000],
          "matrix": [{"envs": ["HalfCheetah-v5"], "methods": ["amtd", "td3"]}],
          "claims": [{"env": "HalfCheetah-v5", "method": "amtd", "baseline": "td3", "paper": "gain"}]}


@pytest.fixture
def study(tmp_path) -> tuple[Path, experiment.Experiment]:
    results = tmp_path / "results"
    for seed in range(3):
        write_run(results, "HalfCheetah-v5", "amtd", seed, AMTD[seed], step=STEP)
        write_run(results, "HalfCheetah-v5", "td3", seed, TD3[seed], step=STEP)
    return results, experiment.parse(BUDGET, "budget")


def test_each_milestone_compares_the_final_scores_of_the_runs_cut_there(study):
    results, chosen = study
    found = milestones.table(read_stored(results, chosen)).set_index("milestone")
    # at 300k: each run's last three evaluations up to it are steps 100k-300k; amtd seed s: 200 + 10 s,
    # td3 seed s: 600 + 10 s → means 210 and 610, difference −400 (every resample of seeds gives −400 ± 20)
    at = found.loc[300_000]
    assert (at["mean"], at.baseline_mean, at.difference) == (pytest.approx(210), pytest.approx(610), pytest.approx(-400))
    assert at.ci_high < 0 and (at.seeds, at.baseline_seeds) == (3, 3)
    # Max Average Return up to 300k: the best of the seed-averaged curve, 310 vs 710
    assert (at.max_average_return, at.baseline_max_average_return) == (pytest.approx(310), pytest.approx(710))
    late = found.loc[1_000_000]
    assert late.difference == pytest.approx(0) and late.ci_low <= 0 <= late.ci_high


def test_the_report_says_whether_the_early_gap_closes(study, tmp_path):
    results, chosen = study
    build_report(results, chosen, tmp_path / "report")
    readme = (tmp_path / "report" / "README.md").read_text()
    assert "## The claims at each milestone" in readme
    assert "interval below zero" in readme and "interval includes zero" in readme
    assert "the gap below zero at the first milestone is not resolved at the last" in readme
    assert "as published" in readme and "9836.5 at 1,000,000 steps" in readme      # the paper's amtd, labelled
    assert pd.read_csv(tmp_path / "report" / "milestones.csv").milestone.tolist() == [300_000, 1_000_000]
    assert (tmp_path / "report" / "fig_milestones.png").stat().st_size > 0


def test_the_experiments_curves_dash_every_milestone_on_the_step_axis(study, tmp_path, monkeypatch):
    """The curves over the whole budget show where the smaller budgets stop (a dashed line at each milestone),
    whether or not both methods of a claim have finished runs: here td3 alone."""
    from suite.report import figures
    results, _ = study
    shutil.rmtree(results / "quick" / "HalfCheetah-v5" / "amtd")
    chosen = experiment.parse({**BUDGET, "figures": [{"name": "fig_hc", "envs": ["HalfCheetah-v5"]}]}, "budget")
    saved = {}
    monkeypatch.setattr(figures, "save", lambda fig, path: saved.setdefault(path.name, fig))
    build_report(results, chosen, tmp_path / "report")
    (ax,) = saved["fig_hc"].axes
    dashed = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
    assert [list(line.get_xdata()) for line in dashed] == [[300_000, 300_000], [1_000_000, 1_000_000]]
    assert ax.get_xlabel() == "environment steps (dashed: 300,000, 1,000,000)"
    assert [line.get_label() for line in ax.get_lines() if line.get_linestyle() == "-"] == ["TD3 (3 seeds)"]


def test_one_seed_against_two_is_compared_at_each_milestone_but_never_given_a_verdict(study, tmp_path):
    """Where the paper-budget study stands between sessions: a method's first seed beside two of the other's."""
    results, chosen = study
    for algo, seed in (("amtd", 1), ("amtd", 2), ("td3", 2)):
        shutil.rmtree(results / "quick" / "HalfCheetah-v5" / algo / f"seed-{seed}")
    build_report(results, chosen, tmp_path / "report")
    readme = (tmp_path / "report" / "README.md").read_text()
    assert "**not resolved (under 3 seeds of a method)**" in readme
    assert "(mean of 1 run) against TD3" in readme and "(mean of 2 runs)" in readme
    # at 300k: amtd seed 0 scores 200, td3 seeds 0 and 1 score 600 and 610
    assert "| 300,000 | 1 vs 2 | 200.0 vs 605.0 ± 7.1 | -405.0 [-410.0, -400.0] | 300.0 vs 705.0 |" in readme


def test_milestones_out_of_order_are_refused(tmp_path):
    from suite.core.errors import UsageError
    with pytest.raises(UsageError, match="milestones must be budget points in increasing order"):
        experiment.parse({"milestones": [1_000_000, 100_000],
                          "matrix": [{"envs": ["Hopper-v5"], "methods": ["td3"]}]}, "bad")
