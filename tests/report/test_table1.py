"""Table 1 of a report on a synthetic store: Max Average Return by hand, the best in bold, the published block
apart, the untrained evaluation beside each task."""

import pandas as pd
import pytest

from conftest import suite_cli, write_finished_run as write_run
from suite.report.metrics import Cell, max_average_return
from suite.run import store


def test_max_average_return_averages_seeds_point_by_point_excluding_the_untrained_point(synthetic):
    curves = store.load_evaluations(synthetic)
    td3 = max_average_return(curves[curves.algo == "td3"])
    # means at 5000, 10000, 15000: 200, 200, 300 → max 300 at 15000; sample std of (200, 400, 300) = 100
    # (the population std, ddof 0, would be 81.65)
    assert td3 == Cell(300.0, pytest.approx(100.0), 15000, 3, 15000)


def test_a_shorter_curve_limits_the_average_to_the_points_all_seeds_reached(synthetic):
    curves = store.load_evaluations(synthetic)
    amtd = max_average_return(curves[curves.algo == "amtd"])
    # common points 5000, 10000: means 600, 700 → 700 at 10000, sample std of (600, 800) = 141.42; 2 seeds
    assert (amtd.value, amtd.at_step, amtd.seeds) == (700.0, 10000, 2) and amtd.std == pytest.approx(141.4213562)


def test_report_marks_the_best_in_bold_and_labels_the_published_block(synthetic, tmp_path):
    out = tmp_path / "report"
    result = suite_cli("report", "--results", str(synthetic), "--profile", "quick", "--out", str(out), check=True)
    assert "README.md" in result.stdout
    table = (out / "table1.md").read_text()
    continuous = next(block for block in table.split("\n\n") if "Hopper" in block)   # one table per matrix block
    hopper = {line.split("|")[1].strip(): line.split("|")[3].strip() for line in continuous.strip().splitlines()[2:]}
    assert hopper["Active Multi-step TD"].startswith("**700.00 ± 141.42**") and "2 seeds" in hopper["Active Multi-step TD"]
    assert hopper["TD3"].startswith("300.00 ± 100.00") and "3 seeds" in hopper["TD3"]
    assert "missing" in table                                  # no run of HalfCheetah etc.
    frame = pd.read_csv(out / "table1.csv")
    assert frame.loc[frame.best, "algo"].tolist() == ["amtd"]
    assert "\\mathbf{700.00 \\pm 141.42}" in (out / "table1.tex").read_text()
    readme = (out / "README.md").read_text()
    assert "published" in readme and "3564.07 ± 114.74" in readme     # the paper's TD3 on Hopper, as published
    assert "measured" in readme and "abc123" in readme
    for name in ("fig_discrete", "fig_mujoco1", "fig_mujoco2", "fig_cliffwalking"):
        assert (out / f"{name}.png").stat().st_size > 0 and (out / f"{name}.pdf").stat().st_size > 0


def test_blocks_that_share_a_task_or_a_method_are_one_table1_with_the_best_over_all_of_them():
    """The reproduction's blocks: amtd and td3 on three tasks, ddpg on the same three, all three on four others,
    and the discrete four apart. Rendered per block, DDPG was bold on Hopper beside a higher amtd in another
    table; joined, the continuous seven are one table, the best per task over its three methods."""
    from suite.report.metrics import Cell
    from suite.report.tables import joined, render
    cell = lambda value: Cell(value=value, std=1.0, at_step=100, seeds=5, budget=1_000_000)   # the paper's
    continuous = {("Hopper-v5", "amtd"): cell(1032.9), ("Hopper-v5", "td3"): cell(953.7)}
    ddpg = {("Hopper-v5", "ddpg"): cell(939.9)}
    others = {("Ant-v5", "amtd"): cell(639.0), ("Ant-v5", "td3"): cell(570.2), ("Ant-v5", "ddpg"): None}
    discrete = {("CartPole-v1", "ac"): cell(87.4), ("CartPole-v1", "dqn"): cell(500.0)}
    ablation = {("Walker2d-v5", "amtd-random"): cell(1.0)}
    tables = joined([discrete, continuous, ddpg, ablation, others])
    assert tables == [discrete, continuous | ddpg | others, ablation]
    names = {"Hopper-v5": "Hopper", "Ant-v5": "Ant", "CartPole-v1": "CartPole", "Walker2d-v5": "Walker2d"}
    rows = render(tables[1], {"amtd": "AMTD", "td3": "TD3", "ddpg": "DDPG"}, names, "markdown").splitlines()
    assert rows[0] == "| Method | Hopper | Ant |"
    assert rows[2:] == ["| AMTD | **1032.90 ± 1.00** | **639.00 ± 1.00** |", "| TD3 | 953.70 ± 1.00 | 570.20 ± 1.00 |",
                        "| DDPG | 939.90 ± 1.00 | missing |"]
    assert joined([continuous, discrete, others | {("CartPole-v1", "ddpg"): cell(9.0)}]) == [
        continuous | discrete | others | {("CartPole-v1", "ddpg"): cell(9.0)}]     # one block joins two tables


def test_a_discrete_only_report_shows_no_published_continuous_table_and_no_nan_spread(tmp_path):
    from suite.matrix import experiment
    from suite.report.build import build_report
    results = tmp_path / "results"
    for algo, seed, returns in (("dqn", 0, [10, 200, 300, 400]), ("ac", 0, [10, 20, 30, 40])):
        write_run(results, "CartPole-v1", algo, seed, returns)
    chosen = experiment.parse({"profile": {"name": "quick", "extends": "quick", "budgets": {"CartPole-v1": 20_000}},
                               "compare": [["dqn", "ac"]],
                               "matrix": [{"envs": ["CartPole-v1"], "methods": ["dqn", "ac"]}]}, "discrete-only")
    build_report(results, chosen, tmp_path / "report")
    readme = (tmp_path / "report" / "README.md").read_text()
    assert "has none of this experiment's tasks" in readme and "Method (published)" not in readme
    assert not (tmp_path / "report" / "table1_published.md").exists()
    assert "± nan" not in readme


def test_the_untrained_evaluation_stands_beside_each_task(synthetic, tmp_path):
    from suite.matrix import experiment
    from suite.report.build import build_report
    write_run(synthetic, "Ant-v5", "td3", 0, [990, 700, 750, 760])       # ends below its own start
    write_run(synthetic, "Ant-v5", "td3", 1, [980, 1000, 1100, 1200])
    chosen = experiment.parse({"profile": {"name": "quick", "extends": "quick",
                                           "budgets": {"Ant-v5": 20_000, "Hopper-v5": 20_000}},
                               "matrix": [{"envs": ["Hopper-v5", "Ant-v5"], "methods": ["amtd", "td3"]}]}, "start")
    build_report(synthetic, chosen, tmp_path / "report")
    readme = (tmp_path / "report" / "README.md").read_text()
    line = next(l for l in readme.splitlines() if l.startswith("| Ant |") and "to" in l)
    assert "980.0 to 990.0" in line and line.endswith("| 1 of 2 |")
