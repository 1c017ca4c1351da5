"""Replay the start of a stored run and record, after every episode, what its actor does at fixed states.
It answers "did the actor saturate, and when", for the two squashing functions the suite's actors end in:

- a deterministic actor (ddpg, td3, amtd): the pre-tanh output z, the action, Q(s, μ(s)) and ∂Q/∂a. In
  float32, tanh(z) is exactly ±1 for |z| above about 9.1 and its gradient exactly 0, so an actor pushed
  there can never move again.
- a softmax actor (ac, active-ac, reinforce): the entropy, the greedy action's probability p and the gap
  between the largest and smallest logit. ∂log π(a|s)/∂logit_a = 1 − p, so a policy whose greedy
  probability is within 1e-6 of 1 ("saturated") samples nothing else and its gradient toward any other
  action is about a millionth of an untrained one's: it cannot recover either.

The run is rebuilt from its config.json (same algorithm, configuration, seed and protocol; only the budget
is the one given here), so its first steps compute what the stored run computed: the script checks that the
replayed episodes.csv matches the stored one row for row and says so. Nothing is written to the stored run.

    python scripts/probe_actor.py results/claims/InvertedPendulum-v5/ddpg/seed-0 --steps 5000 --out /tmp/probe
    python scripts/probe_actor.py results/claims/CartPole-v1/active-ac/seed-0 --episodes 1000 --out /tmp/probe
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from baselines.common.policies import SoftmaxPolicy
from suite.core.agent import EnvInfo
from suite.envs.registry import make_env
from suite.run.loop import Run
from suite.run.replay import replay_spec

PROBE_STATES = 64
"""Start states (reset seeds 0 … 63) at which the actor is probed."""

SATURATED = 1e-6
"""A softmax state counts as saturated where its greedy action's probability is within this of 1."""


def softmax_actor(agent) -> SoftmaxPolicy | None:
    """The agent's softmax policy, where acting is one (not DQN's ε-greedy argmax of Q)."""
    actors = [module for module in agent.policy_modules().values() if isinstance(module, SoftmaxPolicy)]
    return actors[0] if actors else None


def has_softmax_actor(spec, env) -> bool:
    """Whether the run's agent acts by a softmax policy (asked of a throwaway agent, before the run starts)."""
    with tempfile.TemporaryDirectory(prefix="probe-") as scratch:
        info = EnvInfo(observation_space=env.observation_space, action_space=env.action_space, random_steps=0,
                       seed=0, device="cpu", workdir=Path(scratch))
        return softmax_actor(spec.agent_class(spec.config, info)) is not None


def probe_softmax(actor: SoftmaxPolicy, states: torch.Tensor) -> dict[str, float]:
    with torch.no_grad():
        distribution = actor.distribution(states)
        greedy = distribution.probs.max(dim=1)
        logits = distribution.logits
    gap = logits.max(dim=1).values - logits.min(dim=1).values
    actions = torch.bincount(greedy.indices, minlength=logits.shape[1])
    return {"entropy_mean": float(distribution.entropy().mean()), "p_greedy_mean": float(greedy.values.mean()),
            "p_greedy_min": float(greedy.values.min()), "logit_gap_median": float(gap.median()),
            "saturated": float((1 - greedy.values < SATURATED).double().mean()),
            "greedy_action_share": float(actions.max()) / len(states)}


def probe_tanh(agent, states: torch.Tensor) -> dict[str, float]:
    with torch.no_grad():
        z = agent.actor.body(states)
    action = agent.actor(states).detach().requires_grad_(True)
    q = agent.critic(states, action)
    q = q[0] if isinstance(q, tuple) else q
    (dq_da,) = torch.autograd.grad(q.sum(), action)
    return {"z_mean": float(z.mean()), "z_abs_min": float(z.abs().min()), "z_abs_max": float(z.abs().max()),
            "action_mean": float(action.detach().mean()), "q_mean": float(q.detach().mean()),
            "dq_da_mean": float(dq_da.mean()),
            "tanh_grad_zero": float((torch.tanh(z).abs() == 1.0).double().mean())}


def since(rows: pd.DataFrame, unit: str, mask: pd.Series) -> str:
    """"from <unit> N", N the first row where `mask` holds, or "never"."""
    return f"from {unit} {int(rows.loc[mask.idxmax(), unit])}" if mask.any() else "never"


def summary(rows: pd.DataFrame) -> str:
    """When the actor saturated, in one line (the answer the probe is for)."""
    if "episode" in rows:
        return (f"greedy probability >= 0.99 at every probed state: "
                f"{since(rows, 'episode', rows.p_greedy_min >= 0.99)}; saturated (1 - p < {SATURATED:g}) at a "
                f"probed state: {since(rows, 'episode', rows.saturated > 0)}, "
                f"at every one: {since(rows, 'episode', rows.saturated >= 1)}; at the end: entropy "
                f"{rows.entropy_mean.iloc[-1]:.2e}, median logit gap {rows.logit_gap_median.iloc[-1]:.1f}")
    peak = rows.z_abs_max.idxmax()
    return (f"|z| peaked at {rows.z_abs_max[peak]:.1f} (step {int(rows.step[peak])}); tanh's gradient exactly 0 at a "
            f"probed state: {since(rows, 'step', rows.tanh_grad_zero > 0)}, at every one: "
            f"{since(rows, 'step', rows.tanh_grad_zero >= 1)}; at the end: |z| >= {rows.z_abs_min.iloc[-1]:.1f} at "
            f"every probed state, mean dQ/da {rows.dq_da_mean.iloc[-1]:+.3f}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a stored run's directory (its config.json is read)")
    budget = parser.add_mutually_exclusive_group(required=True)
    budget.add_argument("--steps", type=int, help="steps to replay (a continuous run)")
    budget.add_argument("--episodes", type=int, help="episodes to replay (a discrete run)")
    parser.add_argument("--out", type=Path, required=True, help="where the replay and probe.csv go")
    args = parser.parse_args()
    unit = "steps" if args.steps is not None else "episodes"
    spec = replay_spec(args.run_dir, args.steps if args.steps is not None else args.episodes, unit)
    env = make_env(spec.plan.spec)
    states = torch.tensor(np.stack([env.reset(seed=s)[0] for s in range(PROBE_STATES)]), dtype=torch.float32)
    rows: list[dict] = []
    run = Run(spec, args.out)
    if unit == "steps":
        run.on_progress = lambda spent, _: rows.append({"step": spent, "updates": run.agent.updates,
                                                        **probe_tanh(run.agent, states)})
    elif not has_softmax_actor(spec, env):
        raise SystemExit(f"{args.run_dir}: {spec.key.algo} has no softmax policy to probe "
                         "(DQN acts by the argmax of Q)")
    else:
        run.on_progress = lambda spent, _: rows.append({"episode": spent,
                                                        **probe_softmax(softmax_actor(run.agent), states)})
    print(run.execute())
    probed = pd.DataFrame(rows)
    probed.to_csv(args.out / "probe.csv", index=False)
    replayed = pd.read_csv(spec.key.directory(args.out) / "episodes.csv")[["episode", "step", "return", "length"]]
    stored = pd.read_csv(args.run_dir / "episodes.csv")[["episode", "step", "return", "length"]].head(len(replayed))
    same = replayed.equals(stored)
    print(f"replayed {len(replayed)} episodes: {'identical to' if same else 'DIFFERENT from'} the stored run's first "
          f"{len(stored)}; probe after every episode in {args.out / 'probe.csv'}")
    print(summary(probed))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
