"""Search spaces for `suite tune`: parsed from `name=distribution(...)` strings and checked against the
algorithm's configuration before a single trial runs.

A parameter's name is a config field (anything `--set` accepts), except `K`: one interval length,
tried as the single-interval schedule `intervals=[K]`.
"""

from __future__ import annotations

import ast
import dataclasses
import re
from dataclasses import dataclass

from suite.core import config as cfg
from suite.core.errors import UsageError, shown

DISTRIBUTIONS = ("uniform", "loguniform", "int", "logint", "choice")
SAMPLERS = ("tpe", "random", "grid")
PRUNERS = ("median", "halving", "none")
OBJECTIVE_NAMES = {"auc": "AUC of the evaluation return (its mean over training)",
                   "max-average-return": "Max Average Return (the best evaluation of the seed-mean curve)"}
"""What each objective measures, in the words the tune report's axes use."""
OBJECTIVES = tuple(OBJECTIVE_NAMES)
DEFAULT_SPACE = {"K": "int(1,16)", "beta": "loguniform(1e-2,1e2)"}
"""The paper's two knobs: the interval length K and the weight β of the policy term, β on the normalised
score (method.md §5): 0.01 is nearly the TD error alone, 100 nearly the policy term alone."""
SCHEDULE_FIELDS = {"K": "intervals"}
"""Dimensions searched under the paper's name for a config field of another shape: K is the single-interval
schedule intervals=[K]. The field's name (intervals) is accepted for the dimension's."""


def field_of(name: str) -> str:
    """The config field a dimension sets."""
    return SCHEDULE_FIELDS.get(name, name)


def dimension_of(name: str) -> str:
    """The dimension a name given by the user means (intervals → K)."""
    return next((dim for dim, field in SCHEDULE_FIELDS.items() if field == name), name)

_PATTERN = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*([a-z]+)\s*\((.*)\)\s*$")


@dataclass(frozen=True)
class Dimension:
    name: str
    distribution: str
    arguments: tuple

    def suggest(self, trial):
        """Ask an Optuna trial for this dimension's value."""
        low, high = (self.arguments + (None, None))[:2]
        if self.distribution == "uniform":
            return trial.suggest_float(self.name, low, high)
        if self.distribution == "loguniform":
            return trial.suggest_float(self.name, low, high, log=True)
        if self.distribution in ("int", "logint"):
            return trial.suggest_int(self.name, low, high, log=self.distribution == "logint")
        return trial.suggest_categorical(self.name, list(self.arguments))

    def grid(self) -> list:
        """Every value, for the grid sampler; a continuous dimension has none."""
        if self.distribution == "choice":
            return list(self.arguments)
        if self.distribution == "int":
            return list(range(self.arguments[0], self.arguments[1] + 1))
        raise UsageError(f"the grid sampler needs a finite space, but {self.name} is {self.distribution}(...): "
                         "give it as choice(a,b,...) or int(low,high)")

    def extremes(self) -> list:
        return list(self.arguments) if self.distribution == "choice" else [self.arguments[0], self.arguments[1]]


def parse_dimension(text: str) -> Dimension:
    match = _PATTERN.match(text)
    if not match:
        raise UsageError(f"bad search space {shown(text)}: write NAME=DISTRIBUTION(ARGS), e.g. 'beta=loguniform(1e-3,10)'"
                         f"; distributions: {', '.join(DISTRIBUTIONS)}")
    name, distribution, body = match.groups()
    name = dimension_of(name)
    if distribution not in DISTRIBUTIONS:
        raise UsageError(f"unknown distribution {shown(distribution)} in {shown(text)}; valid choices: {', '.join(DISTRIBUTIONS)}")
    try:
        arguments = ast.literal_eval(f"({body},)") if body.strip() else ()
    except (ValueError, SyntaxError):
        raise UsageError(f"bad arguments in {shown(text)}: {shown(body)} is not a comma-separated list of numbers or strings") \
            from None
    if distribution == "choice":
        if not arguments:
            raise UsageError(f"choice(...) in {shown(text)} needs at least one value")
        return Dimension(name, distribution, tuple(arguments))
    if len(arguments) != 2 or not all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in arguments):
        raise UsageError(f"{distribution}(...) in {shown(text)} needs two numbers, low and high")
    low, high = arguments
    if not low < high:
        raise UsageError(f"{distribution}(...) in {shown(text)}: low must be below high")
    if distribution.startswith("log") and low <= 0:
        raise UsageError(f"{distribution}(...) in {shown(text)}: a log scale needs low > 0")
    if distribution in ("int", "logint"):
        if not all(isinstance(a, int) for a in arguments):
            raise UsageError(f"{distribution}(...) in {shown(text)} needs integer bounds")
    else:
        low, high = float(low), float(high)
    return Dimension(name, distribution, (low, high))


def to_overrides(params: dict) -> dict:
    """A trial's parameters as config overrides (K → intervals=[K])."""
    return {field_of(name): ([value] if name in SCHEDULE_FIELDS else value) for name, value in params.items()}


def build_space(config_class, params: list[str] | None, spaces: list[str]) -> list[Dimension]:
    """The default dimensions named by `params` (when None: those the config has), then `--space`
    additions, each validated against `config_class` at its extremes."""
    fields = {f.name for f in dataclasses.fields(config_class)}
    dimensions: dict[str, Dimension] = {}
    chosen = ([name for name in DEFAULT_SPACE if field_of(name) in fields] if params is None
              else [dimension_of(p) for p in params])
    for name in chosen:
        if name not in DEFAULT_SPACE:
            raise UsageError(f"--params: {shown(name)} has no default range; valid choices: intervals (or K), beta; "
                             "give any other field with --space NAME=DISTRIBUTION(...)")
        dimensions[name] = parse_dimension(f"{name}={DEFAULT_SPACE[name]}")
    for text in spaces:
        dimension = parse_dimension(text)
        dimensions[dimension.name] = dimension
    if not dimensions:
        raise UsageError(f"the search space is empty: {config_class.__name__} has neither intervals nor beta, so the "
                         "default space (K, beta) does not apply; give --space NAME=DISTRIBUTION(...) with its fields")
    for dimension in dimensions.values():
        field = field_of(dimension.name)
        if field not in fields:
            raise UsageError(f"{config_class.__name__} has no field {shown(field)}; valid fields: {', '.join(sorted(fields))}")
        for value in dimension.extremes():
            cfg.with_overrides(config_class(), to_overrides({dimension.name: value}))
    return list(dimensions.values())
