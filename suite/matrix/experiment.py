"""Experiments as data (`experiments/*.toml`): which methods run where, with which seeds and budgets,
and what the report draws from them.

A method is a registered algorithm or a named variant of one (a name, a display name, the algorithm and
its config overrides). An experiment names its profile (or defines its own, extending a registry profile
with per-environment budgets), its methods, its matrix (blocks of environments × methods) and its report
(the figures, each a row of panels, and the pairs compared in the aggregate statistics).
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from suite.core.errors import UsageError, unknown
from suite.envs.registry import Profile, env_spec, profile
from suite.methods.registry import algorithm, algorithms, of_kind
from suite.core.names import check_path_component
from suite.methods.variant import Method, check_display_name, check_method_name, registered_method

EXPERIMENTS_DIR = Path(__file__).resolve().parents[2] / "experiments"
"""The experiments shipped with the suite (the repository's experiments/ folder)."""
DEFAULT_EXPERIMENT = "paper"
FIGURE_KINDS = ("curves", "episodes-to-max", "final-scores")
KEYS = {
    "experiment": ("description", "profile", "seeds", "methods", "matrix", "figures", "compare", "claims", "factorial"),
    "profile": ("name", "extends", "budgets", "description"),
    "methods": ("algo", "display", "set"),
    "matrix": ("envs", "methods", "seeds", "env_kwargs"),
    "figures": ("name", "title", "envs", "methods", "kind", "metric"),
    "claims": ("env", "method", "baseline", "paper", "family"),
    "factorial": ("env", "rows", "columns", "cells"),
    "factorial.rows": ("name", "levels"),
}
"""Every key an experiment file may hold, per table (docs/experiments.md describes each; a test keeps the two
equal): any other key is an error naming the valid ones."""


@dataclass(frozen=True)
class Block:
    """One part of the matrix: every method on every environment of this block (kinds must agree)."""

    envs: tuple[str, ...]
    methods: tuple[str, ...]
    seeds: tuple[int, ...] | None = None
    env_kwargs: dict = field(default_factory=dict, hash=False)
    """Keyword arguments for gymnasium.make on this block's environments."""


@dataclass(frozen=True)
class Figure:
    name: str
    title: str
    envs: tuple[str, ...]
    methods: tuple[str, ...]
    kind: str = "curves"
    metric: str | None = None
    """A curves figure of this per-episode column of episodes.csv (e.g. "policy/entropy"), smoothed, by
    episode, instead of the return."""


CLAIM_DIRECTIONS = ("gain", "loss")


DEFAULT_FAMILY = "the paper's claims"


@dataclass(frozen=True)
class Claim:
    """A published claim the experiment tests: on `env`, `method` beats `baseline` (gain) or not (loss).
    Claims of one `family` (e.g. the paper's Table 1 against one baseline) form one table of the report and
    one family of tests: Holm's adjustment is taken over it."""

    env: str
    method: str
    baseline: str
    paper: str
    family: str = DEFAULT_FAMILY


@dataclass(frozen=True)
class Factor:
    name: str
    levels: tuple[str, ...]


@dataclass(frozen=True)
class Factorial:
    """A two-factor design on one task: `cells[i][j]` is the method at level i of `rows` and level j of
    `columns`. The report shows the grid of final scores and the effect of each factor at each level of the
    other (each adjacent pair of levels compared)."""

    env: str
    rows: Factor
    columns: Factor
    cells: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Experiment:
    name: str
    description: str
    profile: Profile
    methods: dict[str, Method]
    matrix: tuple[Block, ...]
    figures: tuple[Figure, ...]
    compare: tuple[tuple[str, str], ...]
    claims: tuple[Claim, ...] = ()
    source: Path | None = None
    factorial: Factorial | None = None

    @property
    def seeds(self) -> tuple[int, ...]:
        return self.profile.seeds

    def envs(self) -> list[str]:
        return list(dict.fromkeys(env for block in self.matrix for env in block.envs))

    def method_names(self) -> list[str]:
        return list(dict.fromkeys(m for block in self.matrix for m in block.methods))

    def with_profile(self, name: str | None) -> Experiment:
        """This experiment under another registry profile (`--profile`: e.g. its smoke test)."""
        if name is None or name == self.profile.name:
            return self
        return dataclasses.replace(self, profile=profile(name))

    def report_dir_name(self) -> str:
        """reports/<profile>/ for the paper's experiment; reports/<experiment>/ for one under its own profile
        (a [profile] table); reports/<experiment>-<profile>/ under a registry profile."""
        if self.name == DEFAULT_EXPERIMENT:
            return self.profile.name
        own = self.profile.extends is not None or self.profile.name == self.name
        return self.name if own else f"{self.name}-{self.profile.name}"


def find(name_or_path: str | Path | None) -> Path:
    """An experiment file: a path, or a name in ./experiments/ or the suite's own experiments/."""
    text = str(name_or_path or DEFAULT_EXPERIMENT)
    candidates = [Path(text)] if text.endswith(".toml") else [Path("experiments") / f"{text}.toml",
                                                             EXPERIMENTS_DIR / f"{text}.toml"]
    for path in candidates:
        if path.is_file():
            return path
    shipped = sorted(p.stem for p in EXPERIMENTS_DIR.glob("*.toml"))
    raise UsageError(f"no experiment file {text!r} (looked for {', '.join(map(str, candidates))}); "
                     f"the suite's experiments: {', '.join(shipped) or 'none'}")


def load(name_or_path: str | Path | None = None) -> Experiment:
    path = find(name_or_path)
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise UsageError(f"{path}: not a valid TOML file ({error})") from None
    return parse(data, path.stem, path)


def _strings(where: str, value) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise UsageError(f"{where} must be a non-empty list of names, got {value!r}")
    return tuple(value)


def _seeds(where: str, value) -> tuple[int, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, int) and v >= 0 for v in value):
        raise UsageError(f"{where} must be a non-empty list of seeds >= 0, got {value!r}")
    return tuple(value)


def _profile(where: str, value, seeds) -> Profile:
    if isinstance(value, str):
        base = profile(value)
        return dataclasses.replace(base, seeds=seeds) if seeds else base
    if not isinstance(value, dict) or "name" not in value or "extends" not in value:
        raise UsageError(f"{where}: profile must be a profile's name or a table with name, extends and budgets")
    check_path_component(value["name"], f"{where}: [profile] name")
    base = profile(value["extends"])
    budgets = value.get("budgets", {})
    for env_id, budget in budgets.items():
        env_spec(env_id)
        if not isinstance(budget, int) or budget <= 0:
            raise UsageError(f"{where}: the budget of {env_id} must be a positive integer, got {budget!r}")
    allowed = set(KEYS["profile"])
    if set(value) - allowed:
        raise unknown(f"key of {where}'s profile", sorted(set(value) - allowed)[0], allowed)
    return dataclasses.replace(base, name=value["name"], description=value.get("description", base.description),
                               seeds=seeds or base.seeds, budgets=dict(budgets), extends=base.name)


def _only(row: dict, allowed: set[str], where: str) -> None:
    """A table's keys are the ones it may have: a key TOML put into the wrong table (one written after a
    [[figures]] header belongs to that figure) is an error, not silently ignored."""
    for key in row:
        if key not in allowed:
            raise unknown(f"key of {where} (a top-level key must come before the first [table])", key, allowed)


def _registered_for(envs: tuple[str, ...], where: str) -> tuple[str, ...]:
    """A block without `methods`: every registered algorithm of its environments' kind, in registry order
    (so a newly registered algorithm joins the experiment)."""
    kinds = {env_spec(env_id).kind for env_id in envs}
    if len(kinds) != 1:
        raise UsageError(f"{where}: without methods, a block's environments must be of one kind; got {sorted(kinds)}")
    return tuple(of_kind(kinds.pop()))


def parse(data: dict, name: str, source: Path | None = None) -> Experiment:
    """An experiment from its TOML table, every name checked against the registries."""
    where = str(source or name)
    allowed = set(KEYS["experiment"])
    for key in data:
        if key not in allowed:
            raise unknown(f"key of experiment {where}", key, allowed)
    seeds = _seeds(f"{where}: seeds", data["seeds"]) if "seeds" in data else None
    prof = _profile(where, data.get("profile", "quick"), seeds)
    methods: dict[str, Method] = {}
    for method_name, row in data.get("methods", {}).items():
        check_method_name(method_name, f"{where}: [methods] key")
        _only(row, set(KEYS["methods"]), f"{where}: method {method_name!r}")
        if "algo" not in row:
            raise UsageError(f"{where}: method {method_name!r} needs algo = one of {', '.join(algorithms())}")
        algorithm(row["algo"])
        display = check_display_name(row.get("display", method_name), f"{where}: [methods.{method_name}] display")
        methods[method_name] = Method(method_name, row["algo"], display, dict(row.get("set", {})))
    blocks = []
    for index, row in enumerate(data.get("matrix", [])):
        block_where = f"{where}: matrix block {index + 1}"
        _only(row, set(KEYS["matrix"]), block_where)
        envs = _strings(f"{block_where} envs", row.get("envs"))
        names = (_strings(f"{block_where} methods", row["methods"]) if "methods" in row
                 else _registered_for(envs, block_where))
        for method_name in names:
            if method_name not in methods:
                if method_name not in algorithms():
                    raise unknown(f"method in {block_where} (define variants under [methods])", method_name,
                                  set(methods) | set(algorithms()))
                methods[method_name] = registered_method(method_name)
        for env_id in envs:
            kind = env_spec(env_id).kind
            wrong = [m for m in names if methods[m].kind != kind]
            if wrong:
                raise UsageError(f"{block_where}: {', '.join(wrong)} cannot run on {env_id} ({kind})")
        blocks.append(Block(envs, names, _seeds(f"{block_where} seeds", row["seeds"]) if "seeds" in row else None,
                            dict(row.get("env_kwargs", {}))))
    if not blocks:
        raise UsageError(f"{where}: an experiment needs at least one [[matrix]] block")
    figures = []
    for row in data.get("figures", []):
        _only(row, set(KEYS["figures"]), f"{where}: figure {row.get('name')!r}")
        kind = row.get("kind", "curves")
        if kind not in FIGURE_KINDS:
            raise unknown(f"figure kind in {where}", kind, FIGURE_KINDS)
        metric = row.get("metric")
        if metric is not None and (kind != "curves" or not isinstance(metric, str) or not metric):
            raise UsageError(f"{where}: figure {row.get('name')!r}: metric must be the name of an episodes.csv "
                             f"column (e.g. \"policy/entropy\"), on a figure of kind \"curves\"; got metric = "
                             f"{metric!r} on kind {kind!r}")
        envs = _strings(f"{where}: figure envs", row.get("envs"))
        names = (_strings(f"{where}: figure methods", row["methods"]) if "methods" in row
                 else tuple(dict.fromkeys(m for block in blocks if set(block.envs) & set(envs) for m in block.methods)))
        for method_name in names:
            if method_name not in methods:
                raise unknown(f"method of figure {row.get('name')!r} in {where}", method_name, methods)
        figure_name = check_path_component(row.get("name", f"fig_{len(figures) + 1}"), f"{where}: figure name")
        figures.append(Figure(figure_name, row.get("title", ""), envs, names, kind, metric))
    compare = []
    for pair in data.get("compare", []):
        if not isinstance(pair, list) or len(pair) != 2 or any(m not in methods for m in pair):
            raise UsageError(f"{where}: compare takes pairs of the experiment's methods, e.g. [\"amtd\", \"td3\"]; "
                             f"got {pair!r}")
        compare.append((pair[0], pair[1]))
    claims = []
    for row in data.get("claims", []):
        _only(row, set(KEYS["claims"]), f"{where}: claim")
        if row.get("paper") not in CLAIM_DIRECTIONS or any(row.get(k) not in methods for k in ("method", "baseline")):
            raise UsageError(f"{where}: a claim needs env, method and baseline (methods of the experiment) and "
                             f"paper = one of {', '.join(CLAIM_DIRECTIONS)}; got {row!r}")
        env_spec(row["env"])
        family = row.get("family", DEFAULT_FAMILY)
        if not isinstance(family, str) or not family.strip() or "\n" in family:
            raise UsageError(f"{where}: a claim's family is a one-line name (e.g. \"Table 1, against TD3\"); "
                             f"got {family!r}")
        claims.append(Claim(row["env"], row["method"], row["baseline"], row["paper"], family.strip()))
    factorial = _factorial(data["factorial"], f"{where}: [factorial]", blocks) if "factorial" in data else None
    return Experiment(name, data.get("description", ""), prof, methods, tuple(blocks), tuple(figures),
                      tuple(compare), tuple(claims), source, factorial)


def _factor(value, where: str) -> Factor:
    if not isinstance(value, dict) or not isinstance(value.get("name"), str):
        raise UsageError(f"{where} must be a table with name and levels, e.g. {{ name = \"target\", levels = "
                         f"[\"one-step\", \"adaptive\"] }}; got {value!r}")
    _only(value, set(KEYS["factorial.rows"]), where)
    return Factor(value["name"], _strings(f"{where} levels", value.get("levels")))


def _factorial(row, where: str, blocks: list[Block]) -> Factorial:
    _only(row, set(KEYS["factorial"]), where)
    env = row.get("env")
    env_spec(env)
    rows, columns = _factor(row.get("rows"), f"{where} rows"), _factor(row.get("columns"), f"{where} columns")
    cells = row.get("cells")
    if (not isinstance(cells, list) or len(cells) != len(rows.levels)
            or any(not isinstance(r, list) or len(r) != len(columns.levels) for r in cells)):
        raise UsageError(f"{where}: cells must be {len(rows.levels)} lists (one per level of {rows.name!r}) of "
                         f"{len(columns.levels)} methods (one per level of {columns.name!r}); got {cells!r}")
    planned = {m for block in blocks if env in block.envs for m in block.methods}
    for method_name in (m for r in cells for m in r):
        if method_name not in planned:
            raise unknown(f"method of {where} (the matrix must plan it on {env})", method_name, planned)
    return Factorial(env, rows, columns, tuple(tuple(r) for r in cells))
