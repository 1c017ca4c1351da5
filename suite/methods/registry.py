"""The algorithm registry, read from suite/data/algorithms.toml: a name, the kind of action space it
handles, and where its agent lives.

A new algorithm joins the suite (CLI, experiments, matrix, tuning, report) by its module and a row in
that file; no code names one.
"""

from __future__ import annotations

import importlib
import tomllib
from dataclasses import dataclass
from functools import cache
from importlib import resources

from suite.core.errors import UsageError, unknown
from suite.envs.registry import KINDS

FIELDS = ("kind", "agent", "display", "summary")
SOURCE = "suite/data/algorithms.toml"


@dataclass(frozen=True)
class Algorithm:
    name: str
    kind: str
    agent: str
    """'module:Class' of the agent."""
    display: str
    """The name the paper's figures and table give the method."""
    summary: str

    def agent_class(self):
        """The agent's class; UsageError naming the registry's row where it cannot be imported (a typo in
        the path, a module that fails to import), so that one broken row stops only what uses it."""
        module, _, attr = self.agent.partition(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except Exception as error:  # noqa: BLE001 - whatever the import raised, said in one line
            raise UsageError(f"{SOURCE}: algorithm {self.name!r}: its agent {self.agent!r} cannot be imported "
                             f"({type(error).__name__}: {error})") from None

    def config_class(self):
        return self.agent_class().Config

    @property
    def module(self) -> str:
        return self.agent.partition(":")[0]


def parse(table: dict, source: str) -> dict[str, Algorithm]:
    entries = {}
    for name, row in table.items():
        where = f"{source}: algorithm {name!r}"
        for key in row:
            if key not in FIELDS:
                raise unknown(f"key of {where}", key, FIELDS)
        missing = [key for key in FIELDS if key not in row]
        if missing:
            raise UsageError(f"{where} needs {', '.join(missing)} (the fields: {', '.join(FIELDS)})")
        if row["kind"] not in KINDS:
            raise unknown(f"kind of {where}", row["kind"], KINDS)
        if ":" not in row["agent"]:
            raise UsageError(f"{where}: agent = 'module:Class', got {row['agent']!r}")
        entries[name] = Algorithm(name, **row)
    return entries


@cache
def algorithms() -> dict[str, Algorithm]:
    """Every registered algorithm by name, in the file's order."""
    text = resources.files("suite.data").joinpath("algorithms.toml").read_text()
    return parse(tomllib.loads(text), SOURCE)


def algorithm(name: str) -> Algorithm:
    if name not in algorithms():
        raise unknown("algorithm", name, algorithms())
    return algorithms()[name]


def of_kind(kind: str) -> list[str]:
    return [a.name for a in algorithms().values() if a.kind == kind]


def check_compatible(algo: Algorithm, env_id: str, env_kind: str) -> None:
    if algo.kind != env_kind:
        raise UsageError(f"algorithm {algo.name!r} needs a {algo.kind} action space, but {env_id} is {env_kind}; "
                         f"algorithms for {env_kind} environments: {', '.join(sorted(of_kind(env_kind)))}")
