"""What a new user meets first: runs that take the disk they need and no more, a status that fits a
screen, listings that show what a profile really does, and errors and docs that agree with the code."""

import re
from pathlib import Path

import pytest

from conftest import ROOT, SMALL_NETS, suite_cli
from suite.core import config as cfg
from suite.run.loop import Run
from suite.run.rundir import RunDir
from suite.run.runner import build_spec, execute
from suite.run.spec import RunRequest
from suite.run.state import RunState
from suite.tune.space import DEFAULT_SPACE

SIZED = {  # algo, env, budget (steps or episodes), overrides: every algorithm with a replay buffer
    "td3": ("InvertedPendulum-v5", {"steps": 1500}, SMALL_NETS),
    "amtd": ("InvertedPendulum-v5", {"steps": 1500}, SMALL_NETS),
    "dqn": ("CartPole-v1", {"episodes": 20}, ["hidden=[32]", "learning_starts=100", "train_every=16",
                                               "gradient_steps=4"]),
}


def buffer_rows(run_dir: Path) -> int:
    import numpy as np
    return np.load(run_dir / "checkpoint" / "agent" / "replay" / "obs.npy", mmap_mode="r").shape[0]


@pytest.mark.parametrize("algo", sorted(SIZED))
def test_a_buffer_sized_to_the_budget_computes_exactly_what_a_full_size_buffer_does(algo, tmp_path, monkeypatch):
    env, budget, sets = SIZED[algo]
    spec = build_spec(algo, env, 0, "smoke", RunRequest(**budget, overrides=cfg.parse_assignments(sets)))
    monkeypatch.setattr(RunDir, "drop_agent_workdir", lambda self: None)    # keep the finished runs' buffers to read
    assert execute(spec, tmp_path / "sized") == RunState.DONE
    monkeypatch.setattr(Run, "_max_transitions", lambda self: None)          # the sizing before: buffer_size rows
    assert execute(spec, tmp_path / "full") == RunState.DONE
    sized, full = spec.key.directory(tmp_path / "sized"), spec.key.directory(tmp_path / "full")
    limit = budget.get("steps", budget.get("episodes", 0) * 500)
    assert buffer_rows(sized) <= limit < buffer_rows(full) == spec.config.buffer_size
    for table in ("eval.csv", "episodes.csv"):
        assert (sized / table).read_bytes() == (full / table).read_bytes(), table


def test_a_buffer_file_made_for_a_smaller_budget_grows_and_keeps_its_rows(tmp_path):
    import numpy as np
    from baselines.common.replay import ReplayBuffer

    fields = {"obs": ((3,), np.float32), "reward": ((), np.float32)}
    small = ReplayBuffer(tmp_path, 4, fields)
    for i in range(4):
        small.add(obs=np.full(3, i, np.float32), reward=float(i))
    state = small.state_dict()
    del small
    grown = ReplayBuffer(tmp_path, 10, fields)
    grown.load_state_dict(state)
    assert grown.capacity == 10 and grown.size == 4 and grown.position == 4     # it had filled, not wrapped
    assert grown.tensors["reward"][:4].tolist() == [0.0, 1.0, 2.0, 3.0]
    grown.add(obs=np.zeros(3, np.float32), reward=9.0)
    assert grown.tensors["reward"][:5].tolist() == [0.0, 1.0, 2.0, 3.0, 9.0]


def test_status_in_a_clone_fits_a_screen_and_full_lists_every_run(tmp_path):
    results = ROOT / "results"                    # the shipped studies: ~200 runs
    summary = suite_cli("status", "--results", str(results))
    assert summary.returncode == 0 and len(summary.stdout.splitlines()) <= 40
    assert "claims" in summary.stdout and "--full" in summary.stdout
    full = suite_cli("status", "--results", str(results), "--full")
    runs = len(list(results.rglob("config.json")))
    assert len(full.stdout.splitlines()) >= runs > 40


def test_status_lists_what_needs_a_hand_by_name(tmp_path):
    suite_cli("run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--results",
              str(tmp_path), "--set", *SMALL_NETS, "actor_lr=1e30", "critic_lr=1e30")
    summary = suite_cli("status", "--results", str(tmp_path))
    assert "smoke/InvertedPendulum-v5/td3/seed-0" in summary.stdout and "failed" in summary.stdout


def test_list_envs_shows_what_a_profile_really_uses():
    smoke = suite_cli("list", "envs", "--profile", "smoke", check=True).stdout
    row = next(line for line in smoke.splitlines() if "HalfCheetah-v5" in line)
    assert "1,000 steps" in row and "500 steps" in row and "250" in row and "10,000" not in row
    every = suite_cli("list", "envs", check=True).stdout
    row = next(line for line in every.splitlines() if "Reacher-v5" in line)
    assert "1,000 steps" in row and "20,000 steps" in row and "100,000 steps" in row
    wrong = suite_cli("list", "algos", "--profile", "smoke")
    assert wrong.returncode == 2 and "list envs" in wrong.stderr


def test_an_unknown_environment_says_any_gymnasium_id_runs_and_suggests_close_ones(tmp_path):
    result = suite_cli("run", "--algo", "td3", "--env", "Hoper-v5", "--results", str(tmp_path))
    assert result.returncode == 2 and "Any registered gymnasium id runs" in result.stderr
    assert "Did you mean: Hopper-v5" in result.stderr and "valid choices" not in result.stderr


def test_the_cli_guide_and_tune_help_quote_the_default_search_space_of_the_code():
    readme = (ROOT / "docs" / "cli.md").read_text()
    help_text = re.sub(r"\s+", " ", suite_cli("tune", "--help", check=True).stdout)
    for name, distribution in DEFAULT_SPACE.items():
        assert f"`{name}={distribution}`" in readme, name
        assert f"{name}={distribution}" in help_text, name
    assert "10⁻³, 10]" not in readme
