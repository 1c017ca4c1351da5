"""Observation wrappers the environment registry can name (envs.toml `wrappers`)."""

import gymnasium as gym
import numpy as np


class OneHotObservation(gym.ObservationWrapper):
    """Turns a Discrete(n) state index into a one-hot float vector, so that networks see no ordering."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        if not isinstance(env.observation_space, gym.spaces.Discrete):
            raise TypeError(f"one_hot needs a Discrete observation space, got {env.observation_space}")
        self.n = int(env.observation_space.n)
        self.observation_space = gym.spaces.Box(0.0, 1.0, shape=(self.n,), dtype=np.float32)

    def observation(self, observation):
        encoded = np.zeros(self.n, dtype=np.float32)
        encoded[int(observation)] = 1.0
        return encoded


WRAPPERS = {"one_hot": OneHotObservation}
