"""`suite list`: the registries (environments, algorithms with every config field, profiles) as tables."""

from __future__ import annotations

import json

from rich.markup import escape
from rich.table import Table

from suite.cli.common import console
from suite.core import config as cfg
from suite.core.errors import UsageError


def add_parser(commands) -> None:
    listing = commands.add_parser("list", help="list environments, algorithms or profiles")
    listing.add_argument("what", choices=("envs", "algos", "profiles"),
                         help="envs: the registry's environments; algos: algorithms with every config field and "
                              "default; profiles: budgets and seeds")
    listing.add_argument("name", nargs="?", default=None,
                         help="with algos: one algorithm's config fields, defaults and help")
    listing.add_argument("--full", action="store_true", help="with algos: every algorithm's config fields")
    listing.add_argument("--profile", default=None,
                         help="with envs: the budget, evaluation schedule and random steps this profile really uses "
                              "(default: every profile's budget)")


def _algorithms(args) -> int:
    """A line per algorithm; with a NAME or --full, each one's config fields, defaults and help. A registry
    row whose agent cannot be imported is named on stderr (exit 2) after the others are listed."""
    from suite.cli.common import errors
    from suite.methods.registry import algorithm, algorithms
    from suite.run.runner import PRECEDENCE
    chosen = [algorithm(args.name)] if args.name else list(algorithms().values())
    broken = []
    if not (args.full or args.name):
        table = Table("algorithm", "kind", "paper name", "summary",
                      title="`suite list algos NAME` (or --full) shows the config fields", title_justify="left")
        for entry in chosen:
            table.add_row(entry.name, entry.kind, entry.display, entry.summary)
        console.print(table)
        for entry in chosen:
            try:
                entry.agent_class()
            except UsageError as error:
                broken.append(str(error))
    else:
        for entry in chosen:
            try:
                described = cfg.describe(entry.config_class())
            except UsageError as error:
                broken.append(str(error))
                continue
            fields = Table("field", "type", "default", "help", title=f"{entry.name} ({entry.kind}): {entry.summary}",
                           title_justify="left", caption=PRECEDENCE, caption_justify="left")
            for name, kind, default, text in described:
                fields.add_row(name, kind, json.dumps(list(default) if isinstance(default, tuple) else default), text)
            console.print(fields)
    for line in broken:
        errors.print(f"[bold red]error:[/] {escape(line)}", highlight=False, soft_wrap=True)
    return 2 if broken else 0


def run(args) -> int:
    if (args.name is not None or args.full) and args.what != "algos":
        raise UsageError(f"a NAME and --full go with `suite list algos`, not `suite list {args.what}`")
    if args.profile is not None and args.what != "envs":
        raise UsageError(f"--profile goes with `suite list envs`, not `suite list {args.what}`")
    if args.what == "envs":
        from suite.envs.registry import environments, plan_env, profile, profiles
        if args.profile is None:
            names = list(profiles())
            table = Table("id", "paper name", "kind", *(f"budget ({name})" for name in names),
                          title="budgets per profile; `--profile P` shows a profile's evaluation schedule and "
                                "random steps", title_justify="left")
            for spec in environments().values():
                table.add_row(spec.env_id, spec.display, spec.kind,
                              *(f"{plan_env(spec.env_id, name).budget:,} {spec.budget_unit}" for name in names))
        else:
            chosen = profile(args.profile)
            table = Table("id", "paper name", "kind", "budget", "eval every", "eval episodes", "random steps",
                          title=f"profile {chosen.name}: {chosen.description}", title_justify="left")
            for spec in environments().values():
                plan = plan_env(spec.env_id, chosen)
                table.add_row(spec.env_id, spec.display, spec.kind, f"{plan.budget:,} {spec.budget_unit}",
                              f"{plan.eval_every:,} {spec.budget_unit}", str(plan.eval_episodes),
                              f"{plan.random_steps:,}")
    elif args.what == "algos":
        return _algorithms(args)
    else:
        from suite.envs.registry import profiles
        table = Table("profile", "seeds", "description")
        for prof in profiles().values():
            table.add_row(prof.name, ",".join(map(str, prof.seeds)), prof.description)
    console.print(table)
    return 0

