"""A benchmark suite for 'Context-aware Active Multi-Step Reinforcement Learning'."""

__version__ = "0.1.0"
