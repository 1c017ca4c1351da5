import json
import os
import signal
import subprocess
import sys
import time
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


ENV, STEPS = "InvertedPendulum-v5", 1500
"""The hostile-results tests' run: td3 on InvertedPendulum, small networks, checkpointed at every episode end."""
ARGS = ["--algo", "td3", "--env", ENV, "--profile", "smoke", "--steps", str(STEPS), "--seed", "0",
        "--checkpoint-every", "0", "--set", *SMALL_NETS]


def stopped_run(results: Path, after_steps: int = 700) -> Path:
    """A td3 run stopped (checkpointed, resumable) at the first episode end past `after_steps`: no timed kill."""
    from suite.core import config as cfg
    from suite.run.runner import build_spec, execute
    from suite.run.spec import RunRequest
    from suite.run.state import RunState
    spec = build_spec("td3", ENV, 0, "smoke", RunRequest(steps=STEPS, overrides=cfg.parse_assignments(SMALL_NETS),
                      checkpoint_every_s=0.0))
    progress = {"steps": 0}
    state = execute(spec, results, on_progress=lambda done, total: progress.update(steps=done),
                    stop_requested=lambda: progress["steps"] >= after_steps)
    assert state == RunState.STOPPED
    return spec.key.directory(results)


# The resume tests' runs (tests/run/test_resume.py, tests/test_faults.py): one per algorithm, small, through the CLI.
RUN = {
    "td3": ("InvertedPendulum-v5", ["--steps", "3000"], SMALL_NETS),
    "ddpg": ("InvertedPendulum-v5", ["--steps", "3000"], SMALL_NETS),
    "dqn": ("CartPole-v1", ["--episodes", "120"], ["hidden=[32]", "learning_starts=200", "train_every=16",
                                                   "gradient_steps=8"]),
    "reinforce": ("CartPole-v1", ["--episodes", "150"], ["hidden=[16]"]),
    "ac": ("CliffWalking-v1", ["--episodes", "120"], ["hidden=[20]"]),
    "amtd": ("InvertedPendulum-v5", ["--steps", "2500"], [*SMALL_NETS, "selection=random"]),
    "active-ac": ("CartPole-v1", ["--episodes", "150"], ["hidden=[20]", "selection=random"]),
    "sac": ("Pendulum-v1", ["--steps", "2000"], SMALL_NETS),
}


def run_args(algo: str, results: Path, seed: int = 0, budget: int | None = None) -> list[str]:
    env, default, sets = RUN[algo]
    budget = default if budget is None else [default[0], str(budget)]
    return ["run", "--algo", algo, "--env", env, "--seed", str(seed), "--profile", "smoke", *budget,
            "--results", str(results), "--checkpoint-every", "0", "--set", *sets]


def run_dir(results: Path, algo: str, seed: int = 0) -> Path:
    return results / "smoke" / RUN[algo][0] / algo / f"seed-{seed}"


def assert_every_file_loads(directory: Path) -> None:
    for path in directory.rglob("*"):
        if path.suffix == ".json":
            json.loads(path.read_text())
        elif path.suffix == ".csv" and path.stat().st_size:
            pd.read_csv(path)
        elif path.suffix == ".pt":
            import torch
            torch.load(path, weights_only=True)        # every checkpoint is plain data


def kill_midway(args: list[str], directory: Path, min_episodes: int) -> None:
    """Start the run, wait until it has checkpointed past `min_episodes`, then SIGKILL it."""
    process = subprocess.Popen([sys.executable, "-m", "suite", *args], cwd=ROOT,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline:
            status_path = directory / "status.json"
            if status_path.exists() and (directory / "checkpoint" / "state.pt").exists():
                try:
                    status = json.loads(status_path.read_text())
                except json.JSONDecodeError:
                    pytest.fail("status.json was readable only partly: a write was not atomic")
                if status["episodes"] >= min_episodes:
                    break
            if process.poll() is not None:
                pytest.fail("the run ended before it could be killed")
            time.sleep(0.05)
        else:
            pytest.fail("the run never reached the kill point")
        time.sleep(0.3)
    finally:
        os.kill(process.pid, signal.SIGKILL)
        process.wait()


def assert_kill_and_resume_is_exact(algo: str, tmp_path: Path, extra: tuple[str, ...] = (), min_episodes: int = 30):
    """Run straight; run again, SIGKILL it after a checkpoint past `min_episodes`, resume: the same numbers."""
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    suite_cli(*run_args(algo, straight), *extra, check=True)
    kill_midway([*run_args(algo, killed), *extra], run_dir(killed, algo), min_episodes=min_episodes)
    assert_every_file_loads(run_dir(killed, algo))
    assert json.loads((run_dir(killed, algo) / "status.json").read_text())["state"] == "running"
    suite_cli(*run_args(algo, killed), *extra, check=True)
    pd.testing.assert_frame_equal(read_curve(run_dir(killed, algo)), read_curve(run_dir(straight, algo)))
    train_columns = ["episode", "step", "return", "length"]
    pd.testing.assert_frame_equal(pd.read_csv(run_dir(killed, algo) / "episodes.csv")[train_columns],
                                  pd.read_csv(run_dir(straight, algo) / "episodes.csv")[train_columns])


def smoke_pairings() -> int:
    """The paper experiment's runs under the smoke profile, counted from the registry and the experiment."""
    from suite.matrix import experiment
    from suite.matrix.plan import planned_cells
    return len(set((env, method, seed) for _, env, method, seed in
                   planned_cells(experiment.load("paper").with_profile("smoke"))))


# Hopper: td3 has seeds 0, 1, 2; amtd has seeds 0 and 1 only (a seed missing); amtd's seed 1 curve is shorter.
SYNTHETIC_CURVES = {
    ("td3", 0): [0, 100, 300, 200],
    ("td3", 1): [0, 200, 100, 400],
    ("td3", 2): [0, 300, 200, 300],
    ("amtd", 0): [0, 500, 600, 900],
    ("amtd", 1): [0, 700, 800],
    ("ddpg", 0): [0, 50, 60, 70],
}


@pytest.fixture
def synthetic(tmp_path) -> Path:
    results = tmp_path / "results"
    for (algo, seed), returns in SYNTHETIC_CURVES.items():
        write_finished_run(results, "Hopper-v5", algo, seed, returns)
    return results
