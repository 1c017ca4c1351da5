"""How the report writes counts and spreads in its text and figures' labels, in one place."""

from __future__ import annotations


def plus_minus(mean: float, std: float) -> str:
    """'mean ± std', or the mean alone where one seed has no spread (never '± nan')."""
    return f"{mean:.1f}" + ("" if std != std else f" ± {std:.1f}")


def plural(count: int, word: str) -> str:
    return f"{count} {word}" + ("" if count == 1 else "s")
