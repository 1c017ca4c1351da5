"""The one error type for bad user input: the CLI turns it into a message and exit status 2."""


class UsageError(ValueError):
    """Bad input from the user: names the bad value and the valid choices."""


def unknown(what: str, value: object, choices) -> UsageError:
    listed = ", ".join(sorted(str(c) for c in choices))
    return UsageError(f"unknown {what} {value!r}; valid choices: {listed}")
