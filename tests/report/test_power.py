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


def test_the_smoothed_bootstrap_keeps_the_observed_mean_and_sample_variance():
    observed = np.array([2.0, 2.0, 1000.0, 980.0, 3.0])
    draws = power.smoothed_draws(observed, (200_000,), np.random.default_rng(0))
    assert draws.mean() == pytest.approx(observed.mean(), rel=0.01)
    assert draws.std() == pytest.approx(observed.std(ddof=1), rel=0.01)
    assert (power.smoothed_draws(np.array([5.0, 5.0]), (10,), np.random.default_rng(0)) == 5.0).all()


def test_suite_power_json_lists_every_claim_with_its_fields(tmp_path):
    """Two claims on a synthetic store: amtd far above td3 on Hopper (3 vs 3, resolvable with more seeds), a
    tie on Walker2d; every field the issue names, power_at keyed from today's seeds to --max-seeds."""
    from test_report import write_run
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
