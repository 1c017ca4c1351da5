"""The one error type for bad user input: the CLI turns it into a message and exit status 2."""

SHOWN_CHARACTERS = 80
"""The most characters of a bad value an error echoes: a 100 kB value is cut, not printed whole."""


class UsageError(ValueError):
    """Bad input from the user: names the bad value and the valid choices."""


def shown(value: object, limit: int = SHOWN_CHARACTERS) -> str:
    """`value` as an error shows it: its repr, cut to `limit` characters with the length said."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}… ({len(text):,} characters)"


def described(value: object) -> str:
    """A bad value's kind and the value, cut: 'a list ([1, 2])', 'a table ({...})' (a dict is a TOML or
    JSON table)."""
    kind = "table" if isinstance(value, dict) else type(value).__name__
    return f"{'an' if kind[0] in 'aeiou' else 'a'} {kind} ({shown(value)})"


def unknown(what: str, value: object, choices) -> UsageError:
    listed = ", ".join(sorted(str(c) for c in choices))
    if len(listed) > 20 * SHOWN_CHARACTERS:
        listed = f"{listed[:20 * SHOWN_CHARACTERS]}… ({len(choices):,} in all)"
    return UsageError(f"unknown {what} {shown(value)}; valid choices: {listed}")
