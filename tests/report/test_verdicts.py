"""Verdicts that survive a second look: judged only at an experiment's planned looks, on its seeds, at its α
per look; confirmatory only where no unplanned look came first; and the sequential procedure's false-positive
rate under the null held at its α."""

import json

import numpy as np
import pandas as pd
import pytest

from suite.matrix.experiment import Analysis
from suite.report import verdicts
from suite.report.verdicts import Look, Standing, UnreadableLooks, judge_family, chosen_look, standing

TEST = [("Hopper-v5", "amtd", "td3")]


def scores(values: dict[str, list[float]], env: str = "Hopper-v5") -> pd.DataFrame:
    return pd.DataFrame([{"env": env, "algo": algo, "seed": seed, "score": v}
                         for algo, vs in values.items() for seed, v in enumerate(vs)])


def look(seeds: int, baseline_seeds: int | None = None) -> Look:
    return Look("f", "Hopper-v5", "amtd", "td3", tuple(range(seeds)), tuple(range(baseline_seeds or seeds)))


PLAN = Analysis(seeds=(0, 1, 2, 3, 4, 5, 6, 7), looks=(4, 8))


def test_without_a_plan_every_verdict_is_exploratory_and_a_later_look_says_when_the_first_was():
    assert standing(None, look(5), []) == (Standing.EXPLORATORY, "no analysis plan declared")
    kind, why = standing(None, look(8), [look(5)])
    assert kind == Standing.EXPLORATORY and "first judged on 5 vs 5 seeds" in why


def test_a_planned_look_is_confirmatory_unless_an_unplanned_one_came_first():
    assert standing(PLAN, look(8), [])[0] == Standing.CONFIRMATORY
    assert standing(PLAN, look(8), [look(4)])[0] == Standing.CONFIRMATORY          # the plan's first look
    assert standing(PLAN, look(8), [look(8)])[0] == Standing.CONFIRMATORY          # the same look, regenerated
    kind, why = standing(PLAN, look(8), [look(5)])
    assert kind == Standing.EXPLORATORY and "unplanned look came first (5 vs 5 seeds)" in why
    assert standing(PLAN, look(8), [], history_known=False)[0] == Standing.EXPLORATORY


def test_looks_are_recorded_once_and_read_back(tmp_path):
    first = verdicts.with_look([], look(4))
    assert verdicts.with_look(first, look(4)) == first
    assert verdicts.with_look(first, look(2, 5)) == first          # 2 seeds of a method: no verdict could be read
    verdicts.write_looks(tmp_path, verdicts.with_look(first, look(8)))
    assert verdicts.read_looks(tmp_path) == [look(4), look(8)]


@pytest.mark.parametrize("content", ['{"format": "amtd-suite looks", "looks": [{"family": 1}]}', "[1, 2]", "not json",
                                     '{"format": "other", "looks": []}'])
def test_a_looks_file_that_is_not_ours_is_unreadable_not_trusted(tmp_path, content):
    (tmp_path / "looks.json").write_text(content)
    with pytest.raises(UnreadableLooks, match="every verdict is exploratory"):
        verdicts.read_looks(tmp_path)


def test_a_linked_looks_file_is_not_followed(tmp_path):
    target = tmp_path / "elsewhere.json"
    target.write_text(json.dumps({"format": "amtd-suite looks", "looks": []}))
    (tmp_path / "report").mkdir()
    (tmp_path / "report" / "looks.json").symlink_to(target)
    with pytest.raises(UnreadableLooks):
        verdicts.read_looks(tmp_path / "report")


def test_nothing_is_judged_before_the_first_planned_look_is_complete():
    assert judge_family(scores({"amtd": [9, 9, 9], "td3": [1, 1, 1, 1]}), TEST, PLAN) is None


def test_a_look_uses_exactly_the_plans_first_seeds_at_its_alpha_per_look():
    """Seeds 0-3 of each method at look 1; seed 4 (done, but its look is not complete) is left out."""
    data = scores({"amtd": [10, 11, 12, 13, -1000], "td3": [1, 2, 3, 4, 5, 6, 7]})
    looks = judge_family(data, TEST, PLAN)
    assert len(looks) == 1
    seeds, frame, alpha = looks[0]
    assert seeds == (0, 1, 2, 3) and alpha == pytest.approx(0.025)
    assert frame.iloc[0].seeds == 4 and frame.iloc[0]["mean"] == pytest.approx(11.5)


def test_a_claim_keeps_the_verdict_of_the_first_look_that_resolved():
    """Resolved at look 1 (8 seeds of 4 vs 4 cannot reach 0.025: 4 vs 4's smallest p is 0.029, so look 1 here is
    6 of 12), not resolved at look 2: the first stands."""
    plan = Analysis(seeds=tuple(range(12)), looks=(6, 12))
    amtd = [10, 11, 12, 13, 14, 15] + [0, 1, 2, 3, 4, 5]
    td3 = [1, 2, 3, 4, 5, 6] + [12, 13, 14, 15, 16, 17]
    looks = judge_family(scores({"amtd": amtd, "td3": td3}), TEST, plan)
    assert [frame.iloc[0].verdict for _, frame, _ in looks] == ["better", "not resolved"]
    assert chosen_look(looks, 0)[0] == tuple(range(6))


def family_wise_rate(plan: Analysis, families: int, claims: int, seed: int = 0) -> float:
    """Under the null (both methods' scores from one distribution), the share of families in which the plan's
    procedure resolves any claim."""
    rng = np.random.default_rng(seed)
    n = len(plan.seeds)
    tests = [(f"task-{i}", "a", "b") for i in range(claims)]
    hits = 0
    for _ in range(families):
        rows = [{"env": env, "algo": algo, "seed": s, "score": float(v)}
                for env, _, _ in tests for algo in ("a", "b") for s, v in zip(plan.seeds, rng.normal(size=n))]
        looks = judge_family(pd.DataFrame(rows), tests, plan)
        hits += any(chosen_look(looks, i)[1].iloc[i].verdict in ("better", "worse") for i in range(claims))
    return hits / families


def test_the_sequential_procedure_holds_its_false_positive_rate_under_the_null():
    """600 families of 2 claims, four looks at 4, 6, 8 and 10 seeds a method, α = 0.05 split over them, Holm
    within each look: the family-wise rate stays under α (with 3 standard errors of simulation). Without the
    split (α at every look), the same simulation gives 0.083; with it, 0.025 (docs/results.md)."""
    plan = Analysis(seeds=tuple(range(10)), looks=(4, 6, 8, 10), alpha=0.05)
    rate = family_wise_rate(plan, families=600, claims=2)
    assert rate <= 0.05 + 3 * np.sqrt(0.05 * 0.95 / 600)
