"""The milestones section: each claim compared on its runs cut at each budget point, hand-computed."""

from pathlib import Path

import pandas as pd
import pytest

from suite.matrix import experiment
from suite.report.build import build_report, read_stored
from suite.report.sections import milestones
from test_report import write_run

STEP = 100_000
# evaluations at 0, 100k, ..., 1M (11 points): amtd starts lower and ends level with td3
AMTD = {seed: [0] + [100 * i + 10 * seed for i in range(1, 6)] + [1000 + 10 * seed] * 5 for seed in range(3)}
TD3 = {seed: [0] + [400 + 100 * i + 10 * seed for i in range(1, 6)] + [1000 + 10 * seed] * 5 for seed in range(3)}


@pytest.fixture
def study(tmp_path) -> tuple[Path, experiment.Experiment]:
    results = tmp_path / "results"
    for seed in range(3):
        write_run(results, "HalfCheetah-v5", "amtd", seed, AMTD[seed], step=STEP)
        write_run(results, "HalfCheetah-v5", "td3", seed, TD3[seed], step=STEP)
    chosen = experiment.parse({
        "profile": {"name": "quick", "extends": "quick", "budgets": {"HalfCheetah-v5": 20_000}},
        "milestones": [300_000, 1_000_000],
        "matrix": [{"envs": ["HalfCheetah-v5"], "methods": ["amtd", "td3"]}],
        "claims": [{"env": "HalfCheetah-v5", "method": "amtd", "baseline": "td3", "paper": "gain"}]}, "budget")
    return results, chosen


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


def test_milestones_out_of_order_are_refused(tmp_path):
    from suite.core.errors import UsageError
    with pytest.raises(UsageError, match="milestones must be budget points in increasing order"):
        experiment.parse({"milestones": [1_000_000, 100_000],
                          "matrix": [{"envs": ["Hopper-v5"], "methods": ["td3"]}]}, "bad")
