import pytest

from baselines.td3 import TD3Config
from suite.core import config as cfg
from suite.core.errors import UsageError


def test_overrides_are_coerced_to_the_field_types():
    config = cfg.with_overrides(TD3Config(), cfg.parse_assignments(
        ["batch_size=256", "actor_hidden=[64,64]", "tau=0.01", "schedule=per-step"]))
    assert config.batch_size == 256
    assert config.actor_hidden == (64, 64)
    assert config.tau == 0.01
    assert config.schedule == "per-step"


def test_unknown_key_names_the_valid_choices():
    with pytest.raises(UsageError, match="unknown config key.*'batchsize'.*batch_size"):
        cfg.with_overrides(TD3Config(), {"batchsize": "3"})


@pytest.mark.parametrize("assignment, message", [
    ("batch_size=abc", "must be an integer"),
    ("batch_size=0", "out of range"),
    ("tau=1.5", "out of range"),
    ("actor_lr=0", "out of range"),
    ("schedule=sometimes", "valid choices: per-episode, per-step"),
    ("actor_hidden=[64,0]", "out of range"),
])
def test_bad_values_are_refused_with_a_reason(assignment, message):
    with pytest.raises(UsageError, match=message):
        cfg.with_overrides(TD3Config(), cfg.parse_assignments([assignment]))


def test_assignment_without_equals_sign_is_refused():
    with pytest.raises(UsageError, match="key=value"):
        cfg.parse_assignments(["batch_size"])


def test_round_trip_through_a_dict_gives_the_same_config():
    config = cfg.with_overrides(TD3Config(), {"critic_hidden": "[8]"})
    assert cfg.with_overrides(TD3Config(), cfg.to_dict(config)) == config
