"""The training loop in one process, on budgets of a few hundred steps: what it counts, when it evaluates,
what it stores, and how each way of ending a run is recorded. (tests/test_resume.py checks the same loop
through the CLI and after SIGKILL, at larger budgets.)"""

import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from suite.core import config as cfg
from suite.core.seeding import derive_seed
from suite.envs.registry import make_env
from suite.run import checkpoint
from suite.run.loop import NonFiniteLoss, Run, RunPruned, check_finite, evaluate, random_action
from suite.run.runner import build_spec, execute
from suite.run.spec import RunRequest
from suite.viewer.rerun_log import FRAME_EVERY
from suite.run.state import RunState

CONTINUOUS = dict(budget=250, eval_every=100, eval_episodes=2, random_steps=120)
DISCRETE = dict(budget=7, eval_every=3, eval_episodes=2)


def continuous_spec(algo: str = "td3", sets: tuple[str, ...] = (), seed: int = 0, **plan):
    spec = build_spec(algo, "InvertedPendulum-v5", seed, "smoke", RunRequest(steps=CONTINUOUS["budget"], checkpoint_every_s=1e9,
                      overrides=cfg.parse_assignments(["actor_hidden=[16]", "critic_hidden=[16]",
                                                       "batch_size=32", *sets])))
    return dataclasses.replace(spec, plan=dataclasses.replace(spec.plan, **{**CONTINUOUS, **plan}))


def discrete_spec(algo: str = "ac", **plan):
    spec = build_spec(algo, "CartPole-v1", 0, "smoke", RunRequest(episodes=1, checkpoint_every_s=1e9,
                      overrides=cfg.parse_assignments(["hidden=[8]"])))
    return dataclasses.replace(spec, plan=dataclasses.replace(spec.plan, **{**DISCRETE, **plan}))


def tables(spec, results: Path) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    directory = spec.key.directory(results)
    return (pd.read_csv(directory / "eval.csv"), pd.read_csv(directory / "episodes.csv"),
            json.loads((directory / "status.json").read_text()))


def test_a_continuous_run_evaluates_at_zero_every_eval_every_steps_and_at_the_budget(tmp_path):
    spec = continuous_spec()
    directory = spec.key.directory(tmp_path)
    progress, written, states = [], [], []

    def on_progress(spent, budget):
        progress.append((spent, budget))
        states.append(json.loads((directory / "status.json").read_text())["state"])

    started = time.monotonic()
    assert execute(spec, tmp_path, on_progress=on_progress,
                   on_evaluation=lambda evaluations: written.append(
                       (len(evaluations), len(pd.read_csv(directory / "eval.csv"))))) == "done"
    elapsed = time.monotonic() - started
    evaluations, episodes, status = tables(spec, tmp_path)
    assert set(states) == {"running"} and all(n == rows for n, rows in written) and len(written) == 4
    assert status["unit"] == "steps" and 0 < status["wall_time_s"] < elapsed
    assert status["steps_per_second"] == pytest.approx(250 / status["wall_time_s"])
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
    policy = torch.load(directory / "policy.pt", weights_only=True)
    final = checkpoint.read(checkpoint.latest(directory / "checkpoint"))["agent"]["modules"]["actor"]
    assert policy.keys() >= {f"actor.{name}" for name in final} and len(final) > 2
    assert all(torch.equal(policy[f"actor.{name}"], value) for name, value in final.items())
    assert checkpoint.read(checkpoint.latest(spec.key.directory(tmp_path) / "checkpoint"))["progress"]["env_steps"] == 250


def test_the_same_seed_gives_the_same_numbers_and_another_seed_other_ones(tmp_path):
    for name, seed in (("a", 0), ("b", 0), ("c", 1)):
        assert execute(continuous_spec(seed=seed), tmp_path / name) == "done"
    first, again, other = (tables(continuous_spec(seed=seed), tmp_path / name)[:2]
                           for name, seed in (("a", 0), ("b", 0), ("c", 1)))
    for table, same in zip(first, again):
        pd.testing.assert_frame_equal(same, table, check_exact=True)
    assert not other[0]["return_mean"].equals(first[0]["return_mean"])
    assert not other[1]["return"].equals(first[1]["return"])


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
    expected = np.stack([rng.uniform(-3.0, 3.0, size=1) for _ in range(60)]).astype(np.float32)  # the action bounds
    np.testing.assert_array_equal(actions[:60], expected)
    assert not np.isin(actions[60:120], expected).any()            # the agent acts from step 60 on
    first_obs, _ = env.reset(seed=derive_seed(0, "train-episode", 0))
    np.testing.assert_array_equal(run.agent.buffer.tensors["obs"].numpy()[0], first_obs.astype(np.float32))
    episodes = tables(spec, tmp_path)[1]
    second_obs, _ = env.reset(seed=derive_seed(0, "train-episode", 1))
    np.testing.assert_array_equal(run.agent.buffer.tensors["obs"].numpy()[episodes["length"].iloc[0]],
                                  second_obs.astype(np.float32))
    # after the warm-up the agent explores: the last, cut episode (no update since it began) is stored as
    # the actor's greedy action plus noise, never the greedy action itself
    cut = range(int(episodes["step"].iloc[-1]), 120)
    assert len(cut) and all(not np.array_equal(run.agent.act(run.agent.buffer.tensors["obs"][t].numpy(), explore=False),
                                               actions[t]) for t in cut)
    # each episode that ended by falling is stored as terminated at its last step, and only there
    ends = episodes["step"][episodes["terminated"]].to_numpy() - 1
    stored = run.agent.buffer.tensors["terminated"].numpy()[:120]
    assert ends.size and np.flatnonzero(stored).tolist() == ends[ends < 120].tolist()


def test_a_random_action_is_uniform_over_the_space_from_the_given_rng():
    import gymnasium as gym
    draws = [random_action(gym.spaces.Discrete(5), np.random.default_rng(1)) for _ in range(2)]
    assert draws[0] == draws[1] == int(np.random.default_rng(1).integers(5)) and isinstance(draws[0], int)
    box = gym.spaces.Box(np.array([-1.0, 10.0], np.float32), np.array([1.0, 20.0], np.float32))
    action = random_action(box, np.random.default_rng(2))
    np.testing.assert_array_equal(action, np.random.default_rng(2).uniform([-1.0, 10.0], [1.0, 20.0]).astype(np.float32))
    assert action.dtype == np.float32


def test_a_replay_buffer_is_sized_to_the_most_transitions_the_run_can_produce(tmp_path):
    continuous = Run(continuous_spec(), tmp_path / "c")
    continuous._start()
    assert continuous.agent.buffer.capacity == 250                    # the budget, not buffer_size's 10⁶
    discrete = Run(discrete_spec("dqn"), tmp_path / "d")
    discrete._start()
    assert discrete.agent.buffer.capacity == 7 * 500                  # episodes × CartPole's time limit
    unlimited = build_spec("dqn", "CliffWalking-v1", 0, "smoke", RunRequest(episodes=7, overrides={"hidden": [8]}))
    unlimited = dataclasses.replace(unlimited, plan=dataclasses.replace(
        unlimited.plan, spec=dataclasses.replace(unlimited.plan.spec, max_episode_steps=None)))
    endless = Run(unlimited, tmp_path / "e")
    endless._start()
    assert endless.agent.buffer.capacity == unlimited.config.buffer_size   # no time limit: no bound but its own


def test_evaluate_averages_exploration_free_episodes_from_seeds_of_its_own(tmp_path):
    spec = build_spec("td3", "Reacher-v5", 0, "smoke", RunRequest(steps=100, overrides=cfg.parse_assignments(
        ["actor_hidden=[16]", "critic_hidden=[16]"])))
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
    log = []
    evaluate(run.agent, env, 2, seed=3, index=2, on_step=lambda t: log.append(("step", t)),
             on_frame=lambda t: log.append(("frame", t)))
    assert [t for kind, t in log if kind == "step"] == [*range(lengths[0] + 1), *range(lengths[1] + 1)]
    second_reset = [i for i, entry in enumerate(log) if entry == ("step", 0)][1]
    # frames every FRAME_EVERY steps from the first, of the first episode only
    assert [t for kind, t in log[:second_reset] if kind == "frame"] == list(range(1, lengths[0] + 1, FRAME_EVERY))
    assert not [t for kind, t in log[second_reset:] if kind == "frame"]


def test_episodes_to_max_return_is_the_first_episode_that_reaches_it(tmp_path):
    """The threshold is set to a return the run first reaches exactly, at an episode past the first: it
    tells `>=` from `>`, and a count from an index."""
    spec = discrete_spec()
    assert execute(spec, tmp_path / "plain") == "done"
    returns = tables(spec, tmp_path / "plain")[1]["return"]
    record = next(k for k in range(1, len(returns)) if returns[k] > returns[:k].max())
    target = dataclasses.replace(spec, plan=dataclasses.replace(
        spec.plan, spec=dataclasses.replace(spec.plan.spec, max_return=float(returns[record]))))
    assert execute(target, tmp_path / "target") == "done"
    assert tables(target, tmp_path / "target")[2]["episodes_to_max_return"] == record + 1
    assert tables(spec, tmp_path / "plain")[2]["episodes_to_max_return"] is None     # CartPole's has none


@pytest.mark.parametrize("every, expected", [(0.0, True), (1e9, False)])
def test_a_checkpoint_is_saved_between_episodes_when_its_period_is_up_and_not_before(every, expected, tmp_path):
    spec = dataclasses.replace(continuous_spec(), checkpoint_every_s=every)
    directory = spec.key.directory(tmp_path)
    seen = []

    def on_progress(spent, budget):
        path = checkpoint.latest(directory / "checkpoint")
        seen.append(None if path is None else checkpoint.read(path)["progress"]["env_steps"])

    assert execute(spec, tmp_path, on_progress=on_progress) == "done"
    steps = tables(spec, tmp_path)[1]["step"].tolist()
    # saved after each episode (the callback sees the one before); never in the middle of the budget otherwise
    assert seen[2:len(steps)] == (steps[1:len(steps) - 1] if expected else [None] * (len(steps) - 2))


def test_a_stop_request_checkpoints_and_the_run_resumes_to_the_uninterrupted_numbers(tmp_path, capsys):
    spec = continuous_spec()
    started = time.monotonic()
    assert execute(spec, tmp_path / "straight") == "done"
    spent = {"steps": 0}
    stopped = execute(spec, tmp_path / "stopped", on_progress=lambda done, total: spent.update(steps=done),
                      stop_requested=lambda: spent["steps"] >= 150)
    assert stopped == "stopped"
    evaluations, episodes, status = tables(spec, tmp_path / "stopped")
    assert status["state"] == "stopped" and 150 <= status["env_steps"] < 250
    assert 0 < status["wall_time_s"] < time.monotonic() - started
    assert episodes["step"].iloc[-1] == status["env_steps"] and evaluations["step"].tolist() == [0, 100]
    capsys.readouterr()
    assert execute(spec, tmp_path / "stopped") == "done"
    assert capsys.readouterr().out.splitlines()[0] == (f"resuming {spec.key} from {status['env_steps']} steps, "
                                                      f"episode {status['episodes']}")
    for straight, resumed in zip(tables(spec, tmp_path / "straight")[:2], tables(spec, tmp_path / "stopped")[:2]):
        pd.testing.assert_frame_equal(resumed, straight, check_exact=True)
    resumed_status = tables(spec, tmp_path / "stopped")[2]
    assert resumed_status["starts"] == 2 and resumed_status["wall_time_s"] > status["wall_time_s"]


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
    # the episode under way when it diverged: the first to end past step 130, not yet counted
    assert status["env_steps"] > 130 and status["episodes"] > 0
    assert status["reason"].endswith(f"after episode {status['episodes']}")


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
    marked = json.loads((directory / "status.json").read_text())
    assert marked["state"] == "corrupt" and marked["reason"].startswith(f"{path} is not resumed: ")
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


def recorded(path: Path) -> dict[str, list[tuple[int, float]]]:
    """(step, value) of every scalar series in a rerun recording, read with rerun's own reader."""
    import rerun.chunk
    series: dict[str, list[tuple[int, float]]] = {}
    for chunk in rerun.chunk.RrdReader(str(path)).stream():
        data = chunk.to_record_batch().to_pydict()
        if "Scalars:scalars" in data and "step" in data:
            series.setdefault(chunk.entity_path, []).extend(
                (step, value[0]) for step, value in zip(data["step"], data["Scalars:scalars"]))
    return {name: sorted(values) for name, values in series.items()}


def test_the_viewer_records_what_the_run_computed_and_changes_none_of_it(tmp_path):
    """The recording's curves are the stored tables, point for point, a resumed run's history included.
    (Frames are left to tests/test_viewer.py's CLI runs: a second renderer in one process aborts MuJoCo.)"""
    from suite.viewer.rerun_log import ViewerOptions
    plain = continuous_spec("amtd")
    viewed = dataclasses.replace(plain, viewer=ViewerOptions(mode="save"))
    started = time.monotonic()
    assert execute(plain, tmp_path / "plain") == "done"
    spent = {"steps": 0}
    assert execute(viewed, tmp_path / "viewed", on_progress=lambda done, total: spent.update(steps=done),
                   stop_requested=lambda: spent["steps"] >= 150) == "stopped"
    stopped_at = tables(viewed, tmp_path / "viewed")[2]["env_steps"]
    assert execute(viewed, tmp_path / "viewed") == "done"
    evaluations, episodes, _ = tables(viewed, tmp_path / "viewed")
    for straight, shown in zip(tables(plain, tmp_path / "plain")[:2], (evaluations, episodes)):
        pd.testing.assert_frame_equal(shown, straight, check_exact=True)
    series = recorded(viewed.key.directory(tmp_path / "viewed") / "run.rrd")
    assert series["/curves/eval/return"] == list(zip(evaluations["step"], evaluations["return_mean"]))
    assert series["/curves/train/return"] == list(zip(episodes["step"], episodes["return"]))
    assert series["/agent/losses/critic"] == list(zip(*episodes[["step", "losses/critic"]].dropna().to_numpy().T))
    # the speed of the episodes this process ran (the stored history has no speeds to replay)
    assert [step for step, _ in series["/curves/speed/steps_per_second"]] == \
        episodes["step"][episodes["step"] > stopped_at].tolist()
    elapsed = time.monotonic() - started
    assert all(speed >= step / elapsed for step, speed in series["/curves/speed/steps_per_second"])
    import rerun.chunk
    entities = {chunk.entity_path for chunk in rerun.chunk.RrdReader(str(viewed.key.directory(tmp_path / "viewed")
                                                                          / "run.rrd")).stream()}
    assert {"/trace/score", "/trace/kept"} <= entities                  # amtd explains its episodes


def test_with_a_refresh_due_after_every_episode_the_status_says_running_and_where_the_run_is(tmp_path, monkeypatch):
    """The status shown by `suite status` while a run trains (refreshed every STATUS_EVERY_S): set to 0, it
    is rewritten after every episode, before the next one's progress callback."""
    from suite.run import loop
    monkeypatch.setattr(loop, "STATUS_EVERY_S", 0.0)
    spec = continuous_spec()
    directory = spec.key.directory(tmp_path)
    seen = []
    assert execute(spec, tmp_path, on_progress=lambda spent, budget: seen.append(
        (lambda status: (status["state"], status["env_steps"]))(json.loads((directory / "status.json").read_text())))) \
        == "done"
    steps = tables(spec, tmp_path)[1]["step"].tolist()
    assert seen[1:len(steps)] == [("running", step) for step in steps[:-1]]


def test_the_viewer_shows_an_agent_that_does_not_explain_its_episodes(tmp_path):
    """Catches: the trace asked of every agent (td3 has none to give: the run would fail)."""
    from suite.viewer.rerun_log import ViewerOptions
    spec = dataclasses.replace(continuous_spec(budget=150), viewer=ViewerOptions(mode="save"))
    assert execute(spec, tmp_path) == "done"
    episodes = tables(spec, tmp_path)[1]
    series = recorded(spec.key.directory(tmp_path) / "run.rrd")
    assert series["/curves/train/return"] == list(zip(episodes["step"], episodes["return"]))


def test_a_continuous_run_reports_progress_within_an_episode_without_changing_what_it_computes(tmp_path):
    """InvertedPendulum's untrained episodes are short, HalfCheetah's one episode is 1,000 steps: `on_steps`
    is called every STEP_PROGRESS_EVERY steps inside it, and the run's numbers are those of a run without it."""
    from suite.run.loop import STEP_PROGRESS_EVERY, Run
    from suite.run.runner import build_spec
    import pandas as pd
    spec = build_spec("td3", "HalfCheetah-v5", 0, "smoke", RunRequest(steps=600,
                      overrides={"actor_hidden": [16], "critic_hidden": [16]}))
    seen = []
    run = Run(spec, tmp_path / "a")
    run.on_steps = seen.append
    run.execute()
    assert seen == list(range(STEP_PROGRESS_EVERY, 601, STEP_PROGRESS_EVERY))
    Run(spec, tmp_path / "b").execute()
    read = lambda root: pd.read_csv(spec.key.directory(root) / "eval.csv")
    pd.testing.assert_frame_equal(read(tmp_path / "a"), read(tmp_path / "b"))
