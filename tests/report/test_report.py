"""`suite report` on a synthetic results store with hand-computed answers."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import suite_cli, write_finished_run as write_run
from suite.report.metrics import Cell, max_average_return
from suite.run import store

# Hopper: td3 has seeds 0, 1, 2; amtd has seeds 0 and 1 only (a seed missing); amtd's seed 1 curve is shorter.
CURVES = {
    ("td3", 0): [0, 100, 300, 200],
    ("td3", 1): [0, 200, 100, 400],
    ("td3", 2): [0, 300, 200, 300],
    ("amtd", 0): [0, 500, 600, 900],
    ("amtd", 1): [0, 700, 800],
    ("ddpg", 0): [0, 50, 60, 70],
}


@pytest.fixture
def synthetic(tmp_path) -> Path:
    results = tmp_path / "results"
    for (algo, seed), returns in CURVES.items():
        write_run(results, "Hopper-v5", algo, seed, returns)
    return results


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


def test_the_selection_figure_is_drawn_from_a_stored_amtd_trace(synthetic, tmp_path):
    trace = [{"t": t, "interval": 4, "td_term": 1.0 + t % 4, "policy_term": 2.0, "score": 1.2 + t % 4,
              "selected": t % 4 == 3} for t in range(20)]
    (synthetic / "quick" / "Hopper-v5" / "amtd" / "seed-0" / "traces").mkdir()
    store.write_table(synthetic / "quick" / "Hopper-v5" / "amtd" / "seed-0" / "traces" / "episode-7.csv", trace)
    out = tmp_path / "report"
    suite_cli("report", "--results", str(synthetic), "--profile", "quick", "--out", str(out), check=True)
    assert (out / "fig_selection.png").stat().st_size > 0
    assert "fig_selection.png" in (out / "README.md").read_text()


def test_without_traces_no_selection_figure_is_claimed(synthetic, tmp_path):
    out = tmp_path / "report"
    suite_cli("report", "--results", str(synthetic), "--profile", "quick", "--out", str(out), check=True)
    assert not (out / "fig_selection.png").exists() and "fig_selection" not in (out / "README.md").read_text()


def test_report_of_an_absent_profile_exits_2(synthetic, tmp_path):
    result = suite_cli("report", "--results", str(synthetic), "--profile", "paper", "--out", str(tmp_path / "r"))
    assert result.returncode == 2 and "no runs of profile 'paper'" in result.stderr and "quick" in result.stderr


def test_a_claim_is_judged_by_the_interval_of_the_difference(synthetic, tmp_path):
    """amtd's final scores (666.7, and 750 from a shorter curve) lie above every td3 run's (200, 233.3, 266.7),
    but two seeds give no verdict, nor do three against three (the interval excludes zero, but the rank test's
    smallest p there is 0.10); with a fourth seed of each (500 and 200) the paper's claimed loss on Hopper is
    contradicted here (every amtd seed above every td3 seed: the exact p is 2/70 = 0.029 with the ties too; one claim,
    so Holm leaves it).
    Each verdict says what it compared: the final score, the budget and the seeds."""
    from suite.matrix import experiment
    from suite.report.build import build_report
    chosen = experiment.parse({"profile": "quick", "seeds": [0, 1, 2, 3], "compare": [["amtd", "td3"]],
                               "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"]}],
                               "claims": [{"env": "Hopper-v5", "method": "amtd", "baseline": "td3", "paper": "loss"}]},
                              "claims-test")
    claim_line = lambda out: next(l for l in (out / "README.md").read_text().splitlines()
                                  if l.startswith("| Active Multi-step TD loses to TD3 on Hopper"))
    build_report(synthetic, chosen, tmp_path / "two")
    line = claim_line(tmp_path / "two")
    assert "3063.05 ± 357.21 vs 3564.07 ± 114.74" in line            # the published numbers, labelled
    assert "708.3 ± 58.9 vs 233.3 ± 33.3 (2 vs 3 seeds)" in line and "**not resolved (under 3 seeds" in line
    assert "(final score at 20,000 steps, 2 vs 3 seeds)" in line
    assert ("**In short:** of the paper's 1 claim tested here (the final score at 20,000 steps, 2 vs 3 seeds, the rank "
            "test's p Holm-adjusted over the 1 claim; the paper's claims are about the Max Average Return at its own "
            "budget), 1 not resolved; all 1 exploratory.") in (tmp_path / "two" / "README.md").read_text()
    write_run(synthetic, "Hopper-v5", "amtd", 2, [0, 400, 500, 600])   # a third seed: final score 500
    build_report(synthetic, chosen, tmp_path / "three")
    line = claim_line(tmp_path / "three")
    assert "638.9 ± 127.3 vs 233.3 ± 33.3 (3 vs 3 seeds)" in line
    assert "| 0.100 (0.100) | **not resolved** (final score at 20,000 steps, 3 vs 3 seeds) |" in line
    readme = (tmp_path / "three" / "README.md").read_text()
    write_run(synthetic, "Hopper-v5", "amtd", 3, [0, 400, 500, 600])
    write_run(synthetic, "Hopper-v5", "td3", 3, [0, 100, 200, 300])
    build_report(synthetic, chosen, tmp_path / "four")
    line = claim_line(tmp_path / "four")
    assert "604.2 ± 125.0 vs 225.0 ± 31.9 (4 vs 4 seeds)" in line
    assert "| 0.029 (0.029) | **contradicted** (final score at 20,000 steps, 4 vs 4 seeds) |" in line
    assert "4 vs 4 seeds, the rank test's p Holm-adjusted over the 1 claim" in (tmp_path / "four" / "README.md").read_text()
    assert "), 1 contradicted; all 1 exploratory." in (tmp_path / "four" / "README.md").read_text()
    assert "P(Active Multi-step TD > TD3) = 1.00 averaged over tasks" in readme    # every amtd run above every td3 run
    assert "| Hopper | Active Multi-step TD | seed 0: 666.7, seed 1: 750.0, seed 2: 500.0 |" in readme
    assert "| Hopper | TD3 | seed 0: 200.0, seed 1: 233.3, seed 2: 266.7 |" in readme
    scores = pd.read_csv(tmp_path / "three" / "final_scores.csv")
    assert len(scores[scores.algo.isin(["amtd", "td3"])]) == 6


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


def test_the_context_figure_has_its_panels_in_the_experiments_order(tmp_path):
    from suite.report.declared_figures import context_figure
    episodes = pd.DataFrame({"seed": 0, "env": ["HalfCheetah-v5", "Walker2d-v5", "Hopper-v5"], "step": [1000] * 3,
                             "context/b2_on": [0.9, 0.8, None]})     # Hopper has not updated yet
    drawn = context_figure(episodes, "Active Multi-step TD", tmp_path / "fig", {"Walker2d-v5": "Walker2d", "HalfCheetah-v5": "HalfCheetah",
                                                         "Hopper-v5": "Hopper"})
    assert drawn == ["Walker2d-v5", "HalfCheetah-v5"] and (tmp_path / "fig.png").stat().st_size > 0
    assert context_figure(episodes.assign(**{"context/b2_on": None}), "A", tmp_path / "none", {}) == []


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


def test_the_context_curve_is_a_mean_over_seeds_on_a_common_grid_not_over_interleaved_episodes():
    """Seed 0 ends episodes at steps 100 and 300 (b2 on 0 then 1: its rolling mean 0, 0.5), seed 1 at 200 and
    400 (on, on: 1, 1). No step is shared, so a mean per step is one seed's value at a time; on the grid over
    [200, 300] that both seeds cover, seed 0 interpolates to 0.25 at 200 and 0.5 at 300: means 0.625, 0.75."""
    from suite.report.declared_figures import seed_mean_on_grid
    runs = pd.DataFrame({"seed": [0, 0, 1, 1], "step": [100, 300, 200, 400], "context/b2_on": [0.0, 1.0, 1.0, 1.0]})
    grid, mean, seeds = seed_mean_on_grid(runs, "context/b2_on")
    assert (grid[0], grid[-1], seeds) == (200.0, 300.0, 2)
    assert mean[0] == pytest.approx(0.625) and mean[-1] == pytest.approx(0.75)


def test_one_colour_per_method_for_every_figure_of_a_report():
    """The palette is fixed by the report's order of methods: no colour stands for two methods, and a method keeps
    its colour whatever figure (or subset of methods) draws it."""
    from suite.report.figures import palette
    methods = [f"m{i}" for i in range(20)]
    colours = palette(methods)
    assert len(set(colours.values())) == 20 and palette(methods[:3]) == {m: colours[m] for m in methods[:3]}
    registry = ["amtd", "td3", "ddpg"]
    claims, factorial = palette(["amtd", "td3", "v1"], registry), palette(["td3", "v1", "v2", "amtd"], registry)
    assert claims["td3"] == factorial["td3"] and claims["amtd"] == factorial["amtd"]      # across reports
    assert len(set(factorial.values())) == 4 and factorial["v1"] == palette(["ddpg"], registry)["ddpg"]


def test_a_final_scores_figure_shows_each_seed_and_names_a_method_without_runs(tmp_path):
    from suite.report.figures import final_scores_figure, palette
    scores = pd.DataFrame({"env": "Walker2d-v5", "algo": ["amtd"] * 3, "seed": [0, 1, 2], "score": [1.0, 5.0, 9.0]})
    missing = final_scores_figure([("Walker2d-v5", "Walker2d")], scores, ["amtd", "td3"], {"amtd": "A", "td3": "T"},
                                  palette(["amtd", "td3"]), "t", {"Walker2d-v5": "100 steps"}, tmp_path / "fig")
    assert missing == {"Walker2d-v5": ["T"]} and (tmp_path / "fig.png").stat().st_size > 0


def test_the_index_states_the_planned_seeds_beside_the_stored_ones(synthetic, tmp_path):
    """A smoke report once said "Seeds: 0" of a profile that plans three: the seeds planned come first."""
    from suite.matrix import experiment
    from suite.report.build import build_report
    chosen = experiment.parse({"profile": "quick", "seeds": [0, 1, 2, 3],
                               "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"]}]}, "seeds-test")
    build_report(synthetic, chosen, tmp_path / "r")
    assert "Seeds planned: 0, 1, 2, 3 (stored: 0, 1, 2)." in (tmp_path / "r" / "README.md").read_text()


def test_a_flat_curve_is_not_magnified_into_apparent_learning():
    """Returns of −92.7 ± 0.1 (BipedalWalker at the smoke budget): the axis spans at least 5% of 92.7."""
    import matplotlib.pyplot as plt
    from suite.report.figures import _keep_a_readable_span
    fig, ax = plt.subplots()
    values = np.array([-92.6, -92.8, -92.7])
    ax.plot([0, 1, 2], values)
    _keep_a_readable_span(ax, values)
    low, high = ax.get_ylim()
    assert high - low == pytest.approx(0.05 * 92.8) and low < -92.8 and high > -92.6
    plt.close(fig)


def test_a_curves_figure_says_what_its_bands_are_from_the_seeds_it_has():
    from suite.report.figures import spread_note
    assert spread_note({1}) == "\n(one seed each: no spread to show)"
    assert spread_note({3, 5}) == "\n(shaded: ± 1 sample std over seeds, cut to the seeds' own range)"
    assert "where a method has more than one" in spread_note({1, 3}) and spread_note(set()) == ""


def test_holm_is_taken_over_each_family_of_claims_and_each_family_is_its_own_table(synthetic, tmp_path):
    """Hopper and Walker2d with the same 4 vs 4 seeds (raw p = 2/70 = 0.029 each, the paper's loss contradicted): in
    one family Holm doubles both to 0.057 (not resolved); as two families each stands alone (0.029) and each
    family is a table under its own heading."""
    from suite.matrix import experiment
    from suite.report.build import build_report
    write_run(synthetic, "Hopper-v5", "amtd", 2, [0, 400, 500, 600])
    write_run(synthetic, "Hopper-v5", "amtd", 3, [0, 400, 500, 600])
    write_run(synthetic, "Hopper-v5", "td3", 3, [0, 100, 200, 300])
    for algo, seed in [("amtd", 0), ("amtd", 1), ("amtd", 2), ("amtd", 3), ("td3", 0), ("td3", 1), ("td3", 2),
                       ("td3", 3)]:
        returns = CURVES.get((algo, seed)) or ([0, 400, 500, 600] if algo == "amtd" else [0, 100, 200, 300])
        write_run(synthetic, "Walker2d-v5", algo, seed, returns)
    claim = lambda env, family: {"env": env, "method": "amtd", "baseline": "td3", "paper": "loss", "family": family}
    parse = lambda claims: experiment.parse({"profile": "quick", "seeds": [0, 1, 2, 3], "compare": [["amtd", "td3"]],
                                             "matrix": [{"envs": ["Hopper-v5", "Walker2d-v5"], "methods": ["amtd", "td3"]}],
                                             "claims": claims}, "families-test")
    build_report(synthetic, parse([claim("Hopper-v5", "one"), claim("Walker2d-v5", "one")]), tmp_path / "one")
    one = (tmp_path / "one" / "README.md").read_text()
    assert one.count("| 0.029 (0.057) | **not resolved**") == 2 and "### one" not in one
    build_report(synthetic, parse([claim("Hopper-v5", "Hopper's"), claim("Walker2d-v5", "Walker2d's")]),
                 tmp_path / "two")
    two = (tmp_path / "two" / "README.md").read_text()
    assert two.count("| 0.029 (0.029) | **contradicted**") == 2
    assert "### Hopper's (1 claim)" in two and "### Walker2d's (1 claim)" in two
    assert "Holm-adjusted over each family of claims" in two


def test_a_metric_figure_draws_the_smoothed_column_and_names_who_does_not_record_it(tmp_path, monkeypatch):
    """Two seeds of entropies whose 10-episode running means are known; DQN logs no entropy (named in the
    panel, not drawn as a missing run); a method without runs is the usual missing one."""
    from suite.report import figures
    drawn = {}
    monkeypatch.setattr(figures, "save", lambda fig, path: drawn.setdefault("fig", fig))
    runs = pd.DataFrame([{"seed": seed, "episode": e, "return": 1.0, "policy/entropy": float(e + 10 * seed)}
                         for seed in (0, 1) for e in range(1, 21)])
    dqn = runs.drop(columns="policy/entropy").assign(**{"explore/epsilon": 0.1})
    missing = figures.curves_figure([("Acrobot-v1", "Acrobot")],
                                    {"Acrobot-v1": {"ac": runs, "dqn": dqn, "reinforce": runs.iloc[:0]}},
                                    {"ac": "AC", "dqn": "DQN", "reinforce": "R"},
                                    figures.palette(["ac", "dqn", "reinforce"]), "discrete", "entropy",
                                    tmp_path / "fig", metric="policy/entropy")
    assert missing == {"Acrobot-v1": ["R"]}
    (ax,) = drawn["fig"].axes
    (line,) = ax.get_lines()                                   # only AC is drawn
    assert line.get_label() == "AC (2 seeds)"
    # the running mean over min(e, 10) episodes of e (seed 0) and e + 10 (seed 1), averaged: their mean + 5
    expected = [np.mean(range(max(1, e - 9), e + 1)) + 5 for e in range(1, 21)]
    assert np.allclose(line.get_ydata(), expected) and list(line.get_xdata()) == list(range(1, 21))
    assert ax.get_ylabel() == "policy/entropy (smoothed over 10)"
    notes = [t.get_text().replace("\n", " ") for t in ax.texts]
    assert "not recorded by: DQN" in notes and any("no finished run yet: R" in n for n in notes)


def test_a_figure_metric_is_a_column_name_on_a_curves_figure():
    from suite.core.errors import UsageError
    from suite.matrix import experiment
    base = {"profile": "quick", "matrix": [{"envs": ["Acrobot-v1"], "methods": ["ac"]}]}
    figure = lambda **row: experiment.parse({**base, "figures": [{"name": "f", "envs": ["Acrobot-v1"], **row}]}, "m")
    assert figure(metric="policy/entropy").figures[0].metric == "policy/entropy"
    assert figure().figures[0].metric is None
    for bad in ({"metric": ""}, {"metric": 3}, {"metric": "policy/entropy", "kind": "final-scores"}):
        with pytest.raises(UsageError, match="metric must be the name of an episodes.csv column"):
            figure(**bad)


def test_a_report_draws_an_experiments_metric_figure_from_the_runs_episodes(synthetic, tmp_path, monkeypatch):
    from suite.matrix import experiment
    from suite.report import build, figures
    for algo, seed in CURVES:
        store.write_table(synthetic / "quick" / "Hopper-v5" / algo / f"seed-{seed}" / "episodes.csv",
                          [{"episode": e, "step": 100 * e, "return": 1.0, "td/abs_error": 0.5 if algo == "amtd" else 2.0}
                           for e in range(1, 11)])
    asked = []
    monkeypatch.setattr(figures, "curves_figure", lambda panels, data, *rest, **options: asked.append(
        (rest[-1], {m: float(f[rest[-1]].mean()) for m, f in data["Hopper-v5"].items()})) or {})
    chosen = experiment.parse({"profile": "quick", "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"]}],
                               "figures": [{"name": "fig_td", "title": "TD errors", "envs": ["Hopper-v5"],
                                            "metric": "td/abs_error"}]}, "metric-test")
    build.build_report(synthetic, chosen, tmp_path / "r")
    assert asked == [("td/abs_error", {"amtd": 0.5, "td3": 2.0})]
    index = (tmp_path / "r" / "README.md").read_text()
    assert "### TD errors\n\nNot the return: episodes.csv's `td/abs_error` per training episode" in index


def test_a_curve_hidden_under_another_is_named_in_the_legend_and_all_coinciding_get_one_note(tmp_path, monkeypatch):
    """MountainCar: three methods at −200 in every episode, DQN learning. Only the last drawn of the three shows,
    so the two under it say so in the legend; when every curve coincides one note says that instead."""
    from suite.report import figures
    drawn = []
    monkeypatch.setattr(figures, "save", lambda fig, path: drawn.append(fig))
    flat = pd.DataFrame([{"seed": seed, "episode": e, "return": -200.0} for seed in (0, 1) for e in range(1, 21)])
    learning = flat.assign(**{"return": flat["episode"] * 5.0 - 200.0})
    display = {"active-ac": "Active TD", "ac": "AC", "reinforce": "R", "dqn": "DQN"}
    colours = figures.palette(list(display))
    draw = lambda runs: figures.curves_figure([("MountainCar-v0", "MountainCar")], {"MountainCar-v0": runs},
                                              display, colours, "discrete", "t", tmp_path / "fig")
    draw({"active-ac": flat, "ac": flat, "reinforce": flat, "dqn": learning})
    (ax,) = drawn[-1].axes
    assert [line.get_label() for line in ax.get_lines()] == [
        "Active TD (2 seeds; under R)", "AC (2 seeds; under R)", "R (2 seeds)", "DQN (2 seeds)"]
    assert not ax.texts
    draw({"active-ac": flat, "ac": flat.assign(**{"return": -199.0}), "dqn": learning})
    (ax,) = drawn[-1].axes
    assert [line.get_label() for line in ax.get_lines()] == ["Active TD (2 seeds)", "AC (2 seeds)", "DQN (2 seeds)"]
    draw({"active-ac": flat, "ac": flat})
    (ax,) = drawn[-1].axes
    assert [line.get_label() for line in ax.get_lines()] == ["Active TD (2 seeds)", "AC (2 seeds)"]
    assert [t.get_text() for t in ax.texts] == ["all curves coincide (nothing learnt yet to tell them apart)"]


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


def test_a_band_never_shows_a_return_no_seed_had():
    from suite.report.figures import band_high, band_low
    from suite.report.metrics import mean_and_std
    # CartPole-like: two seeds at 500 and one at 20: mean 340, std 277 → the band would reach 617 and 63
    curves = pd.DataFrame({"seed": [0, 1, 2], "step": [1, 1, 1], "return_mean": [500.0, 500.0, 20.0]})
    stats = mean_and_std(curves, "step", "return_mean")
    assert band_high(stats).item() == 500.0 and band_low(stats).item() == pytest.approx(340 - 277.128, abs=1e-3)


def test_the_registered_methods_colours_are_far_apart():
    import itertools
    import matplotlib.colors
    from suite.methods.registry import algorithms
    from suite.report.figures import palette
    colours = palette(list(algorithms()), fixed=list(algorithms()))
    rgb = {m: np.array(matplotlib.colors.to_rgb(c)) for m, c in colours.items()}
    closest = min(np.abs(rgb[a] - rgb[b]).sum() for a, b in itertools.combinations(rgb, 2))
    assert closest > 0.3          # actor-critic's purple and DQN's pink were 0.27 apart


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


def test_a_report_reads_each_file_of_its_runs_once_and_no_other_profiles_tables(synthetic, monkeypatch):
    """A done run's eval.csv is read to trust it and its curve is kept from that read; the episodes of runs of
    another profile (every other experiment of a shared store) are never read. Catches: the report reading
    every eval.csv twice, or the whole store's episodes.csv to keep the profile's."""
    from suite.matrix import experiment
    from suite.report import record
    episodes = [{"episode": i, "step": 1000 * i, "return": 1.0} for i in range(1, 11)]     # the 10 recorded
    for (algo, seed) in CURVES:
        store.write_table(synthetic / "quick" / "Hopper-v5" / algo / f"seed-{seed}" / "episodes.csv", episodes)
    other = write_run(synthetic, "Hopper-v5", "td3", 0, [0, 1], profile="paper")
    store.write_table(other / "episodes.csv", episodes)
    reads = []
    real = store.read_bytes
    monkeypatch.setattr(store, "read_bytes", lambda path, *a, **k: reads.append(Path(path)) or real(path, *a, **k))
    chosen = experiment.parse({"profile": "quick", "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"]}]},
                              "reads-test")
    got = record.read([synthetic], chosen)
    assert len(got.done) == len(CURVES) and len(got.evaluations) == sum(map(len, CURVES.values()))
    assert len(got.episodes) == 10 * len(CURVES)
    tables = [path for path in reads if path.suffix == ".csv"]
    assert len(tables) == len(set(tables)), sorted(tables)
    assert other / "episodes.csv" not in tables


def test_a_report_regenerated_from_the_same_runs_has_the_same_figure_bytes(synthetic, tmp_path):
    """A figure git shows as changed has changed: no creation date (or other clock) in the PDF or PNG."""
    import time
    for out in ("first", "second"):
        suite_cli("report", "--results", str(synthetic), "--profile", "quick", "--out", str(tmp_path / out),
                  check=True)
        time.sleep(1.1)                                        # PDF dates are to the second
    figures = sorted(p.name for p in (tmp_path / "first").glob("fig_*"))
    assert any(name.endswith(".pdf") for name in figures)
    for name in figures:
        assert (tmp_path / "first" / name).read_bytes() == (tmp_path / "second" / name).read_bytes(), name
