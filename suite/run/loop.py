"""The training loop: environments, budget, evaluation, checkpoints and storage, for any agent.

A run is deterministic given its seed (CPU, one thread): training episodes and evaluations restart
from derived seeds, and every random number generator is saved at episode boundaries, so a run that
is killed and started again ends with exactly the numbers of an uninterrupted one.
"""

from __future__ import annotations

import math
import os
import platform
import resource
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from suite.run import checksum
from suite.core import config as cfg
from suite.run import store
from suite.core.agent import EnvInfo, Transition
from suite.envs.registry import EnvPlan, make_env
from suite.core.seeding import derive_seed
from suite.matrix.experiment import Method
from suite.run.store import RunKey
from suite.viewer.rerun_log import FRAME_EVERY, RENDER_HELP, RunViewer, ViewerOptions


STATUS_EVERY_S = 2.0
"""How often a running run refreshes status.json (its progress, read by `suite status` and the matrix display)."""


class NonFiniteLoss(RuntimeError):
    """A loss or metric became NaN or infinite: the run has diverged and is marked failed."""


class CorruptCheckpoint(RuntimeError):
    """A stored checkpoint fails its checksum or does not load: it is never used, the run is marked corrupt."""


@dataclass(frozen=True)
class RunSpec:
    """Everything that decides what a run computes."""

    key: RunKey
    plan: EnvPlan
    agent_class: type
    config: Any
    method: Method
    """The registered algorithm or named variant (its name is `key.algo`, the run directory's name)."""
    device: str = "cpu"
    threads: int = 1
    checkpoint_every_s: float = 60.0
    viewer: ViewerOptions | None = None
    """rerun logging (--rerun): how the run is shown, not what it computes."""

    @property
    def discrete(self) -> bool:
        return self.plan.spec.kind == "discrete"


@dataclass
class Progress:
    """The state of the loop that a checkpoint saves beside the agent's."""

    env_steps: int = 0
    episodes: int = 0
    wall_time_s: float = 0.0
    evaluations: list[dict] = field(default_factory=list)
    episode_log: list[dict] = field(default_factory=list)
    episodes_to_max_return: int | None = None
    episodes_traced: int = 0
    """Evaluations so far that have had the next episode's trace stored."""


class StopRequested(Exception):
    """Raised inside the loop when the caller asked to stop; the run is checkpointed first."""


class RunPruned(Exception):
    """Raised by an `on_evaluation` callback (a tuner's pruner) to end the run early, marked pruned."""


def _random_action(space, rng: np.random.Generator):
    if hasattr(space, "n"):
        return int(rng.integers(space.n))
    return rng.uniform(space.low, space.high).astype(space.dtype)


def evaluate(agent, env, episodes: int, seed: int, index: int,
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


def _check_finite(metrics: dict, where: str) -> None:
    bad = {k: v for k, v in metrics.items() if isinstance(v, float) and not math.isfinite(v)}
    if bad:
        raise NonFiniteLoss(f"non-finite values {bad} {where}")


def _peak_memory_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class Run:
    """One run of one agent on one environment with one seed, resumable from its directory."""

    def __init__(self, spec: RunSpec, results: Path,
                 on_progress: Callable[[int, int], None] | None = None,
                 stop_requested: Callable[[], bool] | None = None,
                 on_evaluation: Callable[[list[dict]], None] | None = None):
        self.spec = spec
        self.dir = spec.key.directory(results)
        self.checkpoint_dir = self.dir / "checkpoint"
        self.on_progress = on_progress or (lambda done, total: None)
        self.stop_requested = stop_requested or (lambda: False)
        self.on_evaluation = on_evaluation or (lambda evaluations: None)
        self.viewer: RunViewer | None = None
        self.starts = 0

    # -- storage -----------------------------------------------------------------------------
    def _write_status(self, state: str, progress: Progress, **extra) -> None:
        steps_per_second = progress.env_steps / progress.wall_time_s if progress.wall_time_s else None
        store.write_json(self.dir / "status.json", {
            "state": state, "env_steps": progress.env_steps, "episodes": progress.episodes,
            "evaluations": len(progress.evaluations),
            "budget": self.spec.plan.budget, "unit": self.spec.plan.unit,
            "wall_time_s": progress.wall_time_s, "steps_per_second": steps_per_second,
            "peak_memory_mb": _peak_memory_mb(), "episodes_to_max_return": progress.episodes_to_max_return,
            "starts": self.starts, "pid": os.getpid(), "host": platform.node(),
            "updated": time.time(), **extra})

    def _write_tables(self, progress: Progress) -> None:
        store.write_table(self.dir / "eval.csv", progress.evaluations)
        store.write_table(self.dir / "episodes.csv", progress.episode_log)

    def _store_trace(self, agent, progress: Progress) -> None:
        """An agent that explains its episodes (`episode_trace`) has the first episode after every
        evaluation stored as traces/episode-<n>.csv."""
        if not hasattr(agent, "episode_trace") or progress.episodes_traced >= len(progress.evaluations):
            return
        trace = agent.episode_trace()
        if trace:
            store.write_table(self.dir / "traces" / f"episode-{progress.episodes}.csv", trace.rows())
            progress.episodes_traced = len(progress.evaluations)

    def _show_episode(self, agent, progress: Progress) -> None:
        wall = time.monotonic() - self._started
        self.viewer.episode(progress.episode_log[-1], progress.env_steps / wall if wall > 0 else None)
        trace = agent.episode_trace() if hasattr(agent, "episode_trace") else None
        if trace:
            self.viewer.trace(trace, progress.env_steps, progress.episodes)

    def _save_checkpoint(self, agent, progress: Progress, rng: np.random.Generator, run_state: str = "running") -> None:
        """Save everything needed to continue, then the tables and the run's state (`run_state`) beside it.

        The previous checkpoint is kept (state.prev.pt) until the new one is complete; their SHA-256 digests
        are recorded (checksums.json) before any rename and checked when a checkpoint is read."""
        state = {"progress": progress.__dict__, "rng": rng.bit_generator.state, "agent": agent.state_dict(),
                 "torch_rng": torch.get_rng_state()}
        if torch.cuda.is_available():
            state["cuda_rng"] = torch.cuda.get_rng_state_all()
        path = self.checkpoint_dir / "state.pt"
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(".state.pt.tmp")
        torch.save(state, tmp)
        previous = self.checkpoint_dir / "state.prev.pt"
        checksum.record(self.checkpoint_dir, checksum.sha256(tmp), existing=[path, previous])
        if path.exists():
            os.replace(path, previous)
        os.replace(tmp, path)
        self._write_tables(progress)
        self._write_status(run_state, progress)

    def _save_policy(self, agent) -> None:
        """policy.pt: what acting needs, as a plain state_dict (`suite.run.policy.load_policy` reads it)."""
        from suite.run.policy import POLICY_FILE, policy_state
        path = self.dir / POLICY_FILE
        tmp = path.with_name(f".{POLICY_FILE}.tmp")
        torch.save(policy_state(agent), tmp)
        os.chmod(tmp, store.FILE_MODE)
        os.replace(tmp, path)

    def _load_checkpoint(self, agent, rng: np.random.Generator) -> Progress | None:
        """The latest checkpoint, verified; the previous one where a save was cut between its two renames."""
        path = self.checkpoint_dir / "state.pt"
        previous = self.checkpoint_dir / "state.prev.pt"
        if not path.exists() and previous.exists():
            path = previous
        if not path.exists():
            return None
        state = read_checkpoint(path)
        agent.load_state_dict(state["agent"])
        rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        if "cuda_rng" in state and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(state["cuda_rng"])
        return Progress(**state["progress"])

    # -- the loop ----------------------------------------------------------------------------
    def execute(self) -> str:
        """Train to the budget (or until asked to stop); returns the final state."""
        spec = self.spec
        torch.set_num_threads(spec.threads)
        progress = Progress()
        try:
            return self._train(progress)
        except StopRequested:
            return "stopped"
        except RunPruned as pruned:
            self._write_tables(progress)
            self._write_status("pruned", progress, reason=str(pruned))
            return "pruned"
        except CorruptCheckpoint as error:
            # nothing but the state is written: the tables and the recorded progress stay as they were
            store.write_json(self.dir / "status.json", {**(store.read_status(self.dir) or {}), "state": "corrupt",
                                                        "reason": str(error), "traceback": None})
            return "corrupt"
        except Exception as error:
            self._write_status("failed", progress, reason=f"{type(error).__name__}: {error}",
                               traceback=traceback.format_exc())
            return "failed"
        finally:
            if self.viewer is not None:
                self.viewer.close()

    def _train(self, progress: Progress) -> str:
        spec, plan, seed = self.spec, self.spec.plan, self.spec.key.seed
        torch.manual_seed(derive_seed(seed, "torch"))
        rng = np.random.default_rng(derive_seed(seed, "harness"))
        frames = spec.viewer is not None and spec.viewer.frames
        env, eval_env = make_env(plan.spec), make_env(plan.spec, render_mode="rgb_array" if frames else None)
        info = EnvInfo(observation_space=env.observation_space, action_space=env.action_space,
                       random_steps=plan.random_steps, seed=seed, device=spec.device,
                       workdir=self.checkpoint_dir / "agent")
        agent = spec.agent_class(spec.config, info)
        restored = self._load_checkpoint(agent, rng)
        if restored is not None:
            progress.__dict__.update(restored.__dict__)
            print(f"resuming {spec.key} from {progress.env_steps} steps, episode {progress.episodes}", flush=True)
        self.starts = (store.read_status(self.dir) or {}).get("starts", 0) + 1
        self._write_status("running", progress)
        if spec.viewer is not None:
            self.viewer = RunViewer(spec.viewer, f"{spec.key.env}/{spec.key.algo}/seed-{seed}", self.dir)
            self.viewer.replay(progress.episode_log, progress.evaluations)
        rendering = frames

        def on_frame(t: int) -> None:
            nonlocal rendering
            if not rendering:
                return
            try:
                self.viewer.frame(eval_env.render(), progress.env_steps, progress.episodes, t)
            except Exception as error:  # noqa: BLE001 - any renderer failure: say why once, go on without
                rendering = False
                print(f"--rerun-frames: no frames ({type(error).__name__}: {error}); {RENDER_HELP}", flush=True)

        def record_evaluation() -> None:
            index = len(progress.evaluations)
            result = evaluate(agent, eval_env, plan.eval_episodes, seed, index, on_frame if frames else None)
            progress.evaluations.append({"step": progress.env_steps, "episode": progress.episodes, **result})
            store.write_table(self.dir / "eval.csv", progress.evaluations)
            if self.viewer is not None:
                self.viewer.evaluation(progress.evaluations[-1])
            self.on_evaluation(progress.evaluations)

        if not progress.evaluations:
            record_evaluation()
        last_checkpoint = last_status = time.monotonic()
        started = self._started = time.monotonic() - progress.wall_time_s
        while not self._budget_spent(progress):
            self._run_episode(agent, env, rng, progress, record_evaluation)
            progress.wall_time_s = time.monotonic() - started
            self.on_progress(self._spent(progress), plan.budget)
            if time.monotonic() - last_status >= STATUS_EVERY_S:
                self._write_status("running", progress)
                last_status = time.monotonic()
            if self.stop_requested():
                self._save_checkpoint(agent, progress, rng, run_state="stopped")
                raise StopRequested
            if time.monotonic() - last_checkpoint >= spec.checkpoint_every_s and not self._budget_spent(progress):
                self._save_checkpoint(agent, progress, rng)
                last_checkpoint = time.monotonic()
        if not spec.discrete and progress.evaluations[-1]["step"] != progress.env_steps:
            record_evaluation()
        progress.wall_time_s = time.monotonic() - started
        self._save_policy(agent)
        self._save_checkpoint(agent, progress, rng, run_state="done")  # the final agent stays, to look at later
        env.close()
        eval_env.close()
        return "done"

    def _spent(self, progress: Progress) -> int:
        return progress.episodes if self.spec.discrete else progress.env_steps

    def _budget_spent(self, progress: Progress) -> bool:
        return self._spent(progress) >= self.spec.plan.budget

    def _run_episode(self, agent, env, rng, progress: Progress, record_evaluation) -> None:
        plan, seed, discrete = self.spec.plan, self.spec.key.seed, self.spec.discrete
        obs, _ = env.reset(seed=derive_seed(seed, "train-episode", progress.episodes))
        episode_return, length = 0.0, 0
        while True:
            if progress.env_steps < plan.random_steps:
                action = _random_action(env.action_space, rng)
            else:
                action = agent.act(obs, explore=True)
            next_obs, reward, terminated, truncated, _ = env.step(action)
            agent.observe(Transition(obs, action, float(reward), next_obs, bool(terminated), bool(truncated)))
            progress.env_steps += 1
            episode_return += float(reward)
            length += 1
            obs = next_obs
            if not discrete and progress.env_steps % plan.eval_every == 0:
                record_evaluation()
            if terminated or truncated:
                break
            if not discrete and progress.env_steps >= plan.budget:
                return  # the budget ends mid-episode: nothing is learnt after the last evaluation

        metrics = agent.end_episode()
        _check_finite(metrics, f"after episode {progress.episodes}")
        self._store_trace(agent, progress)
        progress.episode_log.append({"episode": progress.episodes, "step": progress.env_steps,
                                     "return": episode_return, "length": length,
                                     "terminated": bool(terminated), **metrics})
        if self.viewer is not None:
            self._show_episode(agent, progress)
        max_return = plan.spec.max_return
        if progress.episodes_to_max_return is None and max_return is not None and episode_return >= max_return:
            progress.episodes_to_max_return = progress.episodes + 1
        progress.episodes += 1
        if discrete and progress.episodes % plan.eval_every == 0:
            record_evaluation()


def read_checkpoint(path: Path) -> dict:
    """A checkpoint, verified against the recorded SHA-256 digests (those written before checksums have none)."""
    if checksum.verified(path) is False:
        raise CorruptCheckpoint(f"{path} fails its checksum (the file was changed or cut after it was written)")
    try:
        return torch.load(path, weights_only=False)
    except Exception as error:  # noqa: BLE001 - any unreadable checkpoint is corrupt, whatever torch raises
        raise CorruptCheckpoint(f"{path} cannot be read ({type(error).__name__}: {error})") from None


def resolved_config(spec: RunSpec) -> dict:
    """What decides the run's numbers (compared on resume) plus provenance (not compared)."""
    plan = spec.plan
    return {
        "profile": spec.key.profile, "env": spec.key.env, "algo": spec.method.algo, "seed": spec.key.seed,
        "budget": plan.budget, "unit": plan.unit, "eval_every": plan.eval_every,
        "eval_episodes": plan.eval_episodes, "random_steps": plan.random_steps,
        "max_episode_steps": plan.spec.max_episode_steps, "wrappers": list(plan.spec.wrappers),
        "device": spec.device, "threads": spec.threads, "algo_config": cfg.to_dict(spec.config),
        # only where given, so that runs stored before the option existed compare equal
        **({"env_kwargs": dict(plan.spec.kwargs)} if plan.spec.kwargs else {}),
    }
