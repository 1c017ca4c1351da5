"""The training loop in one process, on budgets of a few hundred steps: what it counts, when it evaluates,
what it stores, and how each way of ending a run is recorded. (tests/test_resume.py checks the same loop
through the CLI and after SIGKILL, at larger budgets.)"""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from suite.core import config as cfg
from suite.core.seeding import derive_seed
from suite.envs.registry import make_env
from suite.run import checkpoint
from suite.run.loop import NonFiniteLoss, Run, RunPruned, check_finite, evaluate, random_action
from suite.run.runner import build_spec, execute
from suite.run.state import RunState

CONTINUOUS = dict(budget=250, eval_every=100, eval_episodes=2, random_steps=120)
DISCRETE = dict(budget=7, eval_every=3, eval_episodes=2)


def continuous_spec(algo: str = "td3", sets: tuple[str, ...] = (), seed: int = 0, **plan):
    spec = build_spec(algo, "InvertedPendulum-v5", seed, "smoke", steps=100, checkpoint_every_s=1e9,
                      overrides=cfg.parse_assignments(["actor_hidden=[16]", "critic_hidden=[16]",
                                                       "batch_size=32", *sets]))
    return dataclasses.replace(spec, plan=dataclasses.replace(spec.plan, **{**CONTINUOUS, **plan}))


def discrete_spec(algo: str = "ac", **plan):
    spec = build_spec(algo, "CartPole-v1", 0, "smoke", episodes=1, checkpoint_every_s=1e9,
                      overrides=cfg.parse_assignments(["hidden=[8]"]))
    return dataclasses.replace(spec, plan=dataclasses.replace(spec.plan, **{**DISCRETE, **plan}))


def tables(spec, results: Path) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    directory = spec.key.directory(results)
    return (pd.read_csv(directory / "eval.csv"), pd.read_csv(directory / "episodes.csv"),
            json.loads((directory / "status.json").read_text()))


def test_a_continuous_run_evaluates_at_zero_every_eval_every_steps_and_at_the_budget(tmp_path):
    spec = continuous_spec()
    progress = []
    assert execute(spec, tmp_path, on_progress=lambda spent, budget: progress.append((spent, budget))) == "done"
    evaluations, episodes, status = tables(spec, tmp_path)
    assert evaluations["step"].tolist() == [0, 100, 200, 250]
    assert status["state"] == "done" and status["env_steps"] == 250 and status["budget"] == 250
    assert status["evaluations"] == 4 and status["episodes"] == len(episodes) and status["starts"] == 1
    assert status["steps_per_second"] > 0 and status["wall_time_s"] > 0
    # each row's step is the sum of the lengths so far; InvertedPendulum pays 1 for every step but a falling one
    assert episodes["step"].tolist() == episodes["length"].cumsum().tolist()
    assert episodes["episode"].tolist() == list(range(len(episodes)))
    assert (episodes["return"] == episodes["length"] - episodes["terminated"].astype(int)).all()
    # the budget ends inside an episode: that part is neither logged nor learnt from, but it is counted
    assert episodes["step"].iloc[-1] < 250
    # an evaluation records how many episodes had ended before it
    for step, episode in zip(evaluations["step"], evaluations["episode"]):
        assert episode == (episodes["step"] < step).sum()
    # progress after every logged episode and after the cut one, in the budget's unit
    assert progress == [(step, 250) for step in [*episodes["step"], 250]]
    assert (spec.key.directory(tmp_path) / "policy.pt").exists()
    assert checkpoint.read(checkpoint.latest(spec.key.directory(tmp_path) / "checkpoint"))["progress"]["env_steps"] == 250


def test_a_budget_that_ends_on_an_evaluation_is_evaluated_once(tmp_path):
    spec = continuous_spec(budget=200)
    assert execute(spec, tmp_path) == "done"
    assert tables(spec, tmp_path)[0]["step"].tolist() == [0, 100, 200]


def test_a_discrete_run_counts_episodes_and_evaluates_every_eval_every_episodes(tmp_path):
    spec = discrete_spec()
    progress = []
    assert execute(spec, tmp_path, on_progress=lambda spent, budget: progress.append((spent, budget))) == "done"
    evaluations, episodes, status = tables(spec, tmp_path)
    assert len(episodes) == 7 and status["episodes"] == 7
    assert evaluations["episode"].tolist() == [0, 3, 6]          # no extra evaluation at the budget
    assert evaluations["step"].tolist() == [0, *episodes["step"].iloc[[2, 5]]]
    assert progress == [(n, 7) for n in range(1, 8)]
    assert status["env_steps"] == episodes["length"].sum()


def test_the_warm_up_acts_with_the_harness_rng_and_each_episode_starts_from_its_own_seed(tmp_path):
    spec = continuous_spec(random_steps=60, budget=120)
    run = Run(spec, tmp_path)
    assert run.execute() == "done"
    actions = run.agent.buffer.tensors["action"].numpy()
    rng = np.random.default_rng(derive_seed(0, "harness"))
    env = make_env(spec.plan.spec)
    expected = np.stack([random_action(env.action_space, rng) for _ in range(60)])
    np.testing.assert_array_equal(actions[:60], expected.astype(np.float32))
    assert not np.isin(actions[60:120], expected).any()            # the agent acts from step 60 on
    first_obs, _ = env.reset(seed=derive_seed(0, "train-episode", 0))
    np.testing.assert_array_equal(run.agent.buffer.tensors["obs"].numpy()[0], first_obs.astype(np.float32))
    episodes = tables(spec, tmp_path)[1]
    second_obs, _ = env.reset(seed=derive_seed(0, "train-episode", 1))
    np.testing.assert_array_equal(run.agent.buffer.tensors["obs"].numpy()[episodes["length"].iloc[0]],
                                  second_obs.astype(np.float32))


def test_a_replay_buffer_is_sized_to_the_most_transitions_the_run_can_produce(tmp_path):
    continuous = Run(continuous_spec(), tmp_path / "c")
    continuous._start()
    assert continuous.agent.buffer.capacity == 250                    # the budget, not buffer_size's 10⁶
    discrete = Run(discrete_spec("dqn"), tmp_path / "d")
    discrete._start()
    assert discrete.agent.buffer.capacity == 7 * 500                  # episodes × CartPole's time limit


def test_evaluate_averages_exploration_free_episodes_from_seeds_of_its_own(tmp_path):
    spec = build_spec("td3", "Reacher-v5", 0, "smoke", steps=100, overrides=cfg.parse_assignments(
        ["actor_hidden=[16]", "critic_hidden=[16]"]))
    run = Run(spec, tmp_path)
    run._start()
    env = make_env(spec.plan.spec)

    def play(seed: int) -> tuple[float, int]:
        obs, _ = env.reset(seed=seed)
        total, length, done = 0.0, 0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(run.agent.act(obs, explore=False))
            total, length, done = total + reward, length + 1, terminated or truncated
        return total, length

    played = [play(derive_seed(3, "eval", 2 * 10_000 + e)) for e in range(3)]
    returns, lengths = np.array([p[0] for p in played]), [p[1] for p in played]
    assert len(set(returns)) > 1                                      # the three seeds differ
    assert evaluate(run.agent, env, 3, seed=3, index=2) == pytest.approx(
        {"return_mean": returns.mean(), "return_std": returns.std(), "return_min": returns.min(),
         "return_max": returns.max(), "length_mean": np.mean(lengths)})
    chosen = evaluate(run.agent, env, 2, seed=3, index=2, seeds=[derive_seed(3, "eval", 20_001)] * 2)
    assert chosen["return_mean"] == pytest.approx(returns[1]) and chosen["return_std"] == 0.0
    steps = []
    evaluate(run.agent, env, 2, seed=3, index=2, on_step=steps.append)
    assert steps.count(0) == 2 and len(steps) == sum(lengths[:2]) + 2


def test_episodes_to_max_return_is_the_first_episode_that_reaches_it(tmp_path):
    spec = discrete_spec()
    spec = dataclasses.replace(spec, plan=dataclasses.replace(
        spec.plan, spec=dataclasses.replace(spec.plan.spec, max_return=18.0)))
    assert execute(spec, tmp_path) == "done"
    episodes, status = tables(spec, tmp_path)[1:]
    reached = episodes.index[episodes["return"] >= 18.0]
    assert len(reached) and 0 < reached[0]                            # a case that tells > from >= and 0 from 1
    assert status["episodes_to_max_return"] == reached[0] + 1


def test_a_stop_request_checkpoints_and_the_run_resumes_to_the_uninterrupted_numbers(tmp_path):
    spec = continuous_spec()
    assert execute(spec, tmp_path / "straight") == "done"
    spent = {"steps": 0}
    stopped = execute(spec, tmp_path / "stopped", on_progress=lambda done, total: spent.update(steps=done),
                      stop_requested=lambda: spent["steps"] >= 150)
    assert stopped == "stopped"
    evaluations, episodes, status = tables(spec, tmp_path / "stopped")
    assert status["state"] == "stopped" and 150 <= status["env_steps"] < 250
    assert episodes["step"].iloc[-1] == status["env_steps"] and evaluations["step"].tolist() == [0, 100]
    assert execute(spec, tmp_path / "stopped") == "done"
    for straight, resumed in zip(tables(spec, tmp_path / "straight")[:2], tables(spec, tmp_path / "stopped")[:2]):
        pd.testing.assert_frame_equal(resumed, straight, check_exact=True)
    assert tables(spec, tmp_path / "stopped")[2]["starts"] == 2


def test_a_pruned_run_keeps_its_evaluations_and_says_why(tmp_path):
    spec = continuous_spec()

    def prune(evaluations):
        if len(evaluations) == 2:
            raise RunPruned("worse than the median at step 100")

    assert execute(spec, tmp_path, on_evaluation=prune) == "pruned"
    evaluations, episodes, status = tables(spec, tmp_path)
    assert evaluations["step"].tolist() == [0, 100] and episodes["step"].iloc[-1] < 100
    assert status["state"] == "pruned" and status["reason"] == "worse than the median at step 100"


def test_a_non_finite_metric_fails_the_run_naming_the_episode(tmp_path):
    spec = continuous_spec()

    class Diverges(spec.agent_class):
        def end_episode(self):
            metrics = super().end_episode()
            return {**metrics, "losses/critic": float("nan")} if self.env_steps > 130 else metrics

    spec = dataclasses.replace(spec, agent_class=Diverges)
    assert execute(spec, tmp_path) == "failed"
    status = json.loads((spec.key.directory(tmp_path) / "status.json").read_text())
    assert status["state"] == "failed" and status["reason"].startswith("NonFiniteLoss: non-finite values")
    assert "'losses/critic': nan" in status["reason"] and "Traceback" in status["traceback"]


def test_check_finite_refuses_nan_and_infinity_in_float_metrics_only():
    check_finite({"loss": 1.5, "updates": 3, "name": "x"}, "here")
    for bad in (float("nan"), float("inf"), -float("inf")):
        with pytest.raises(NonFiniteLoss, match="after episode 4"):
            check_finite({"loss": 1.0, "q": bad}, "after episode 4")


def test_a_corrupt_checkpoint_is_never_resumed_and_the_run_is_marked_corrupt(tmp_path):
    spec = continuous_spec()
    spent = {"steps": 0}
    execute(spec, tmp_path, on_progress=lambda done, total: spent.update(steps=done),
            stop_requested=lambda: spent["steps"] >= 150)
    directory = spec.key.directory(tmp_path)
    before = (directory / "episodes.csv").read_bytes()
    path = checkpoint.latest(directory / "checkpoint")
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    assert Run(spec, tmp_path).execute() == "corrupt"
    assert json.loads((directory / "status.json").read_text())["state"] == "corrupt"
    assert (directory / "episodes.csv").read_bytes() == before


def test_an_agent_that_explains_its_episodes_has_the_first_episode_after_each_evaluation_stored(tmp_path):
    spec = continuous_spec("amtd")
    assert execute(spec, tmp_path) == "done"
    evaluations, episodes, _ = tables(spec, tmp_path)
    traced = sorted(int(p.stem.split("-")[1]) for p in (spec.key.directory(tmp_path) / "traces").glob("episode-*.csv"))
    # the episode that ends first after each evaluation (none after the one at the budget)
    assert traced == [int(e) for e in evaluations["episode"].iloc[:-1]]
    first = pd.read_csv(spec.key.directory(tmp_path) / "traces" / f"episode-{traced[0]}.csv")
    assert len(first) == episodes["length"].iloc[traced[0]]
    assert RunState(tables(spec, tmp_path)[2]["state"]) == RunState.DONE
