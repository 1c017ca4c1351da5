"""Environments and profiles, read from the tables in suite/data (data, not branches)."""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from functools import cache
from importlib import resources

import gymnasium as gym

from suite.core.errors import UsageError, shown, unknown
from suite.core.names import check_path_component
from suite.envs.simulator_warnings import route_mujoco_warnings
from suite.envs.wrappers import WRAPPERS

KINDS = ("discrete", "continuous")


@dataclass(frozen=True)
class Profile:
    name: str
    description: str
    seeds: tuple[int, ...]
    default_steps: int
    default_episodes: int
    eval_every_steps: int | None = None
    eval_every_episodes: int | None = None
    eval_episodes: int | None = None
    random_steps: int | None = None
    rates_stand_in: bool = True
    """Whether this profile's measured run rates may size another profile's runs in a dry-run (not smoke's:
    its runs are mostly random steps and untrained, short episodes, many times faster than training)."""
    budgets: dict = field(default_factory=dict, hash=False, compare=False)
    """Per-environment budgets of this profile, ahead of the registry's (an experiment's own profile)."""
    extends: str | None = None
    """The registry profile whose per-environment budgets this one inherits (an experiment's own profile)."""
    max_episode_steps: int | None = None
    """A cap on every environment's time limit under this profile (smoke: so that an Ant episode ends, and
    the per-episode update schedule updates, within its 1,000-step budget)."""
    measures: bool = True
    """Whether its runs measure how well a method does (smoke's say only that everything runs and updates): a
    report of a profile that does not marks no best cell and has no power section."""
    set: dict = field(default_factory=dict, hash=False, compare=False)
    """Config defaults under this profile, by field, for every algorithm whose config has the field (smoke:
    DQN's learning start and training beat fit its budget); a method's and the user's overrides come after."""


@dataclass(frozen=True)
class EnvSpec:
    env_id: str
    kind: str
    display: str
    random_steps: int
    eval_every: int
    eval_episodes: int
    budget: dict = field(default_factory=dict)
    max_episode_steps: int | None = None
    wrappers: tuple[str, ...] = ()
    max_return: float | None = None
    zero_return: float | None = None
    """The 0 point of normalised scores where it is not a random policy's return (envs.toml explains)."""
    kwargs: tuple = ()
    """Keyword arguments for gymnasium.make, as (name, value) pairs (`--env-kwargs`)."""

    @property
    def budget_unit(self) -> str:
        return "episodes" if self.kind == "discrete" else "steps"


@dataclass(frozen=True)
class EnvPlan:
    """An environment as one run of one profile sees it: budget and evaluation resolved."""

    spec: EnvSpec
    budget: int
    eval_every: int
    eval_episodes: int
    random_steps: int

    @property
    def unit(self) -> str:
        return self.spec.budget_unit


def max_transitions(plan: EnvPlan) -> int | None:
    """The most environment steps a run of `plan` can take: its budget in steps, or its episodes times the
    episode time limit (the profile's or gymnasium's registered one; None where there is none)."""
    if plan.unit == "steps":
        return plan.budget
    limit = plan.spec.max_episode_steps
    if limit is None and plan.spec.env_id in gym.registry:
        limit = gym.registry[plan.spec.env_id].max_episode_steps
    return plan.budget * limit if limit else None


def _read(name: str) -> dict:
    return tomllib.loads(resources.files("suite.data").joinpath(name).read_text())


DEFAULT_PROFILE = "quick"
"""The profile of a single `suite run`, a tuning study and an experiment file that names none: the one place
it is chosen."""


@cache
def profiles() -> dict[str, Profile]:
    return {
        name: Profile(name=name, seeds=tuple(row.pop("seeds")), **row)
        for name, row in _read("profiles.toml").items()
    }


@cache
def environments() -> dict[str, EnvSpec]:
    specs = {}
    for env_id, row in _read("envs.toml").items():
        row = dict(row)
        row["wrappers"] = tuple(row.get("wrappers", ()))
        specs[env_id] = EnvSpec(env_id=env_id, **row)
        if specs[env_id].kind not in KINDS:
            raise ValueError(f"envs.toml: {env_id} has kind {specs[env_id].kind!r}, expected one of {KINDS}")
    return specs


def profile(name: str) -> Profile:
    if name not in profiles():
        raise unknown("profile", name, profiles())
    return profiles()[name]


def env_spec(env_id: str) -> EnvSpec:
    """The registry's row, or one derived from gymnasium for any other registered id."""
    if env_id in environments():
        return environments()[env_id]
    if env_id not in gym.registry:
        raise unregistered(env_id)
    check_path_component(env_id, "environment id (it names the run directory)")
    env = gym.make(env_id)
    try:
        space = env.action_space
    finally:
        env.close()
    if isinstance(space, gym.spaces.Discrete):
        kind = "discrete"
    elif isinstance(space, gym.spaces.Box):
        kind = "continuous"
    else:
        raise UsageError(f"environment {env_id!r} has action space {space}; the suite supports Discrete and Box")
    return EnvSpec(
        env_id=env_id,
        kind=kind,
        display=env_id,
        random_steps=1000 if kind == "continuous" else 0,
        eval_every=5000 if kind == "continuous" else 10,
        eval_episodes=10,
    )


def unregistered(env_id: str) -> UsageError:
    """Any id in gymnasium's registry runs; for another, the close ids there and in the suite's registry."""
    import difflib
    ids = sorted(set(gym.registry) | set(environments()))
    close = difflib.get_close_matches(str(env_id), ids, n=5, cutoff=0.6) if len(str(env_id)) < 200 else []
    return UsageError(f"unknown environment {shown(env_id)}: not in gymnasium's registry. Any registered gymnasium id "
                      f"runs (`python -c 'import gymnasium; gymnasium.pprint_registry()'` lists them); the paper's "
                      f"{len(environments())} are in `suite list envs`"
                      + (f". Did you mean: {', '.join(close)}?" if close else ""))


def env_kwargs(text: dict[str, str]) -> dict:
    """--env-kwargs values read as Python literals (true/false as booleans), else kept as strings."""
    import ast
    values = {}
    for key, value in text.items():
        lowered = value.lower() if isinstance(value, str) else value
        if lowered in ("true", "false"):
            values[key] = lowered == "true"
            continue
        try:
            values[key] = ast.literal_eval(value) if isinstance(value, str) else value
        except (ValueError, SyntaxError):
            values[key] = value
    return values


def with_env_kwargs(spec: EnvSpec, kwargs: dict) -> EnvSpec:
    """`spec` made with `kwargs`, checked by gymnasium itself: a keyword it rejects is a UsageError."""
    if not kwargs:
        return spec
    import dataclasses
    updated = dataclasses.replace(spec, kwargs=tuple(sorted(kwargs.items())))
    try:
        make_env(updated).close()
    except TypeError as error:
        raise UsageError(f"{spec.env_id} rejects --env-kwargs {kwargs}: {error}") from None
    return updated


def plan_env(env_id: str, prof: Profile | str, budget: int | None = None, random_steps: int | None = None) -> EnvPlan:
    """Resolve budget, evaluation schedule and random-start steps for one env under one profile.

    The random warm-up is the algorithm's where its config declares one (`random_steps`, after the
    profile's `set`, a variant's and `--set` overrides, in that order), else the environment's (envs.toml);
    a profile's `random_steps` caps either (it keeps short profiles short)."""
    spec = env_spec(env_id)
    prof = profile(prof) if isinstance(prof, str) else prof
    discrete = spec.kind == "discrete"
    if budget is None:
        default = prof.default_episodes if discrete else prof.default_steps
        budget = prof.budgets.get(env_id, spec.budget.get(prof.name, spec.budget.get(prof.extends, default)))
    if budget <= 0:
        raise UsageError(f"the budget must be a positive number of {spec.budget_unit}, got {budget}")
    eval_every = (prof.eval_every_episodes if discrete else prof.eval_every_steps) or spec.eval_every
    eval_episodes = prof.eval_episodes or spec.eval_episodes
    declared = spec.random_steps if random_steps is None else random_steps
    random_steps = declared if prof.random_steps is None else min(declared, prof.random_steps)
    if prof.max_episode_steps is not None:
        limit = spec.max_episode_steps if spec.max_episode_steps is not None else (
            gym.spec(env_id).max_episode_steps if env_id in gym.registry else None)
        if limit is None or limit > prof.max_episode_steps:
            spec = dataclasses.replace(spec, max_episode_steps=prof.max_episode_steps)
    return EnvPlan(spec, budget, eval_every, eval_episodes, random_steps)


def make_env(spec: EnvSpec, render_mode: str | None = None) -> gym.Env:
    route_mujoco_warnings()
    kwargs = {**dict(spec.kwargs), **({"render_mode": render_mode} if render_mode else {})}
    if spec.max_episode_steps is not None:
        kwargs["max_episode_steps"] = spec.max_episode_steps
    env = gym.make(spec.env_id, **kwargs)
    for name in spec.wrappers:
        if name not in WRAPPERS:
            raise unknown("wrapper", name, WRAPPERS)
        env = WRAPPERS[name](env)
    return env
