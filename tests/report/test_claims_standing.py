"""The report applies an experiment's analysis plan: no verdict before its planned look, a confirmatory one at
it, an exploratory one where an earlier report read the claim on other seeds (its looks.json), and no claim
about two policies that both ended below where they started."""

import json

from conftest import write_finished_run
from suite.matrix import experiment
from suite.report.build import build_report

PLANNED = {"profile": "quick", "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"], "seeds": [0, 1, 2, 3, 4]}],
           "claims": [{"env": "Hopper-v5", "method": "amtd", "baseline": "td3", "paper": "gain"}],
           "analysis": {"seeds": [0, 1, 2, 3], "looks": [4], "multiplicity": "none"}}


def claim_line(out) -> str:
    return next(line for line in (out / "README.md").read_text().splitlines()
                if line.startswith("| Active Multi-step TD beats TD3 on Hopper"))


def runs(results, seeds, amtd=(0, 500, 600, 700), td3=(0, 100, 200, 300)):
    for seed in seeds:
        write_finished_run(results, "Hopper-v5", "amtd", seed, list(amtd))
        write_finished_run(results, "Hopper-v5", "td3", seed, list(td3))


def test_no_verdict_is_read_before_the_planned_look_and_at_it_the_verdict_is_confirmatory(tmp_path):
    chosen = experiment.parse(PLANNED, "planned")
    results, out = tmp_path / "results", tmp_path / "report"
    runs(results, [0, 1, 2])
    build_report(results, chosen, out)
    assert "waiting for its planned look: its first look is at 4 seeds a method (3 vs 3 of them finished)" in claim_line(out)
    assert "not judged (1): 1 waiting for its planned look" in (out / "README.md").read_text()
    assert json.loads((out / "looks.json").read_text())["looks"] == []
    runs(results, [3, 4])                             # seed 4 is outside the plan: not used
    build_report(results, chosen, out)
    line = claim_line(out)
    assert "**supported** (final score at 20,000 steps, 4 vs 4 seeds)" in line
    assert "confirmatory (the plan's look at 4 seeds a method)" in line
    assert "1 supported; all 1 confirmatory" in (out / "README.md").read_text()
    looks = json.loads((out / "looks.json").read_text())["looks"]
    assert [(look["seeds"], look["baseline_seeds"]) for look in looks] == [([0, 1, 2, 3], [0, 1, 2, 3])]
    build_report(results, chosen, out)                # regenerated: the same look, still confirmatory
    assert "confirmatory" in claim_line(out) and len(json.loads((out / "looks.json").read_text())["looks"]) == 1


def test_a_second_look_at_added_seeds_without_a_plan_is_exploratory_and_says_when_the_first_was(tmp_path):
    chosen = experiment.parse({k: v for k, v in PLANNED.items() if k != "analysis"}, "unplanned")
    results, out = tmp_path / "results", tmp_path / "report"
    runs(results, [0, 1, 2, 3])
    build_report(results, chosen, out)
    assert "exploratory (no analysis plan declared) |" in claim_line(out)
    runs(results, [4])
    build_report(results, chosen, out)
    assert "exploratory (no analysis plan declared; a later look: first judged on 4 vs 4 seeds)" in claim_line(out)
    assert len(json.loads((out / "looks.json").read_text())["looks"]) == 2


def test_an_unplanned_look_recorded_before_makes_the_planned_one_exploratory(tmp_path):
    chosen = experiment.parse(PLANNED, "planned")
    results, out = tmp_path / "results", tmp_path / "report"
    runs(results, [0, 1, 2, 3])
    out.mkdir()
    (out / "looks.json").write_text(json.dumps({"format": "amtd-suite looks", "looks": [
        {"family": "the paper's claims", "env": "Hopper-v5", "method": "amtd", "baseline": "td3",
         "seeds": [0, 1, 2], "baseline_seeds": [0, 1, 2]}]}))
    build_report(results, chosen, out)
    assert "exploratory (an unplanned look came first (3 vs 3 seeds))" in claim_line(out)


def test_two_methods_that_both_end_below_their_untrained_evaluation_get_no_supported_verdict(tmp_path):
    chosen = experiment.parse({k: v for k, v in PLANNED.items() if k != "analysis"}, "unplanned")
    results, out = tmp_path / "results", tmp_path / "report"
    runs(results, [0, 1, 2, 3], amtd=(1000, 500, 600, 700), td3=(1000, 100, 200, 300))
    build_report(results, chosen, out)
    line = claim_line(out)
    assert "**neither learnt past the untrained policy at this budget**" in line
    assert "the test would have said better" in line
    assert "1 neither learnt past the untrained policy at this budget; all 1 exploratory" in (out / "README.md").read_text()


def test_a_seed_the_experiment_does_not_plan_is_listed_and_never_counted(tmp_path):
    """A store shared by two studies: the other's seed 3 of the same method and task (an extreme score) must not
    enter this one's statistics, nor vanish silently."""
    data = {**{k: v for k, v in PLANNED.items() if k != "analysis"},
            "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"], "seeds": [0, 1, 2]}]}
    results, out = tmp_path / "results", tmp_path / "report"
    runs(results, [0, 1, 2])
    write_finished_run(results, "Hopper-v5", "td3", 3, [0, 5000, 6000, 7000])
    build_report(results, experiment.parse(data, "three"), out)
    assert "(3 vs 3 seeds)" in claim_line(out)
    readme = (out / "README.md").read_text()
    assert "excluded, at seeds the experiment does not plan" in readme and "Hopper-v5/td3/seed-3" in readme
