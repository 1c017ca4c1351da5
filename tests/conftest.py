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


def write_finished_run(results: Path, env: str, algo: str, seed: int, returns: list[float], step: int = 5000,
                       profile: str = "quick", budget: int = 20_000) -> Path:
    """A finished run of only what a report reads (config, status, eval.csv), its evaluation returns
    `returns` every `step` steps from step 0."""
    from suite.run import store
    run_dir = results / profile / env / algo / f"seed-{seed}"
    run_dir.mkdir(parents=True)
    store.write_json(run_dir / "config.json", {"run": {"budget": budget, "unit": "steps", "algo": algo},
                                               "provenance": {"commit": "abc123"}})
    steps = step * (len(returns) - 1)
    store.write_json(run_dir / "status.json", {"state": "done", "env_steps": steps, "episodes": 10,
                                               "wall_time_s": 1.0, "steps_per_second": steps})
    store.write_table(run_dir / "eval.csv", [{"step": i * step, "episode": i, "return_mean": r}
                                             for i, r in enumerate(returns)])
    return run_dir
