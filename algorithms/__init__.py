"""The paper's method: active multi-step TD (continuous) and active TD(0) actor-critic (discrete)."""
