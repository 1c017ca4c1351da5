"""What decides a run's numbers: the run specification and its resolved, comparable configuration."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from suite.core import config as cfg
from suite.core.errors import UsageError
from suite.core.agent import Agent
from suite.envs.registry import EnvPlan
from suite.methods.variant import Method
from suite.run.store import RunKey
from suite.viewer.rerun_log import ViewerOptions


@dataclass(frozen=True)
class RunRequest:
    """What a command asks of every run it names beyond which run it is (method, task, seed, profile): built once
    at the command-line edge, validated here, and carried whole to `runner.build_spec` and `matrix.plan.plan`.
    Its two mappings are copies of what it was given, never changed after."""

    steps: int | None = None
    """A budget in environment steps instead of the profile's (continuous tasks; single runs and tuning)."""
    episodes: int | None = None
    """A budget in episodes instead of the profile's (discrete tasks)."""
    overrides: dict[str, Any] = field(default_factory=dict)
    """Algorithm settings (`--set`), applied after the profile's and the method's (`runner.PRECEDENCE`)."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments for the environment's constructor (`--env-kwargs`)."""
    device: str = "cpu"
    threads: int = 1
    checkpoint_every_s: float = 60.0
    viewer: ViewerOptions | None = None
    same_versions: bool = False

    def __post_init__(self):
        object.__setattr__(self, "overrides", dict(self.overrides))
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs))
        if self.threads < 1:
            raise UsageError(f"threads must be >= 1, got {self.threads}")
        if not math.isfinite(self.checkpoint_every_s) or self.checkpoint_every_s < 0:
            raise UsageError(f"--checkpoint-every must be a finite number of seconds >= 0, got {self.checkpoint_every_s}")


@dataclass(frozen=True)
class RunSpec:
    """Everything that decides what a run computes (built and validated by `suite.run.runner.build_spec`)."""

    key: RunKey
    plan: EnvPlan
    agent_class: type[Agent]
    config: cfg.Config
    """An instance of `agent_class.Config`, with the method's and the user's overrides applied."""
    method: Method
    """The registered algorithm or named variant (its name is `key.algo`, the run directory's name)."""
    device: str = "cpu"
    threads: int = 1
    checkpoint_every_s: float = 60.0
    viewer: ViewerOptions | None = None
    """rerun logging (--rerun): how the run is shown, not what it computes."""
    same_versions: bool = False
    """Refuse to resume a stored run under other versions of the packages that compute it (else: a warning)."""

    @property
    def discrete(self) -> bool:
        return self.plan.spec.kind == "discrete"


def resolved_config(spec: RunSpec) -> dict:
    """What decides the run's numbers, as stored in config.json["run"] and compared before a run resumes."""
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
