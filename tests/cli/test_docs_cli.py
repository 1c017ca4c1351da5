"""docs/cli.md promises every option: a test keeps it and the parsers equal (as docs/experiments.md and the
experiment parser), so that an option added without its line, or a line for an option since removed, fails."""

import argparse
import re

from conftest import ROOT
from suite.cli.main import build_parser


def options() -> dict[str, set[str]]:
    """Subcommand → its long options."""
    commands = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return {name: {o for action in parser._actions for o in action.option_strings if o.startswith("--")} - {"--help"}
            for name, parser in commands.choices.items()}


def test_every_subcommand_and_option_is_in_docs_cli():
    text = (ROOT / "docs" / "cli.md").read_text()
    missing = [f"suite {name}" for name in options() if f"suite {name}" not in text]
    missing += [f"suite {name} {option}" for name, opts in options().items() for option in sorted(opts)
                if not re.search(re.escape(option) + r"(?![\w-])", text)]
    assert not missing, f"docs/cli.md does not name: {', '.join(missing)}"


def test_the_synopsis_names_no_option_the_parsers_do_not_have():
    """The synopsis at the top of docs/cli.md (its first code block) is the suite's own commands: an option there
    that no parser has is a promise the command line does not keep."""
    text = (ROOT / "docs" / "cli.md").read_text()
    synopsis = re.search(r"```\n(.*?)```", text, re.S).group(1)
    known = {o for opts in options().values() for o in opts}
    named = set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", synopsis))
    assert named - known == set(), f"docs/cli.md's synopsis names options no parser has: {sorted(named - known)}"
