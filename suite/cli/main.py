"""The `suite` command line (argparse, as rl-baselines3-zoo users know it: `--set a=1 b=2` takes
several assignments after one flag, which argparse's nargs supports and click's options do not).
One module per subcommand, each with `add_parser(commands)` and `run(args) -> exit status`.

Exit status: 0 success, 1 a run failed, 2 bad input (nothing written), 75 stopped by `--time-limit`
(suite/run/deadline.py: neither success nor failure; the same command resumes).
"""

from __future__ import annotations

import argparse
import sys

from rich.markup import escape

from suite.cli import eval as eval_command
from suite.cli import listing, pack, power, report, run, status, tune, unpack, view
from suite.cli.common import check_results_dir, errors
from suite.core.errors import UsageError
from suite.run.store import disk_full

DESCRIPTION = """\
A benchmark suite for "Context-aware Active Multi-Step Reinforcement Learning": it trains the paper's
method (amtd, active-ac) beside TD3, DDPG, actor-critic, REINFORCE and DQN on the paper's eleven
environments and any gymnasium id, stores every run with its configuration and provenance, resumes any
run exactly after a crash, runs experiments (experiments/*.toml) on local processes or Ray, tunes with
Optuna, and turns the stored runs into the paper's table and figures. Exit status: 0 success, 1 a run
failed, 2 bad input (nothing written), 75 stopped by --time-limit (resumable). `suite COMMAND --help` describes each command."""

COMMANDS = {"run": run, "list": listing, "report": report, "tune": tune, "eval": eval_command, "view": view,
            "status": status, "power": power, "pack": pack, "unpack": unpack}
"""Subcommand → its module, in the order --help lists them."""


class _Help(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults shown after every option's help; descriptions keep their line breaks."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        """A help that states its default already, or an option without one (None, off, empty), is left as written:
        argparse would add "(default: None)", or a second default after the first."""
        if action.default is None or action.default is False or action.default == [] \
                or "default" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="suite", description=DESCRIPTION, formatter_class=_Help)
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    original = commands.add_parser
    commands.add_parser = lambda *a, **k: original(*a, formatter_class=_Help, **k)   # defaults in every --help
    for module in COMMANDS.values():
        module.add_parser(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        results = getattr(args, "results", None)
        paths = results if isinstance(results, list) else [] if results is None else [results]
        for path in paths:
            check_results_dir(path, writable=args.command in ("run", "tune", "unpack") and not getattr(args, "dry_run", False))
        return COMMANDS[args.command].run(args)
    except UsageError as error:
        errors.print(f"[bold red]error:[/] {escape(str(error))}", highlight=False, soft_wrap=True)
        return 2
    except KeyboardInterrupt:
        errors.print(f"stopped: suite {args.command} was interrupted; what it had written before is as it was (a "
                     "report in the making is removed, a run resumes from its checkpoint)", highlight=False)
        return 130
    except OSError as error:
        full = disk_full(error, getattr(args, "out", None) or getattr(args, "results", None))
        if full is None:
            raise
        errors.print(f"[bold red]error:[/] {escape(full)}: free space and run the same command again (what was "
                     "written before is intact)", highlight=False, soft_wrap=True)
        return 1


if __name__ == "__main__":
    sys.exit(main())
