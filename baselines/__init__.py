"""The paper's baselines: TD3, DDPG (continuous); DQN, REINFORCE, actor-critic (discrete)."""
