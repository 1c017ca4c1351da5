"""The `suite` command line: one module per subcommand, `main` the parser and dispatch."""

from suite.cli.main import main

__all__ = ["main"]
