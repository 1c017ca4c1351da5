"""Seeded determinism and exact resume after SIGKILL, through the CLI as a user runs it."""

import json

import pandas as pd
import pytest
import torch

from conftest import RUN, assert_kill_and_resume_is_exact, run_args, run_dir, suite_cli
from suite.core.agent import EnvInfo
from suite.run.loop import evaluate, make_env
from suite.run.runner import build_spec
from suite.run.spec import RunRequest


@pytest.mark.parametrize("algo", ["td3", "active-ac"])
def test_killed_run_resumes_to_exactly_the_uninterrupted_numbers(algo, tmp_path):
    """SIGKILL at an arbitrary instant; every algorithm's exactness at a chosen stop is checked below, and
    SIGKILL after a replay buffer wrapped in test_faults (td3, amtd, dqn)."""
    assert_kill_and_resume_is_exact(algo, tmp_path)


def test_finished_run_is_not_redone(tmp_path):
    short = run_args("td3", tmp_path, budget=600)
    suite_cli(*short, check=True)
    before = (run_dir(tmp_path, "td3") / "status.json").read_text()
    result = suite_cli(*short, check=True)
    assert (run_dir(tmp_path, "td3") / "status.json").read_text() == before
    assert "done" in result.stdout


def test_a_finished_run_keeps_its_final_agent(tmp_path):
    """The checkpoint of a done run is its final agent: loaded into a fresh agent, it plays the run's last
    evaluation again, return for return (an untrained agent plays it differently)."""
    suite_cli(*run_args("td3", tmp_path), check=True)
    directory = run_dir(tmp_path, "td3")
    assert json.loads((directory / "status.json").read_text())["state"] == "done"
    state = torch.load(directory / "checkpoint" / "state.pt", weights_only=True)
    assert state["progress"]["env_steps"] == 3000
    stored = json.loads((directory / "config.json").read_text())["run"]
    spec = build_spec("td3", stored["env"], 0, "smoke", RunRequest(steps=stored["budget"], overrides=stored["algo_config"]))
    env = make_env(spec.plan.spec)
    info = EnvInfo(observation_space=env.observation_space, action_space=env.action_space, random_steps=0, seed=0,
                   device="cpu", workdir=tmp_path / "fresh-agent")
    evaluations = pd.read_csv(directory / "eval.csv")
    last = len(evaluations) - 1
    untrained = evaluate(spec.agent_class(spec.config, info), env, spec.plan.eval_episodes, 0, index=last)
    agent = spec.agent_class(spec.config, info)
    agent.load_state_dict(state["agent"])
    replayed = evaluate(agent, env, spec.plan.eval_episodes, 0, index=last)
    assert replayed["return_mean"] == pytest.approx(evaluations["return_mean"].iloc[-1])
    assert replayed["return_mean"] != pytest.approx(untrained["return_mean"])


def test_a_finished_run_drops_its_replay_buffer_and_a_stopped_one_keeps_it(tmp_path):
    """The replay buffer and the previous checkpoint are part of resuming while a run can resume and disk spent
    on nothing once it is done (about 160 MB for HalfCheetah at 10⁶ steps; 97 MB of state.prev.pt over the
    smoke runs); the final agent and policy stay."""
    from suite.run.rundir import RunDir
    from suite.run.runner import execute
    from suite.run.state import RunState
    spec = build_spec("td3", "InvertedPendulum-v5", 0, "smoke", RunRequest(steps=600, checkpoint_every_s=0,
                      overrides={"actor_hidden": [16], "critic_hidden": [16]}))
    run_dir = RunDir(spec.key.directory(tmp_path))
    workdir = run_dir.agent_workdir
    asked = iter([False, False, True])          # checkpointed at two episode ends, then stopped
    assert execute(spec, tmp_path, stop_requested=lambda: next(asked, False)) == RunState.STOPPED
    assert any(path.is_file() and path.stat().st_size > 0 for path in workdir.rglob("*"))
    assert (run_dir.checkpoint / "state.prev.pt").is_file()      # a stopped run keeps both checkpoints
    assert execute(spec, tmp_path) == RunState.DONE
    assert not workdir.exists() and not (run_dir.checkpoint / "state.prev.pt").exists()
    assert (run_dir.checkpoint / "state.pt").is_file() and (run_dir.path / "policy.pt").is_file()


STOPS = [(algo, "half") for algo in sorted(RUN)] + [(algo, "warm-up") for algo in sorted(RUN)
                                                    if RUN[algo][1][0] == "--steps"]
"""Where a run is stopped: past half its budget (every RNG in use), and for continuous tasks also inside
the random warm-up (the harness's RNG draws those actions, and only those)."""


@pytest.mark.parametrize("algo, stop", STOPS)
def test_a_run_stopped_at_a_chosen_episode_resumes_to_every_number_of_an_uninterrupted_one(algo, stop, tmp_path):
    """No timed kill: the run is stopped (and checkpointed) at the first episode end past the stop point,
    then resumed. Every column of episodes.csv (losses and diagnostics included) and
    eval.csv must match an uninterrupted run, so an RNG stream (harness, agent, torch, selector) left
    unrestored fails here every time."""
    from suite.core import config as cfg
    from suite.run.runner import execute

    env, budget, sets = RUN[algo]
    unit = "steps" if budget[0] == "--steps" else "episodes"
    spec = build_spec(algo, env, 0, "smoke", RunRequest(**{unit: int(budget[1])}, overrides=cfg.parse_assignments(sets),
                                                        checkpoint_every_s=1e9))
    progress = {"done": 0}
    straight = execute(spec, tmp_path / "straight")
    stopped = execute(spec, tmp_path / "stopped", on_progress=lambda done, total: progress.update(done=done),
                      stop_requested=lambda: progress["done"] >= (int(budget[1]) // 2 if stop == "half"
                                                                   else spec.plan.random_steps // 3))
    assert (straight, stopped) == ("done", "stopped")
    assert execute(spec, tmp_path / "stopped") == "done"
    for table in ("eval.csv", "episodes.csv"):
        pd.testing.assert_frame_equal(pd.read_csv(spec.key.directory(tmp_path / "stopped") / table),
                                      pd.read_csv(spec.key.directory(tmp_path / "straight") / table), check_exact=True)


def test_a_run_resumes_only_on_the_threads_it_started_with_and_once_finished_is_done_on_any(tmp_path):
    """Another thread count can change the numbers that follow, so a resume must keep it; a finished run has
    nothing left to compute, so asking for it with other threads finds it done and redoes nothing."""
    import dataclasses
    from suite.core.errors import UsageError
    from suite.run.runner import execute, stored_state
    from suite.run.state import RunState
    spec = build_spec("td3", "InvertedPendulum-v5", 0, "smoke", RunRequest(steps=600, checkpoint_every_s=0, threads=2,
                      overrides={"actor_hidden": [16], "critic_hidden": [16]}))
    asked = iter([True])
    assert execute(spec, tmp_path, stop_requested=lambda: next(asked, False)) == RunState.STOPPED
    other = dataclasses.replace(spec, threads=1)
    assert stored_state(other, tmp_path) == RunState.CONFLICT
    with pytest.raises(UsageError, match="was started with --threads 2 and has not finished"):
        execute(other, tmp_path)
    assert execute(spec, tmp_path) == RunState.DONE
    status = (spec.key.directory(tmp_path) / "status.json").read_text()
    assert stored_state(other, tmp_path) == RunState.DONE
    assert execute(other, tmp_path) == RunState.DONE
    assert (spec.key.directory(tmp_path) / "status.json").read_text() == status
