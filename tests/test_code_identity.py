"""Which code computed a run: the digest recorded, or computed from a clean commit, and never a guess."""

import subprocess
from pathlib import Path

import pandas as pd
import pytest

from suite.report.identity import NOT_HERE, UNCOMMITTED, section, with_digests
from suite.run.provenance import COMPUTE_PATHS, digest_at_commit, running_code_digest

ROOT = Path(__file__).resolve().parents[1]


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
