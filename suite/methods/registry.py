"""The algorithm registry: a name, the kind of action space it handles, and where its agent lives.

A new algorithm joins the suite (CLI, matrix, tuning) by a row here; the runner never names one.
The agent class carries its typed config as `Agent.Config`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from suite.core.errors import UsageError, unknown


@dataclass(frozen=True)
class Algorithm:
    name: str
    kind: str
    target: str
    summary: str
    display: str
    """The name the paper's figures and table give the method."""

    def agent_class(self):
        module, _, attr = self.target.partition(":")
        return getattr(importlib.import_module(module), attr)

    def config_class(self):
        return self.agent_class().Config


ALGORITHMS = {a.name: a for a in (
    Algorithm("td3", "continuous", "baselines.td3:TD3", "Twin Delayed DDPG (Fujimoto et al. 2018)", "TD3"),
    Algorithm("ddpg", "continuous", "baselines.ddpg:DDPG", "DDPG as the TD3 paper's 'our DDPG'", "DDPG"),
    Algorithm("amtd", "continuous", "algorithms.amtd:AMTD",
              "active multi-step TD on TD3: interval selection + adaptive multi-step target (the paper)",
              "Active Multi-step TD"),
    Algorithm("dqn", "discrete", "baselines.dqn:DQN", "DQN with target network, epsilon-greedy, Huber loss", "DQN"),
    Algorithm("reinforce", "discrete", "baselines.reinforce:Reinforce",
              "Monte-Carlo policy gradient with a learned baseline", "REINFORCE"),
    Algorithm("active-ac", "discrete", "algorithms.active_ac:ActiveActorCritic",
              "active TD(0) actor-critic: one step per interval by δ² + β·entropy (the paper)", "Active TD"),
    Algorithm("ac", "discrete", "baselines.ac:ActorCritic", "one-step TD(0) actor-critic (the paper's vanilla AC)",
              "Actor-critic"),
)}


def algorithm(name: str) -> Algorithm:
    if name not in ALGORITHMS:
        raise unknown("algorithm", name, ALGORITHMS)
    return ALGORITHMS[name]


def check_compatible(algo: Algorithm, env_id: str, env_kind: str) -> None:
    if algo.kind != env_kind:
        fitting = sorted(a.name for a in ALGORITHMS.values() if a.kind == env_kind)
        raise UsageError(f"algorithm {algo.name!r} needs a {algo.kind} action space, but {env_id} is {env_kind}; "
                         f"algorithms for {env_kind} environments: {', '.join(fitting)}")
