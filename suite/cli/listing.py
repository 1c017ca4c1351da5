"""`suite list`: the registries (environments, algorithms with every config field, profiles) as tables."""

from __future__ import annotations

import json

from rich.table import Table

from suite.cli.common import console
from suite.core import config as cfg


def add_parser(commands) -> None:
    listing = commands.add_parser("list", help="list environments, algorithms or profiles")
    listing.add_argument("what", choices=("envs", "algos", "profiles"),
                         help="envs: the registry's environments; algos: algorithms with every config field and "
                              "default; profiles: budgets and seeds")


def run(args) -> int:
    if args.what == "envs":
        from suite.envs.registry import environments
        table = Table("id", "paper name", "kind", "random steps", "eval every", "budget (smoke/quick/paper)")
        for spec in environments().values():
            unit = spec.budget_unit
            budgets = "/".join(str(spec.budget.get(p, "-")) for p in ("smoke", "quick", "paper"))
            table.add_row(spec.env_id, spec.display, spec.kind, str(spec.random_steps),
                          f"{spec.eval_every} {unit}", f"{budgets} {unit}")
    elif args.what == "algos":
        from suite.methods.registry import algorithms
        for entry in algorithms().values():       # one table per algorithm: every config field, its default and help
            fields = Table("field", "type", "default", "help", title=f"{entry.name} ({entry.kind}): {entry.summary}",
                           title_justify="left")
            for name, kind, default, text in cfg.describe(entry.config_class()):
                fields.add_row(name, kind, json.dumps(list(default) if isinstance(default, tuple) else default),
                               text)
            console.print(fields)
        return 0
    else:
        from suite.envs.registry import profiles
        table = Table("profile", "seeds", "description")
        for prof in profiles().values():
            table.add_row(prof.name, ",".join(map(str, prof.seeds)), prof.description)
    console.print(table)
    return 0

