"""The claims section on a synthetic store: a verdict needs the interval and the rank test, Holm over each family."""

import pandas as pd

from conftest import SYNTHETIC_CURVES, write_finished_run as write_run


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
        returns = SYNTHETIC_CURVES.get((algo, seed)) or ([0, 400, 500, 600] if algo == "amtd" else [0, 100, 200, 300])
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
