"""Which code computed a run: the digest recorded, or computed from a clean commit, and never a guess."""

import subprocess
from pathlib import Path

import pandas as pd
import pytest

from suite.report.identity import NOT_HERE, UNCOMMITTED, section, with_digests
from suite.run.provenance import COMPUTE_PATHS, digest_at_commit, running_code_digest

ROOT = Path(__file__).resolve().parents[2]


def _head() -> str:
    return subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()


def test_the_digest_of_a_clean_commit_is_the_digest_a_run_at_that_commit_records():
    """A run at a clean commit records running_code_digest(); backfilling from git must give the same value,
    or the report would split one version of the code into two."""
    changed = subprocess.run(["git", "status", "--porcelain", "--", *COMPUTE_PATHS], cwd=ROOT, capture_output=True,
                             text=True).stdout
    if changed.strip():
        pytest.skip("the compute source has uncommitted changes here (a clean clone, as CI's, runs this)")
    assert digest_at_commit(_head()) == running_code_digest()


@pytest.mark.parametrize("commit", ["--output=/tmp/x", "HEAD", "0" * 40, "abc", ""])
def test_a_recorded_commit_that_is_not_a_commit_here_gives_no_digest(commit):
    assert digest_at_commit(commit) is None


def test_runs_are_grouped_by_code_version_and_the_unidentifiable_ones_are_named():
    head = _head()
    runs = pd.DataFrame({"env": "Hopper-v5", "algo": ["amtd", "amtd", "td3", "td3"], "seed": [0, 1, 0, 1],
                         "commit": [head, "f" * 40 + "-dirty", "e" * 40, head],
                         "code_digest": ["0123456789abcdef", None, None, None]})
    marked = with_digests(runs)
    assert marked.digest_source.tolist() == ["recorded", UNCOMMITTED, NOT_HERE, "from its commit"]
    assert marked.digest.iloc[0] == "0123456789abcdef" and marked.digest.iloc[3] == digest_at_commit(head)
    text = "\n".join(section(runs, ["amtd", "td3"], ["Hopper-v5"], {"amtd": "A", "td3": "T"}, {"Hopper-v5": "Hopper"}))
    assert "2 identified versions" in text and "2 by code that cannot be identified" in text
    assert "| Hopper | A | 0: v1, 1: unknown |" in text or "| Hopper | A | 0: v2, 1: unknown |" in text


def test_a_verdict_on_runs_of_mixed_simulator_versions_says_so_and_the_runs_are_named(tmp_path):
    """Four seeds of amtd and td3 on Hopper; one td3 run resumed under mujoco 9.9 (its second segment): the
    versions table names two sets, that run as one whose segments differ, the comparison as mixed, and the
    claim's verdict says its runs were computed under more than one set."""
    import json as json_
    from conftest import write_finished_run as write_run
    from suite.matrix import experiment
    from suite.report.build import build_report
    results = tmp_path / "results"
    packages = {"torch": "2.13.0", "mujoco": "4.0.1"}
    for seed in range(4):
        for algo, base in (("amtd", 500), ("td3", 100)):
            write_run(results, "Hopper-v5", algo, seed, [0, base + seed, base + 2 * seed, base + 3 * seed])
            segments = [{"start": 1, "from_step": 0, "code_digest": "d", "packages": packages}]
            if (algo, seed) == ("td3", 2):
                segments.append({"start": 2, "from_step": 5000, "code_digest": "d",
                                 "packages": {**packages, "mujoco": "9.9"}})
            (results / "quick" / "Hopper-v5" / algo / f"seed-{seed}" / "segments.json").write_text(json_.dumps(segments))
    chosen = experiment.parse({"profile": "quick", "seeds": [0, 1, 2, 3], "compare": [["amtd", "td3"]],
                               "matrix": [{"envs": ["Hopper-v5"], "methods": ["amtd", "td3"]}],
                               "claims": [{"env": "Hopper-v5", "method": "amtd", "baseline": "td3", "paper": "gain"}]},
                              "mixed")
    build_report(results, chosen, tmp_path / "out")
    readme = (tmp_path / "out" / "README.md").read_text()
    assert "| s1 | torch 2.13.0, mujoco 4.0.1 | 8 |" in readme and "| s2 | torch 2.13.0, mujoco 9.9 | 1 |" in readme
    assert "Runs whose segments differ in code or versions (1): Hopper-v5/td3/seed-2." in readme
    assert "**mixed**: s1: " in readme
    claim = next(line for line in readme.splitlines() if line.startswith("| Active Multi-step TD beats TD3 on Hopper"))
    assert "computed under more than one set of package versions" in claim
