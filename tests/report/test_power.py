"""`suite power`: the power of the suite's own verdict rule, with answers known in advance."""

import json

import numpy as np
import pytest

from conftest import suite_cli
from suite.report import power

STEADY = np.array([-1.0, 0.0, 1.0])            # mean 0, sample std 1


def test_an_effect_of_three_standard_deviations_resolves_almost_always_by_five_seeds():
    at = lambda n: power.family_power([(STEADY + 3, STEADY)], [(n, n)], simulations=400)[0]
    assert at(3) == 0.0                         # 3 vs 3: the exact p is at least 0.10, nothing resolves
    assert at(5) > 0.9


def test_without_an_effect_a_family_resolves_something_in_at_most_five_percent_of_simulations():
    """Four claims drawn from one distribution, ten seeds each: any verdict is a false one, and Holm keeps the
    family-wise rate under 0.05 (the interval's condition makes it smaller still)."""
    observed = [(np.array([0.0, 1.0, 2.0, 3.0, 4.0]),) * 2] * 4
    resolved = power.simulate(observed, [(10, 10)] * 4, simulations=2000)
    assert resolved.any(axis=1).mean() <= 0.05


def test_a_pair_tied_throughout_has_power_zero_at_any_number_of_seeds_and_says_so():
    import pandas as pd
    scores = pd.DataFrame([{"env": "MountainCar-v0", "algo": algo, "seed": s, "score": -200.0}
                           for algo in ("a", "b") for s in range(3)])
    table = power.analyse(scores, [power.Question("f", "MountainCar-v0", "a", "b")], 8, 0.8, lambda e, m: 1.0, 100)
    row = table.iloc[0]
    assert row.power_now == 0 and set(row.power_at.values()) == {0.0} and pd.isna(row.seeds_needed)
    assert row.note == power.TIED


def test_a_hopeless_claim_in_the_family_costs_the_others_power():
    """Alone, the 3-SD effect resolves at 5 vs 5; beside six claims without effect, Holm multiplies the least p
    of 5 vs 5 (2/252) by 7 to 0.056, and nothing in the family can resolve."""
    strong = (STEADY + 3, STEADY)
    hopeless = (STEADY, STEADY + 0.01)
    alone = power.family_power([strong], [(5, 5)], simulations=300)[0]
    crowded = power.family_power([strong] + [hopeless] * 6, [(5, 5)] * 7, simulations=300)[0]
    assert alone > 0.9 and crowded == 0.0


def test_the_model_draws_repeated_scores_exactly_and_nothing_outside_the_observed_range():
    """CliffWalking-like scores: -200 three times, -17 twice, one -16.3. The atoms come back exactly, as often
    as observed (3/6 and 2/6), the unique score is smoothed, and no draw leaves [-200, -16.3]."""
    observed = np.array([-200.0, -200.0, -200.0, -17.0, -17.0, -16.3])
    draws = power.model_draws(observed, (120_000,), np.random.default_rng(0))
    assert (draws == -200.0).mean() == pytest.approx(0.5, abs=0.01)
    assert (draws == -17.0).mean() == pytest.approx(1 / 3, abs=0.01)
    assert draws.min() >= -200.0 and draws.max() <= -16.3
    assert len(np.unique(draws)) > 1000                     # the unique score is smoothed, not repeated
    assert (power.model_draws(np.array([5.0, 5.0]), (10,), np.random.default_rng(0)) == 5.0).all()


def test_rows_that_share_a_method_task_see_the_same_draws_of_it():
    """Two rows comparing one method-task with one baseline: with their keys named, every simulated family
    resolves both or neither; drawn independently, they part in some families."""
    observed = [(STEADY + 1.5, STEADY)] * 2
    keys = [(("t", "a"), ("t", "b"))] * 2
    shared = power.simulate(observed, [(6, 6)] * 2, simulations=400, keys=keys)
    apart = power.simulate(observed, [(6, 6)] * 2, simulations=400)
    assert (shared[:, 0] == shared[:, 1]).all() and (apart[:, 0] != apart[:, 1]).any()


def test_power_at_fewer_seeds_than_stored_is_what_a_pilot_would_have_given():
    import pandas as pd
    scores = pd.DataFrame([{"env": "t", "algo": algo, "seed": s, "score": float(s + (100 if algo == "a" else 0))}
                           for algo in ("a", "b") for s in range(10)])
    table = power.analyse(scores, [power.Question("f", "t", "a", "b")], 10, 0.8, lambda e, m: 1.0, 100)
    row = table.iloc[0]
    assert row.seeds == 10 and row.power_at[3] == 0.0 and row.power_at[5] == 1.0
    assert int(row.seeds_needed) == 10                     # the fewest at or above the seeds stored


def test_calibration_on_scores_with_a_known_answer():
    """a's ten scores all above b's: every 5-seed subset resolves (5 vs 5 separated: p = 2/252) and so does the
    model; a tie throughout never does; a question with no more than n stored seeds is left out."""
    import pandas as pd
    rows = [{"env": env, "algo": algo, "seed": s, "score": value}
            for env, values in (("far", {"a": [100.0 + s for s in range(10)], "b": [float(s) for s in range(10)]}),
                                ("tie", {"a": [-200.0] * 10, "b": [-200.0] * 10}),
                                ("few", {"a": [1.0, 2.0, 3.0, 4.0, 5.0], "b": [0.0] * 5}))
            for algo, vs in values.items() for s, value in enumerate(vs)]
    asked = [power.Question("f", env, "a", "b") for env in ("far", "tie", "few")]
    table = power.calibration(pd.DataFrame(rows), asked, 5, subsets=50, simulations=100)
    assert list(table.env) == ["far", "tie"]
    assert list(table.observed) == [1.0, 0.0] and list(table.predicted) == [1.0, 0.0]


def test_suite_power_json_lists_every_claim_with_its_fields(tmp_path):
    """Two claims on a synthetic store: amtd far above td3 on Hopper (3 vs 3, resolvable with more seeds), a
    tie on Walker2d; every field the issue names, power_at keyed from 3 seeds (the fewest a verdict takes, here
    the seeds stored) to --max-seeds."""
    from conftest import write_finished_run as write_run
    results = tmp_path / "results"
    for seed in range(3):
        write_run(results, "Hopper-v5", "amtd", seed, [0, 500 + 10 * seed, 600, 700 + 10 * seed])
        write_run(results, "Hopper-v5", "td3", seed, [0, 100 + 10 * seed, 200, 300 - 10 * seed])
        write_run(results, "Walker2d-v5", "amtd", seed, [0, 100, 100, 100])
        write_run(results, "Walker2d-v5", "td3", seed, [0, 100, 100, 100])
    experiment = tmp_path / "e.toml"
    experiment.write_text('profile = "quick"\n[[matrix]]\nenvs = ["Hopper-v5", "Walker2d-v5"]\n'
                          'methods = ["amtd", "td3"]\n'
                          '[[claims]]\nenv = "Hopper-v5"\nmethod = "amtd"\nbaseline = "td3"\npaper = "gain"\n'
                          '[[claims]]\nenv = "Walker2d-v5"\nmethod = "amtd"\nbaseline = "td3"\npaper = "gain"\n')
    result = suite_cli("power", "--experiment", str(experiment), "--results", str(results), "--max-seeds", "6",
                       "--simulations", "100", "--format", "json")
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    assert [(r["env"], r["method"], r["baseline"]) for r in rows] == [("Hopper-v5", "amtd", "td3"),
                                                                     ("Walker2d-v5", "amtd", "td3")]
    hopper, walker = rows
    for key in ("family", "seeds", "baseline_seeds", "difference", "power_now", "power_at", "seeds_needed",
                "core_hours"):
        assert key in hopper
    assert hopper["seeds"] == hopper["baseline_seeds"] == 3 and list(hopper["power_at"]) == ["3", "4", "5", "6"]
    assert hopper["power_now"] == 0.0 and hopper["seeds_needed"] in (4, 5) and hopper["core_hours"] > 0
    assert walker["power_now"] == 0.0 and walker["seeds_needed"] is None and walker["note"] == power.TIED
    bad = suite_cli("power", "--experiment", str(experiment), "--results", str(results), "--target", "2")
    assert bad.returncode == 2 and "--target must lie between 0 and 1" in bad.stderr
