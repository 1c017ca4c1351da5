import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
SMALL_NETS = ["actor_hidden=[32,32]", "critic_hidden=[32,32]"]
IN_PROCESS_ONLY = os.environ.get("SUITE_IN_PROCESS_TESTS_ONLY") == "1"
"""Set by scripts/mutation_score.py: mutmut attributes a test to the functions it calls in its own process,
so a test that runs the CLI in a subprocess is never chosen for a mutant and only costs its clean runs."""


def suite_cli(*args: str, cwd: Path | None = None, check: bool = False) -> subprocess.CompletedProcess:
    """Run the installed CLI as a user would, in a subprocess."""
    if IN_PROCESS_ONLY:
        pytest.skip("runs the CLI in a subprocess (SUITE_IN_PROCESS_TESTS_ONLY)")
    env = {**os.environ, "COLUMNS": "200"}
    result = subprocess.run([sys.executable, "-m", "suite", *args], capture_output=True, text=True,
                            cwd=cwd or ROOT, env=env, timeout=900)
    if check and result.returncode != 0:
        raise AssertionError(f"suite {' '.join(args)} exited {result.returncode}:\n{result.stdout}\n{result.stderr}")
    return result


def read_curve(run_dir: Path) -> pd.DataFrame:
    return pd.read_csv(run_dir / "eval.csv")


@pytest.fixture
def results(tmp_path: Path) -> Path:
    return tmp_path / "results"
