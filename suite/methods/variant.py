"""A method: a registered algorithm, or a named variant of one (a name, a display name, the algorithm and
its config overrides). Its name is the run directory's, so a variant is stored beside its algorithm."""

from __future__ import annotations

from dataclasses import dataclass, field

from suite.core.errors import UsageError, shown
from suite.core.names import check_one_line, check_path_component
from suite.methods.registry import algorithm, algorithms


@dataclass(frozen=True)
class Method:
    name: str
    """The run directory's name: the method's identity in the store."""
    algo: str
    display: str
    overrides: dict = field(default_factory=dict, hash=False)

    @property
    def kind(self) -> str:
        return algorithm(self.algo).kind

    def as_record(self) -> dict:
        return {"name": self.name, "algo": self.algo, "display": self.display, "overrides": dict(self.overrides)}


def registered_method(name: str) -> Method:
    """A registered algorithm as a method of its own name, without overrides."""
    entry = algorithm(name)
    return Method(entry.name, entry.name, entry.display)


def variant(name: str | None, algo: str, overrides: dict, display: str | None = None) -> Method:
    """The method a single `suite run` names: the algorithm itself, or `--name NAME` for a variant."""
    if name is None:
        return registered_method(algo)
    check_method_name(name)
    if name in algorithms() and (name != algo or overrides):
        raise UsageError(f"--name {shown(name)} is a registered algorithm's name; choose another name for a variant")
    return Method(name, algo, check_display_name(display or name), dict(overrides))


def check_method_name(name: str, what: str = "method name") -> None:
    check_path_component(name, what)
    if " " in name or name.startswith("seed-"):
        raise UsageError(f"{what} {shown(name)} must be one path component without spaces, not starting with "
                         "'seed-' (e.g. amtd-random)")


def check_display_name(display: str, what: str = "display name") -> str:
    """A display name is one line: it goes into report tables and figure legends."""
    return check_one_line(display, what)
