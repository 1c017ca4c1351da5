"""The training loop: environments, budget and evaluation, for any agent.

A run is deterministic given its seed (CPU, one thread): training episodes and evaluations restart
from derived seeds, and every random number generator is saved at episode boundaries, so a run that
is killed and started again ends with exactly the numbers of an uninterrupted one. What the loop
writes goes through the run's `RunDir`; what it saves to resume, through `suite.run.checkpoint`.
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from suite.core.agent import Agent, EnvInfo, ExplainsEpisodes, Transition
from suite.core.seeding import derive_seed
from suite.envs.registry import make_env
from suite.run import checkpoint, store
from suite.run.provenance import provenance
from suite.run.rundir import RunDir
from suite.run.spec import RunSpec
from suite.run.state import RunState
from suite.viewer.rerun_log import FRAME_EVERY, RENDER_HELP, RunViewer

STEP_PROGRESS_EVERY = 100
"""How often, in environment steps, a continuous run reports progress within an episode (`Run.on_steps`): a
run whose one episode is its whole budget would otherwise show nothing until it ends."""
STATUS_EVERY_S = 2.0
"""How often a running run refreshes status.json (its progress, read by `suite status` and the matrix display)."""


class NonFiniteLoss(RuntimeError):
    """A loss or metric became NaN or infinite: the run has diverged and is marked failed."""


class StopRequested(Exception):
    """Raised inside the loop when the caller asked to stop; the run is checkpointed first."""


class RunPruned(Exception):
    """Raised by an `on_evaluation` callback (a tuner's pruner) to end the run early, marked pruned."""


@dataclass
class LoopState:
    """The state of the loop that a checkpoint saves beside the agent's (stored as a plain dict: its
    field names are the checkpoint's keys)."""

    env_steps: int = 0
    episodes: int = 0
    wall_time_s: float = 0.0
    evaluations: list[dict] = field(default_factory=list)
    episode_log: list[dict] = field(default_factory=list)
    episodes_to_max_return: int | None = None
    episodes_traced: int = 0
    """Evaluations so far that have had the next episode's trace stored."""


def random_action(space, rng: np.random.Generator):
    if hasattr(space, "n"):
        return int(rng.integers(space.n))
    return rng.uniform(space.low, space.high).astype(space.dtype)


def evaluate(agent: Agent, env, episodes: int, seed: int, index: int,
             on_frame: Callable[[int], None] | None = None, on_step: Callable[[int], None] | None = None,
             seeds: list[int] | None = None) -> dict:
    """Mean return of the exploration-free policy over `episodes`, from a seed of this evaluation's own
    (or the given `seeds`, one per episode). `on_frame(t)` is called every FRAME_EVERY steps of the first
    episode (the viewer's frames), `on_step(t)` after the reset and every step of every episode (a video);
    neither changes what is computed."""
    returns, lengths = [], []
    for episode in range(episodes):
        episode_seed = derive_seed(seed, "eval", index * 10_000 + episode) if seeds is None else seeds[episode]
        obs, _ = env.reset(seed=episode_seed)
        total, length, done = 0.0, 0, False
        if on_step is not None:
            on_step(0)
        while not done:
            obs, reward, terminated, truncated, _ = env.step(agent.act(obs, explore=False))
            total += float(reward)
            length += 1
            done = terminated or truncated
            if on_frame is not None and episode == 0 and length % FRAME_EVERY == 1:
                on_frame(length)
            if on_step is not None:
                on_step(length)
        returns.append(total)
        lengths.append(length)
    values = np.asarray(returns)
    return {"return_mean": float(values.mean()), "return_std": float(values.std()),
            "return_min": float(values.min()), "return_max": float(values.max()),
            "length_mean": float(np.mean(lengths))}


def check_finite(metrics: dict, where: str) -> None:
    bad = {k: v for k, v in metrics.items() if isinstance(v, float) and not math.isfinite(v)}
    if bad:
        raise NonFiniteLoss(f"non-finite values {bad} {where}")


class Run:
    """One run of one agent on one environment with one seed, resumable from its directory.

    Callbacks: `on_progress(spent, budget)` after every episode, `on_steps(env_steps)` every STEP_PROGRESS_EVERY
    steps of a continuous run (a progress display; it must not change what is computed), `stop_requested()` polled after every
    episode, `on_evaluation(evaluations)` after every evaluation (it may raise RunPruned)."""

    def __init__(self, spec: RunSpec, results: Path,
                 on_progress: Callable[[int, int], None] | None = None,
                 stop_requested: Callable[[], bool] | None = None,
                 on_evaluation: Callable[[list[dict]], None] | None = None):
        self.spec = spec
        self.dir = RunDir(spec.key.directory(results))
        self.on_progress = on_progress or (lambda done, total: None)
        self.stop_requested = stop_requested or (lambda: False)
        self.on_evaluation = on_evaluation or (lambda evaluations: None)
        self.on_steps: Callable[[int], None] | None = None
        self.viewer: RunViewer | None = None
        self.rendering = False
        self.starts = 0
        self.state = LoopState()

    # -- what the run writes -----------------------------------------------------------------
    def _write_status(self, state: RunState, **extra) -> None:
        s = self.state
        self.dir.write_status(state, env_steps=s.env_steps, episodes=s.episodes, evaluations=len(s.evaluations),
                              budget=self.spec.plan.budget, unit=self.spec.plan.unit, wall_time_s=s.wall_time_s,
                              steps_per_second=s.env_steps / s.wall_time_s if s.wall_time_s else None,
                              episodes_to_max_return=s.episodes_to_max_return, starts=self.starts, **extra)

    def _save_checkpoint(self, run_state: RunState = RunState.RUNNING) -> None:
        """Save everything needed to continue, then the tables and the run's state (`run_state`) beside it."""
        checkpoint.save(self.dir.checkpoint, vars(self.state), self.agent.state_dict(), self.rng)
        self.dir.write_tables(self.state.evaluations, self.state.episode_log)
        self._write_status(run_state)

    def _store_trace(self) -> None:
        """An agent that explains its episodes has the first episode after every evaluation stored as
        traces/episode-<n>.csv."""
        if not isinstance(self.agent, ExplainsEpisodes) or self.state.episodes_traced >= len(self.state.evaluations):
            return
        trace = self.agent.episode_trace()
        if trace:
            self.dir.write_trace(self.state.episodes, trace.rows())
            self.state.episodes_traced = len(self.state.evaluations)

    # -- the viewer (how the run is shown, never what it computes) ---------------------------
    def _show_episode(self) -> None:
        wall = time.monotonic() - self.started
        self.viewer.episode(self.state.episode_log[-1], self.state.env_steps / wall if wall > 0 else None)
        trace = self.agent.episode_trace() if isinstance(self.agent, ExplainsEpisodes) else None
        if trace:
            self.viewer.trace(trace, self.state.env_steps, self.state.episodes)

    def _frame(self, t: int) -> None:
        if not self.rendering:
            return
        try:
            self.viewer.frame(self.eval_env.render(), self.state.env_steps, self.state.episodes, t)
        except Exception as error:  # noqa: BLE001 - any renderer failure: say why once, go on without
            self.rendering = False
            print(f"--rerun-frames: no frames ({type(error).__name__}: {error}); {RENDER_HELP}", flush=True)

    # -- the loop ----------------------------------------------------------------------------
    def execute(self) -> RunState:
        """Train to the budget (or until asked to stop); returns the final state."""
        torch.set_num_threads(self.spec.threads)
        try:
            return self._train()
        except StopRequested:
            return RunState.STOPPED
        except RunPruned as pruned:
            self.dir.write_tables(self.state.evaluations, self.state.episode_log)
            self._write_status(RunState.PRUNED, reason=str(pruned))
            return RunState.PRUNED
        except checkpoint.CorruptCheckpoint as error:
            self.dir.mark(RunState.CORRUPT, str(error))   # the tables and the recorded progress stay as they were
            return RunState.CORRUPT
        except Exception as error:
            if self.dir.gone():
                print(f"{self.spec.key}: its run directory {self.dir.path} disappeared while it ran (removed under "
                      f"it): nothing more is written there ({type(error).__name__}: {error})", flush=True)
                return RunState.FAILED
            full = store.disk_full(error)
            self._write_status(RunState.FAILED, reason=(f"{full}: free space, then `--retry-failed` resumes it from "
                                                        "its last checkpoint") if full else
                               f"{type(error).__name__}: {error}", traceback=traceback.format_exc())
            return RunState.FAILED
        finally:
            if self.viewer is not None:
                self.viewer.close()

    def _start(self) -> None:
        """Seed, build the environments and the agent, and resume from the latest checkpoint if any. The run's
        start is the one moment its directory is made (a replay into a scratch store needs it); no later write
        recreates it."""
        spec, plan, seed = self.spec, self.spec.plan, self.spec.key.seed
        self.dir.path.mkdir(parents=True, exist_ok=True)
        torch.manual_seed(derive_seed(seed, "torch"))
        self.rng = np.random.default_rng(derive_seed(seed, "harness"))
        self.rendering = spec.viewer is not None and spec.viewer.frames
        self.env = make_env(plan.spec)
        self.eval_env = make_env(plan.spec, render_mode="rgb_array" if self.rendering else None)
        info = EnvInfo(observation_space=self.env.observation_space, action_space=self.env.action_space,
                       random_steps=plan.random_steps, seed=seed, device=spec.device,
                       workdir=self.dir.agent_workdir, max_transitions=self._max_transitions())
        self.agent = spec.agent_class(spec.config, info)
        path = checkpoint.latest(self.dir.checkpoint)
        if path is not None:
            self.state = LoopState(**checkpoint.restore(checkpoint.read(path), self.agent, self.rng))
            print(f"resuming {spec.key} from {self.state.env_steps} steps, episode {self.state.episodes}", flush=True)
        self.starts = (self.dir.status() or {}).get("starts", 0) + 1
        self.dir.append_segment({"start": self.starts, "from_step": self.state.env_steps,
                                 "from_episode": self.state.episodes, "started": time.time(), **provenance()})
        self._write_status(RunState.RUNNING)
        if spec.viewer is not None:
            self.viewer = RunViewer(spec.viewer, f"{spec.key.env}/{spec.key.algo}/seed-{seed}", self.dir.path)
            self.viewer.replay(self.state.episode_log, self.state.evaluations)

    def _max_transitions(self) -> int | None:
        """The most environment steps this run can take: its budget in steps, or its episodes times the
        time limit (None where an episode has none)."""
        if not self.spec.discrete:
            return self.spec.plan.budget
        limit = self.env.spec.max_episode_steps if self.env.spec is not None else None
        return self.spec.plan.budget * limit if limit else None

    def _evaluate(self) -> None:
        s = self.state
        result = evaluate(self.agent, self.eval_env, self.spec.plan.eval_episodes, self.spec.key.seed,
                          len(s.evaluations), self._frame if self.rendering else None)
        s.evaluations.append({"step": s.env_steps, "episode": s.episodes, **result})
        self.dir.write_evaluations(s.evaluations)
        if self.viewer is not None:
            self.viewer.evaluation(s.evaluations[-1])
        self.on_evaluation(s.evaluations)

    def _train(self) -> RunState:
        self._start()
        s = self.state
        if not s.evaluations:
            self._evaluate()
        last_checkpoint = last_status = time.monotonic()
        self.started = time.monotonic() - s.wall_time_s
        while not self._budget_spent():
            self._run_episode()
            s.wall_time_s = time.monotonic() - self.started
            self.on_progress(self._spent(), self.spec.plan.budget)
            if time.monotonic() - last_status >= STATUS_EVERY_S:
                self._write_status(RunState.RUNNING)
                last_status = time.monotonic()
            if self.stop_requested():
                self._save_checkpoint(RunState.STOPPED)
                raise StopRequested
            if time.monotonic() - last_checkpoint >= self.spec.checkpoint_every_s and not self._budget_spent():
                self._save_checkpoint()
                last_checkpoint = time.monotonic()
        if not self.spec.discrete and s.evaluations[-1]["step"] != s.env_steps:
            self._evaluate()
        s.wall_time_s = time.monotonic() - self.started
        from suite.run.policy import policy_state
        self.dir.write_policy(policy_state(self.agent))
        self._save_checkpoint(RunState.DONE)  # the final agent stays, to look at later
        self.dir.drop_agent_workdir()         # its replay buffer does not: only after `done` is on disk
        checkpoint.drop_previous(self.dir.checkpoint)     # nor the checkpoint before the final one
        self.env.close()
        self.eval_env.close()
        return RunState.DONE

    def _spent(self) -> int:
        return self.state.episodes if self.spec.discrete else self.state.env_steps

    def _budget_spent(self) -> bool:
        return self._spent() >= self.spec.plan.budget

    def _run_episode(self) -> None:
        plan, s, discrete, env = self.spec.plan, self.state, self.spec.discrete, self.env
        obs, _ = env.reset(seed=derive_seed(self.spec.key.seed, "train-episode", s.episodes))
        episode_return, length = 0.0, 0
        while True:
            if s.env_steps < plan.random_steps:
                action = random_action(env.action_space, self.rng)
            else:
                action = self.agent.act(obs, explore=True)
            next_obs, reward, terminated, truncated, _ = env.step(action)
            self.agent.observe(Transition(obs, action, float(reward), next_obs, bool(terminated), bool(truncated)))
            s.env_steps += 1
            if self.on_steps is not None and not discrete and s.env_steps % STEP_PROGRESS_EVERY == 0:
                self.on_steps(s.env_steps)
            episode_return += float(reward)
            length += 1
            obs = next_obs
            if not discrete and s.env_steps % plan.eval_every == 0:
                self._evaluate()
            if terminated or truncated:
                break
            if not discrete and s.env_steps >= plan.budget:
                return  # the budget ends mid-episode: nothing is learnt after the last evaluation

        metrics = self.agent.end_episode()
        check_finite(metrics, f"after episode {s.episodes}")
        self._store_trace()
        s.episode_log.append({"episode": s.episodes, "step": s.env_steps, "return": episode_return,
                              "length": length, "terminated": bool(terminated), **metrics})
        if self.viewer is not None:
            self._show_episode()
        max_return = plan.spec.max_return
        if s.episodes_to_max_return is None and max_return is not None and episode_return >= max_return:
            s.episodes_to_max_return = s.episodes + 1
        s.episodes += 1
        if discrete and s.episodes % plan.eval_every == 0:
            self._evaluate()
