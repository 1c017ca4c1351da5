"""What every subcommand shares: the consoles, argument types, and the check of --results."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from rich.console import Console

from suite.core.errors import UsageError

# Wide enough for the tables and the progress line when writing to a log file instead of a terminal.
console = Console(width=None if sys.stdout.isatty() else 160)
errors = Console(stderr=True, width=None if sys.stderr.isatty() else 160)


MAX_SEEDS = 1_000
"""The most seeds one --seeds may name: far more than any study runs, few enough to plan in a moment."""


def seeds_arg(text: str) -> list[int]:
    """'0', '0,2,5' or '0-4' → a list of seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        try:
            if "-" in part:
                first, last = (int(p) for p in part.split("-", 1))
                if last < first:
                    raise ValueError
                if last - first + 1 + len(seeds) > MAX_SEEDS:
                    raise argparse.ArgumentTypeError(f"invalid seeds {text!r}: more than {MAX_SEEDS:,} seeds "
                                                     "(the most one --seeds may name)")
                seeds.extend(range(first, last + 1))
            else:
                seeds.append(int(part))
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid seeds {text!r}: use 0, 0,1,2 or 0-4") from None
    if len(seeds) > MAX_SEEDS:
        raise argparse.ArgumentTypeError(f"invalid seeds {text!r}: more than {MAX_SEEDS:,} seeds "
                                         "(the most one --seeds may name)")
    if any(s < 0 for s in seeds):
        raise argparse.ArgumentTypeError(f"invalid seeds {text!r}: seeds are >= 0")
    return seeds


def duration_arg(text: str) -> float:
    """'2h30m', '90m', '45s' or seconds → seconds (an argparse type: bad input is one line, exit 2)."""
    from suite.run.deadline import parse_duration
    try:
        return parse_duration(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def names_arg(text: str) -> list[str]:
    return [name.strip() for name in text.split(",") if name.strip()]


def check_results_dir(path: Path, writable: bool) -> None:
    """--results must be a directory (or creatable as one) and, to run, writable: checked before anything runs."""
    if path.exists() and not path.is_dir():
        raise UsageError(f"--results {path} is a file, not a directory; give a directory (default ./results)")
    if not writable:
        return
    existing = path.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f"--results {path} cannot be created: {existing} is a file")
    if not os.access(existing, os.W_OK):
        raise UsageError(f"--results {path} is not writable ({existing} is read-only for this user); give a "
                         "directory you can write to")

