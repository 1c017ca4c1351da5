"""Every agent, restored from its own state_dict in one process, continues exactly as the original: the
same actions, the same learning, the same parameters (the harness restores the global RNGs; the agent must
carry everything else). Each registered algorithm is checked on a real task, so a field left out of a
state_dict, or loaded into the wrong place, fails here, where mutation testing can see it."""

import io
import shutil

import numpy as np
import pytest
import torch

from suite.core import config as cfg
from suite.core.agent import EnvInfo, Transition
from suite.envs.registry import env_spec, make_env
from suite.methods.registry import algorithms
from suite.run.checkpoint import check_plain

SMALL = {"actor_hidden": [8], "critic_hidden": [8], "hidden": [8], "batch_size": 4, "learning_starts": 10,
         "target_update_every": 7, "epsilon_decay_steps": 60, "intervals": [3], "train_every": 20,
         "gradient_steps": 2}
ENV = {"continuous": "InvertedPendulum-v5", "discrete": "CartPole-v1"}


def build(algo: str, workdir, seed: int):
    entry = algorithm_entry(algo)
    fields = {name for name in entry.config_class().__dataclass_fields__}
    config = cfg.with_overrides(entry.config_class()(), {k: v for k, v in SMALL.items() if k in fields})
    env = make_env(env_spec(ENV[entry.kind]))
    info = EnvInfo(observation_space=env.observation_space, action_space=env.action_space, random_steps=5, seed=0,
                   device="cpu", workdir=workdir, max_transitions=400)
    torch.manual_seed(seed)
    return entry.agent_class()(config, info), env


def algorithm_entry(algo: str):
    return algorithms()[algo]


def interact(agent, env, steps: int, seed: int, record: list | None = None, replay: list | None = None):
    """At least `steps` environment steps with learning, up to the end of an episode (where the harness
    checkpoints); records (obs, action) per step, or checks them against a record."""
    obs, _ = env.reset(seed=seed)
    t, ended = 0, False
    while t < steps or not ended:
        action = agent.act(obs, explore=True)
        if replay is not None:
            np.testing.assert_array_equal(np.asarray(action), np.asarray(replay[t][1]), err_msg=f"step {t}")
        if record is not None:
            record.append((obs, action))
        next_obs, reward, terminated, truncated, _ = env.step(action)
        agent.observe(Transition(obs, action, float(reward), next_obs, terminated, truncated))
        obs, t, ended = next_obs, t + 1, terminated or truncated
        if ended:
            agent.end_episode()
            obs, _ = env.reset()


def parameters(agent) -> list[torch.Tensor]:
    return [p.detach().clone() for module in agent.policy_modules().values() for p in module.parameters()]


@pytest.mark.parametrize("algo", sorted(algorithms()))
def test_an_agent_restored_from_its_state_continues_exactly_as_the_original(algo, tmp_path):
    original, env = build(algo, tmp_path / "original", seed=0)
    np.random.seed(0)
    interact(original, env, 120, seed=0)
    state = original.state_dict()
    check_plain(state)                                             # what a checkpoint may hold
    saved = io.BytesIO()
    torch.save(state, saved)                                       # as a checkpoint does: no tensor shared
    saved.seek(0)
    state = torch.load(saved, weights_only=True)
    if (tmp_path / "original").exists():                          # a replay buffer's files, as the checkpoint left them
        shutil.copytree(tmp_path / "original", tmp_path / "restored")
    restored, restored_env = build(algo, tmp_path / "restored", seed=123)
    restored.load_state_dict(state)
    record: list = []
    torch.manual_seed(5)
    np.random.seed(5)
    interact(original, env, 80, seed=1, record=record)
    torch.manual_seed(5)
    np.random.seed(5)
    interact(restored, restored_env, 80, seed=1, replay=record)
    for a, b in zip(parameters(original), parameters(restored)):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert any(not torch.equal(a, b) for a, b in zip(parameters(original), parameters(build(algo, tmp_path / "x", 0)[0])))
