"""The factorial section: grid, effects and the reading, on hand-made scores whose answer is known."""

import numpy as np
import pandas as pd

from suite.matrix.experiment import Factor, Factorial
from suite.report import factorial

DESIGN = Factorial("HalfCheetah-v5", Factor("stored", ("all", "random", "scored")), Factor("target", ("one", "multi")),
                   (("td3", "every"), ("rand1", "rand"), ("score1", "amtd")))
MEANS = {"td3": 5000, "every": 5010, "rand1": 3000, "rand": 2990, "score1": 3100, "amtd": 3110}
"""The stored-steps factor moves the score by ~2000 between 'all' and 'random'; the target by 10."""


def scores(seeds: int = 4) -> pd.DataFrame:
    # mean +100 for 4 seeds, skewed (a median would differ); 0 for 8
    offsets = [-300.0, -100.0, 200.0, 600.0, -250.0, 50.0, 150.0, -350.0][:seeds]
    return pd.DataFrame([{"env": DESIGN.env, "algo": algo, "seed": s, "score": mean + offsets[s]}
                         for algo, mean in MEANS.items() for s in range(seeds)])


def test_the_grid_is_the_mean_and_sample_std_of_each_cell():
    cells = factorial.grid(scores(), DESIGN)
    td3 = cells[cells.method == "td3"].iloc[0]
    assert td3["mean"] == 5100.0 and td3.seeds == 4
    assert np.isclose(td3["std"], np.std([-300, -100, 200, 600], ddof=1))
    assert list(cells.method) == ["td3", "every", "rand1", "rand", "score1", "amtd"]


def test_each_factor_is_compared_between_adjacent_levels_at_every_level_of_the_other():
    """8 seeds a cell: every 'random' seed below every 'all' one gives p = 2/12870, ×7 effects under Holm
    still 0.001: worse. With 4 seeds a cell the same difference gives p = 2/70, ×7 = 0.2: not resolved."""
    found = factorial.effects(scores(seeds=8), DESIGN)
    assert len(found) == 2 * 2 + 3 * 1
    thinning = found[(found.factor == "stored") & (found.from_level == "all") & (found.held_at == "one")].iloc[0]
    assert (thinning.method, thinning.baseline) == ("rand1", "td3")
    assert np.isclose(thinning.difference, -2000.0) and thinning.verdict == "worse"
    target = found[(found.factor == "target") & (found.held_at == "scored")].iloc[0]
    assert (target.method, target.baseline) == ("amtd", "score1") and target.verdict == "not resolved"
    assert np.isclose(thinning.holm_p, 7 * 2 / 12870)
    four = factorial.effects(scores(seeds=4), DESIGN)
    assert (four.verdict == "not resolved").all() and np.isclose(four.holm_p.min(), 7 * 2 / 70)


def test_the_reading_names_the_factor_whose_effects_are_resolved():
    lines = factorial.section(DESIGN, scores(seeds=8), pd.DataFrame(), {}, "100,000 steps")
    reading = lines[-2]
    assert "changes by -1890.0" in reading and "explained by the stored factor" in reading
    four = "\n".join(factorial.section(DESIGN, scores(seeds=4), pd.DataFrame(), {}, "100,000 steps"))
    assert "This family cannot resolve anything:** with 7 effects" in four and "7 × 0.0286 = 0.200" in four
    assert "interval excludes zero, without a verdict" in four and "stored all → random at one -2000.0 [" in four
    assert "target one → multi at all" not in four.split("without a verdict")[1]      # +10: its interval spans 0
    few = factorial.section(DESIGN, scores(seeds=2), pd.DataFrame(), {}, "100,000 steps")[-2]
    assert "cannot tell" in few


def test_the_diagnostic_is_the_late_episodes_mean_and_absent_where_not_recorded():
    rows = [{"env": DESIGN.env, "algo": "amtd", "seed": seed, "episode": e,
             factorial.DIAGNOSTIC: (100.0 if e >= 90 else 0.0) + seed} for seed in (0, 1) for e in range(100)]
    rows += [{"env": DESIGN.env, "algo": "td3", "seed": 0, "episode": e, factorial.DIAGNOSTIC: np.nan}
             for e in range(10)]
    late = factorial.diagnostic(pd.DataFrame(rows), DESIGN)
    assert late["amtd"] == 100.5 and late["td3"] is None and late["every"] is None
    text = "\n".join(factorial.section(DESIGN, scores(), pd.DataFrame(rows), {"td3": "TD3"}, "100,000 steps"))
    assert f"The diagnostic `{factorial.DIAGNOSTIC}`" in text and "): TD3 not recorded; every not recorded" in text and "; amtd +100.500 (" in text
    # A design none of whose runs records it (no adaptive target: the discrete factorial) does not mention it.
    bare = "\n".join(factorial.section(DESIGN, scores(), pd.DataFrame(rows[200:]), {}, "100,000 steps"))
    assert "diagnostic" not in bare and "From td3 to amtd the final score changes by" in bare


def test_the_target_diagnostic_is_logged_and_changes_nothing_a_run_computes(tmp_path, monkeypatch):
    from algorithms.amtd import AMTD
    from baselines.td3 import Target
    from suite.core import config as cfg
    from suite.run.runner import build_spec, execute
    from suite.run.spec import RunRequest

    spec = build_spec("amtd", "InvertedPendulum-v5", 0, "smoke", RunRequest(steps=1200,
                      overrides=cfg.parse_assignments(["actor_hidden=[16]", "critic_hidden=[16]"])))
    execute(spec, tmp_path / "with")
    original = AMTD.critic_target_values

    def without(self, batch):
        target = original(self, batch)
        return Target(target.values, {k: v for k, v in target.metrics.items() if k != factorial.DIAGNOSTIC})

    monkeypatch.setattr(AMTD, "critic_target_values", without)
    execute(spec, tmp_path / "without")
    logged, plain = (spec.key.directory(tmp_path / name) for name in ("with", "without"))
    assert (logged / "eval.csv").read_bytes() == (plain / "eval.csv").read_bytes()
    episodes = pd.read_csv(logged / "episodes.csv")
    assert factorial.DIAGNOSTIC in episodes and episodes[factorial.DIAGNOSTIC].notna().any()
    assert factorial.DIAGNOSTIC not in pd.read_csv(plain / "episodes.csv")
