"""Replay the start of a stored continuous run and record, after every episode, what its actor does at fixed
states: the pre-tanh output z, the action, Q(s, μ(s)) and ∂Q/∂a. It answers "did the actor's tanh saturate,
and when": in float32, tanh(z) is exactly ±1 for |z| above about 9.1 and its gradient exactly 0, so an actor
pushed there can never move again.

The run is rebuilt from its config.json (same algorithm, configuration, seed and protocol; only the budget
is the one given here), so its first steps compute what the stored run computed: the script checks that the
replayed episodes.csv matches the stored one row for row and says so. Nothing is written to the stored run.

    python scripts/probe_actor.py results/claims/InvertedPendulum-v5/ddpg/seed-0 --steps 5000 --out /tmp/probe
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from suite.envs.registry import make_env
from suite.run.loop import Run
from suite.run.policy import stored_run
from suite.run.runner import build_spec

PROBE_STATES = 64
"""Start states (reset seeds 0 … 63) at which the actor is probed."""


def replay_spec(run_dir: Path, steps: int):
    """The stored run's specification with its budget replaced by `steps` (writes nothing)."""
    stored, env = stored_run(run_dir)                     # the environment as the run had it (wrappers, limits)
    if stored["unit"] != "steps":
        raise SystemExit(f"{run_dir} is a discrete run; the probe reads a deterministic actor's tanh")
    spec = build_spec(stored["algo"], stored["env"], stored["seed"], "paper", steps=steps,
                      overrides=stored["algo_config"], checkpoint_every_s=1e9)
    plan = dataclasses.replace(spec.plan, spec=env, eval_every=stored["eval_every"],
                               eval_episodes=stored["eval_episodes"], random_steps=stored["random_steps"])
    return dataclasses.replace(spec, plan=plan)


def probe(agent, states: torch.Tensor) -> dict[str, float]:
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a stored run's directory (its config.json is read)")
    parser.add_argument("--steps", type=int, default=5000, help="steps to replay (default 5000)")
    parser.add_argument("--out", type=Path, required=True, help="where the replay and probe.csv go")
    args = parser.parse_args()
    spec = replay_spec(args.run_dir, args.steps)
    env = make_env(spec.plan.spec)
    states = torch.tensor(np.stack([env.reset(seed=s)[0] for s in range(PROBE_STATES)]), dtype=torch.float32)
    rows: list[dict] = []
    run = Run(spec, args.out)
    run.on_progress = lambda spent, budget: rows.append({"step": spent, "updates": run.agent.updates,
                                                         **probe(run.agent, states)})
    print(run.execute())
    pd.DataFrame(rows).to_csv(args.out / "probe.csv", index=False)
    replayed = pd.read_csv(spec.key.directory(args.out) / "episodes.csv")[["episode", "step", "return", "length"]]
    stored = pd.read_csv(args.run_dir / "episodes.csv")[["episode", "step", "return", "length"]].head(len(replayed))
    same = replayed.equals(stored)
    print(f"replayed {len(replayed)} episodes: {'identical to' if same else 'DIFFERENT from'} the stored run's first "
          f"{len(stored)}; probe after every episode in {args.out / 'probe.csv'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
