"""A report's figures from synthetic runs: what each draws, its bands, colours and legend notes, and that the
same runs give the same bytes."""

import numpy as np
import pandas as pd
import pytest

from conftest import SYNTHETIC_CURVES, suite_cli
from suite.run import store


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


def test_the_context_figure_has_its_panels_in_the_experiments_order(tmp_path):
    from suite.report.declared_figures import context_figure
    episodes = pd.DataFrame({"seed": 0, "env": ["HalfCheetah-v5", "Walker2d-v5", "Hopper-v5"], "step": [1000] * 3,
                             "context/b2_on": [0.9, 0.8, None]})     # Hopper has not updated yet
    drawn = context_figure(episodes, "Active Multi-step TD", tmp_path / "fig", {"Walker2d-v5": "Walker2d", "HalfCheetah-v5": "HalfCheetah",
                                                         "Hopper-v5": "Hopper"})
    assert drawn == ["Walker2d-v5", "HalfCheetah-v5"] and (tmp_path / "fig.png").stat().st_size > 0
    assert context_figure(episodes.assign(**{"context/b2_on": None}), "A", tmp_path / "none", {}) == []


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


def test_a_final_scores_figure_shows_each_seed_and_names_a_method_without_runs(tmp_path, monkeypatch):
    from suite.report import figures
    drawn = {}
    monkeypatch.setattr(figures, "save", lambda fig, path: drawn.setdefault("fig", fig))
    scores = pd.DataFrame({"env": "Walker2d-v5", "algo": ["amtd"] * 3, "seed": [0, 1, 2], "score": [1.0, 5.0, 9.0]})
    figures.final_scores_figure([("Walker2d-v5", "Walker2d")], scores, ["amtd", "td3"], {"amtd": "A", "td3": "T"},
                                figures.palette(["amtd", "td3"]), "t", {"Walker2d-v5": "100 steps"}, tmp_path / "fig")
    (ax,) = drawn["fig"].axes
    (points,) = ax.collections[:1]                              # amtd's three seeds, at x = 0
    assert sorted(points.get_offsets()[:, 1]) == [1.0, 5.0, 9.0] and abs(points.get_offsets()[:, 0].mean()) < 1e-12
    labels = {(round(t.get_position()[0]), t.get_text()) for t in ax.texts}
    assert (1, "no run") in labels and (0, "3 seeds") in labels
    assert not any(x == 1 and text.endswith("seeds") for x, text in labels)     # no count for the method without runs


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


def test_a_metric_figure_draws_the_smoothed_column_and_names_who_does_not_record_it(tmp_path, monkeypatch):
    """Two seeds of entropies whose 10-episode running means are known; DQN logs no entropy (named in the
    panel, not drawn as a missing run); a method without runs is the usual missing one."""
    from suite.report import figures
    drawn = {}
    monkeypatch.setattr(figures, "save", lambda fig, path: drawn.setdefault("fig", fig))
    runs = pd.DataFrame([{"seed": seed, "episode": e, "return": 1.0, "policy/entropy": float(e + 10 * seed)}
                         for seed in (0, 1) for e in range(1, 21)])
    dqn = runs.drop(columns="policy/entropy").assign(**{"explore/epsilon": 0.1})
    figures.curves_figure([("Acrobot-v1", "Acrobot")],
                          {"Acrobot-v1": {"ac": runs, "dqn": dqn, "reinforce": runs.iloc[:0]}},
                          {"ac": "AC", "dqn": "DQN", "reinforce": "R"},
                          figures.palette(["ac", "dqn", "reinforce"]), "discrete", "entropy",
                          tmp_path / "fig", metric="policy/entropy")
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
    for algo, seed in SYNTHETIC_CURVES:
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
