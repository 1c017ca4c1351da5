"""A trained agent back from its run directory, built by the same code that trained it.

`load_agent` restores the whole agent from a checkpoint (the final one of a finished run, or the latest
of one in progress); `load_policy` restores only what acting needs, from the run's `policy.pt` (a plain
state_dict, loadable with `torch.load(..., weights_only=True)`), and returns a callable from an
observation to the action of the exploration-free policy.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from suite.core import config as cfg
from suite.core.agent import EnvInfo
from suite.core.errors import UsageError
from suite.envs.registry import EnvSpec, env_spec, make_env
from suite.methods.registry import algorithm
from suite.run import checkpoint
from suite.run import store
from suite.run.rundir import POLICY_FILE

RUN_FIELDS = {"algo": str, "env": str, "seed": int, "algo_config": dict}
"""What a run's config.json must hold for its agent to be rebuilt."""


def stored_run(run_dir: Path) -> tuple[dict, EnvSpec]:
    """The stored resolved configuration of a run and the environment it ran on."""
    path = Path(run_dir) / "config.json"
    if not path.exists():
        raise UsageError(f"{run_dir} is not a run directory (no config.json); give <results>/<profile>/<env>/"
                         "<method>/seed-<n>")
    stored = store.read_json(path)
    run = stored.get("run") if isinstance(stored, dict) else None
    if not isinstance(run, dict) or not all(isinstance(run.get(key), want) for key, want in RUN_FIELDS.items()):
        raise UsageError(f"{path} is not a run's configuration (it needs a run table with "
                         f"{', '.join(RUN_FIELDS)}): {run_dir} is not a run directory of this suite")
    spec = env_spec(run["env"])
    spec = EnvSpec(**{**spec.__dict__, "max_episode_steps": run.get("max_episode_steps"),
                      "wrappers": tuple(run.get("wrappers", ())),
                      "kwargs": tuple(sorted(run.get("env_kwargs", {}).items()))})
    return run, spec


def _load_into(module: Any, state: dict, run: dict, source: Path) -> None:
    """`state` into `module`, or CorruptCheckpoint where its tensors do not fit the agent that the run's
    config.json describes (a checkpoint of another environment or configuration)."""
    try:
        module.load_state_dict(state)
    except (RuntimeError, KeyError, TypeError) as error:
        first = str(error).strip().splitlines()
        raise checkpoint.CorruptCheckpoint(
            f"{source} does not fit the {run['algo']} agent on {run['env']} that its run's config.json describes "
            f"({first[-1].strip() if first else type(error).__name__}): it belongs to another run") from None


def _fresh_agent(run: dict, spec: EnvSpec, workdir: Path, device: str = "cpu"):
    agent_class = algorithm(run["algo"]).agent_class()
    overrides = dict(run["algo_config"])
    if "buffer_size" in overrides:            # acting needs no replay: a one-row buffer in a scratch directory
        overrides.update(buffer_size=1, **({"batch_size": 1} if "batch_size" in overrides else {}))
    config = cfg.with_overrides(agent_class.Config(), overrides)
    env = make_env(spec)
    try:
        info = EnvInfo(observation_space=env.observation_space, action_space=env.action_space, random_steps=0,
                       seed=int(run["seed"]), device=device, workdir=workdir)
    finally:
        env.close()
    return agent_class(config, info)


def load_agent(run_dir: Path, device: str = "cpu") -> tuple[Any, dict, EnvSpec, tempfile.TemporaryDirectory]:
    """The agent of a run's latest checkpoint (a finished run's is its final agent), its stored run
    configuration and environment. The scratch directory must outlive the agent."""
    run, spec = stored_run(run_dir)
    path = Path(run_dir) / "checkpoint" / checkpoint.LATEST
    if not path.exists():
        raise UsageError(f"{run_dir} has no checkpoint to load (checkpoint/state.pt): run it first")
    scratch = tempfile.TemporaryDirectory(prefix="suite-agent-")
    try:
        agent = _fresh_agent(run, spec, Path(scratch.name), device)
        _load_into(agent, checkpoint.read(path)["agent"], run, path)
    except BaseException:
        scratch.cleanup()
        raise
    return agent, run, spec, scratch


def policy_state(agent) -> dict[str, torch.Tensor]:
    """What acting needs, as one flat state_dict of tensors: '<module>.<parameter>'."""
    return {f"{name}.{key}": value.detach().cpu() for name, module in agent.policy_modules().items()
            for key, value in module.state_dict().items()}


def load_policy(run_dir: Path, device: str = "cpu") -> Callable[[np.ndarray], Any]:
    """The exploration-free policy of a finished run, from its policy.pt: obs → action."""
    path = Path(run_dir) / POLICY_FILE
    if not path.exists():
        raise UsageError(f"{run_dir} has no {POLICY_FILE}: only a finished run stores its policy")
    run, spec = stored_run(run_dir)
    scratch = tempfile.TemporaryDirectory(prefix="suite-policy-")
    agent = _fresh_agent(run, spec, Path(scratch.name), device)
    state = torch.load(path, weights_only=True, map_location=device)
    for name, module in agent.policy_modules().items():
        prefix = f"{name}."
        _load_into(module, {k.removeprefix(prefix): v for k, v in state.items() if k.startswith(prefix)}, run, path)

    def policy(obs: np.ndarray, _keep=scratch) -> Any:
        return agent.act(obs, explore=False)

    return policy
