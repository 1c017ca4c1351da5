"""Experiments as data (`experiments/*.toml`): which methods run where, with which seeds and budgets,
and what the report draws from them.

A method is a registered algorithm or a named variant of one (a name, a display name, the algorithm and
its config overrides). An experiment names its profile (or defines its own, extending a registry profile
with per-environment budgets), its methods, its matrix (blocks of environments × methods) and its report
(the figures, each a row of panels, and the pairs compared in the aggregate statistics).
"""

from __future__ import annotations

import dataclasses
import functools
import tomllib
from importlib import resources
from dataclasses import dataclass, field
from pathlib import Path

from suite.core.errors import UsageError, described, shown, unknown
from suite.envs.registry import DEFAULT_PROFILE, Profile, env_spec, profile
from suite.methods.registry import algorithm, algorithms, of_kind
from suite.core.names import check_path_component
from suite.methods.variant import Method, check_display_name, check_method_name, registered_method

EXPERIMENTS_DIR = Path(__file__).resolve().parents[2] / "experiments"
"""The experiments shipped with the suite (the repository's experiments/ folder)."""
DEFAULT_EXPERIMENT = "paper"


@functools.cache
def figure_kinds() -> dict[str, dict]:
    """The figure-kind registry (suite/data/figure_kinds.toml): kind → its row (`draw`, `description`)."""
    return tomllib.loads(resources.files("suite.data").joinpath("figure_kinds.toml").read_text())


MAX_PLANNED_RUNS = 10_000
"""The most runs one experiment or plan may hold: a larger one is refused before any run or method is built
(a typo in --seeds or a generated file must not take minutes and gigabytes to report)."""
KEYS = {
    "experiment": ("description", "profile", "seeds", "methods", "matrix", "figures", "compare", "claims", "factorial",
                   "milestones", "analysis"),
    "analysis": ("seeds", "statistic", "test", "alpha", "looks", "multiplicity", "registered"),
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


STATISTICS = ("final",)
"""What a verdict compares: `final`, each run's final score as the report computes it (the mean of its last
three evaluations after the untrained one: `aggregate.run_scores`)."""
TESTS = ("mann-whitney-exact",)
"""How: the two-sided Mann-Whitney U test, its p exact with ties (every split of the pooled scores)."""
MULTIPLICITY = ("holm", "none")
"""Across a family of claims: Holm's step-down adjustment, or none (each claim its own family)."""


@dataclass(frozen=True)
class Analysis:
    """The analysis plan, declared in the experiment file before its runs start (a pre-registered design):
    the seeds the verdicts are judged on, the statistic, the test, α, and the looks (seeds per method at
    which the verdicts are read; α is split equally across them, Bonferroni, valid for the exact test
    whatever the looks' dependence). A verdict read on other seeds than these is exploratory."""

    seeds: tuple[int, ...]
    statistic: str = "final"
    test: str = "mann-whitney-exact"
    alpha: float = 0.05
    looks: tuple[int, ...] = ()
    """Seeds per method at each look, increasing; empty: one look, at all of `seeds`."""
    multiplicity: str = "holm"
    registered: str = ""
    """When and before what the plan was declared (prose for the report)."""

    @property
    def alpha_per_look(self) -> float:
        return self.alpha / max(1, len(self.looks))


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
    milestones: tuple[int, ...] = ()
    """Budget points (environment steps or episodes) at which the report compares each claim."""
    analysis: Analysis | None = None
    """The declared analysis plan (None: none declared, every verdict is exploratory)."""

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
    raise UsageError(f"no experiment file {shown(text)} (looked for {', '.join(map(str, candidates))}); "
                     f"the suite's experiments: {', '.join(shipped) or 'none'}")


def load(name_or_path: str | Path | None = None) -> Experiment:
    path = find(name_or_path)
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise UsageError(f"{path}: not a valid TOML file ({shown(str(error), 300)})") from None
    except RecursionError:
        raise UsageError(f"{path}: its arrays or tables are nested too deeply to read (an experiment nests "
                         "two or three levels)") from None
    return parse(data, path.stem, path)


def _strings(where: str, value) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise UsageError(f"{where} must be a non-empty list of names, got {described(value)}")
    return tuple(value)


def _seeds(where: str, value) -> tuple[int, ...]:
    if (not isinstance(value, list) or not value
            or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value)):
        raise UsageError(f"{where} must be a non-empty list of seeds (integers >= 0), got {described(value)}")
    return tuple(value)


def _table(where: str, value, example: str) -> dict:
    """`value` where it is a TOML table, else UsageError naming the key and showing its form."""
    if not isinstance(value, dict):
        raise UsageError(f"{where} must be a table, e.g. {example}; got {described(value)}")
    return value


def _tables(where: str, value, header: str) -> list[dict]:
    """`value` where it is an array of tables (`[[header]]` blocks), else UsageError."""
    if not isinstance(value, list) or not all(isinstance(row, dict) for row in value):
        raise UsageError(f"{where} must be an array of tables, each under a [[{header}]] header; got {described(value)}")
    return value


def _text(where: str, value) -> str:
    if not isinstance(value, str):
        raise UsageError(f"{where} must be a string, got {described(value)}")
    return value


def _profile(where: str, value, seeds) -> Profile:
    if isinstance(value, str):
        base = profile(value)
        return dataclasses.replace(base, seeds=seeds) if seeds else base
    if not isinstance(value, dict) or "name" not in value or "extends" not in value:
        raise UsageError(f"{where}: profile must be a profile's name or a table with name, extends and budgets")
    check_path_component(value["name"], f"{where}: [profile] name")
    base = profile(_text(f"{where}: [profile] extends", value["extends"]))
    budgets = _table(f"{where}: [profile] budgets", value.get("budgets", {}), '{ "Hopper-v5" = 100000 }')
    for env_id, budget in budgets.items():
        env_spec(env_id)
        if not isinstance(budget, int) or budget <= 0:
            raise UsageError(f"{where}: the budget of {env_id} must be a positive integer, got {described(budget)}")
    allowed = set(KEYS["profile"])
    if set(value) - allowed:
        raise unknown(f"key of {where}'s profile", sorted(set(value) - allowed)[0], allowed)
    description = _text(f"{where}: [profile] description", value.get("description", base.description))
    return dataclasses.replace(base, name=value["name"], description=description,
                               seeds=seeds or base.seeds, budgets=dict(budgets), extends=base.name)


def _only(row: dict, allowed: set[str], where: str) -> None:
    """A table's keys are the ones it may have: a key TOML put into the wrong table (one written after a
    [[figures]] header belongs to that figure) is an error, not silently ignored."""
    for key in row:
        if key not in allowed:
            raise unknown(f"key of {where} (a top-level key must come before the first [table])", key, allowed)


def _check_size(where: str, methods: dict, rows: list[dict], seeds: tuple[int, ...]) -> None:
    """UsageError where the file defines more methods, or its blocks more runs, than MAX_PLANNED_RUNS: counted
    from the lists' lengths, before any method or run is built."""
    if len(methods) > MAX_PLANNED_RUNS:
        raise UsageError(f"{where} defines {len(methods):,} methods, more than the limit of {MAX_PLANNED_RUNS:,} runs "
                         "an experiment may plan")
    runs = sum(len(set(map(repr, row.get("envs") or ()))) * len(set(map(repr, row.get("methods") or algorithms())))
               * len(set(map(repr, row.get("seeds") or seeds)))
               for row in rows if all(isinstance(row.get(k, []), list) for k in ("envs", "methods", "seeds")))
    if runs > MAX_PLANNED_RUNS:
        raise UsageError(f"{where}: its matrix blocks plan {runs:,} runs, more than the limit of "
                         f"{MAX_PLANNED_RUNS:,}: split the experiment or narrow its blocks")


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
    description = _text(f"{where}: description", data.get("description", ""))
    seeds = _seeds(f"{where}: seeds", data["seeds"]) if "seeds" in data else None
    prof = _profile(where, data.get("profile", DEFAULT_PROFILE), seeds)
    method_rows = _table(f"{where}: methods", data.get("methods", {}), '[methods.amtd-k8] with algo = "amtd"')
    rows = _tables(f"{where}: matrix", data.get("matrix", []), "matrix")
    _check_size(where, method_rows, rows, prof.seeds)
    methods: dict[str, Method] = {}
    for method_name, row in method_rows.items():
        check_method_name(method_name, f"{where}: [methods] key")
        row = _table(f"{where}: [methods.{method_name}]", row, 'algo = "amtd" and set = { intervals = [8] }')
        _only(row, set(KEYS["methods"]), f"{where}: method {method_name!r}")
        if "algo" not in row:
            raise UsageError(f"{where}: method {shown(method_name)} needs algo = one of {', '.join(algorithms())}")
        algorithm(_text(f"{where}: [methods.{method_name}] algo", row["algo"]))
        display = check_display_name(row.get("display", method_name), f"{where}: [methods.{method_name}] display")
        overrides = _table(f"{where}: [methods.{method_name}] set", row.get("set", {}), "{ intervals = [8] }")
        methods[method_name] = Method(method_name, row["algo"], display, dict(overrides))
    blocks = []
    for index, row in enumerate(rows):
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
        env_kwargs = _table(f"{block_where} env_kwargs", row.get("env_kwargs", {}), "{ terminate_when_unhealthy = false }")
        blocks.append(Block(envs, names, _seeds(f"{block_where} seeds", row["seeds"]) if "seeds" in row else None,
                            dict(env_kwargs)))
    if not blocks:
        raise UsageError(f"{where}: an experiment needs at least one [[matrix]] block")
    planned_envs = list(dict.fromkeys(env for block in blocks for env in block.envs))
    figures = []
    for row in _tables(f"{where}: figures", data.get("figures", []), "figures"):
        _only(row, set(KEYS["figures"]), f"{where}: figure {shown(row.get('name'))}")
        kind = row.get("kind", "curves")
        if kind not in figure_kinds():
            raise unknown(f"figure kind in {where}", kind, figure_kinds())
        metric = row.get("metric")
        if metric is not None and (kind != "curves" or not isinstance(metric, str) or not metric):
            raise UsageError(f"{where}: figure {row.get('name')!r}: metric must be the name of an episodes.csv "
                             f"column (e.g. \"policy/entropy\"), on a figure of kind \"curves\"; got metric = "
                             f"{metric!r} on kind {kind!r}")
        envs = _strings(f"{where}: figure envs", row.get("envs"))
        for env_id in envs:
            if env_id not in planned_envs:
                raise unknown(f"environment of figure {shown(row.get('name'))} in {where} (a figure draws the "
                              "matrix's environments)", env_id, planned_envs)
        names = (_strings(f"{where}: figure methods", row["methods"]) if "methods" in row
                 else tuple(dict.fromkeys(m for block in blocks if set(block.envs) & set(envs) for m in block.methods)))
        for method_name in names:
            if method_name not in methods:
                raise unknown(f"method of figure {row.get('name')!r} in {where}", method_name, methods)
        figure_name = check_path_component(row.get("name", f"fig_{len(figures) + 1}"), f"{where}: figure name")
        if any(f.name == figure_name for f in figures):
            raise UsageError(f"{where}: two figures are named {shown(figure_name)}: each figure is a file of the report "
                             "and needs its own name")
        title = _text(f"{where}: figure {figure_name!r} title", row.get("title", ""))
        figures.append(Figure(figure_name, title, envs, names, kind, metric))
    compare = []
    pairs = data.get("compare", [])
    if not isinstance(pairs, list):
        raise UsageError(f"{where}: compare must be a list of pairs, e.g. [[\"amtd\", \"td3\"]]; got {described(pairs)}")
    for pair in pairs:
        if not isinstance(pair, list) or len(pair) != 2 or any(m not in methods for m in pair):
            raise UsageError(f"{where}: compare takes pairs of the experiment's methods, e.g. [\"amtd\", \"td3\"]; "
                             f"got {shown(pair)}")
        compare.append((pair[0], pair[1]))
    claims = []
    for row in _tables(f"{where}: claims", data.get("claims", []), "claims"):
        _only(row, set(KEYS["claims"]), f"{where}: claim")
        if row.get("paper") not in CLAIM_DIRECTIONS or any(row.get(k) not in methods for k in ("method", "baseline")):
            raise UsageError(f"{where}: a claim needs env, method and baseline (methods of the experiment) and "
                             f"paper = one of {', '.join(CLAIM_DIRECTIONS)}; got {shown(row)}")
        env_spec(row["env"])
        family = row.get("family", DEFAULT_FAMILY)
        if not isinstance(family, str) or not family.strip() or "\n" in family:
            raise UsageError(f"{where}: a claim's family is a one-line name (e.g. \"Table 1, against TD3\"); "
                             f"got {described(family)}")
        claims.append(Claim(row["env"], row["method"], row["baseline"], row["paper"], family.strip()))
    factorial = _factorial(data["factorial"], f"{where}: [factorial]", blocks) if "factorial" in data else None
    milestones = data.get("milestones", [])
    if (not isinstance(milestones, list) or not all(isinstance(m, int) and not isinstance(m, bool) and m > 0
                                                     for m in milestones) or milestones != sorted(set(milestones))):
        raise UsageError(f"{where}: milestones must be budget points in increasing order, e.g. [100000, 1000000]; "
                         f"got {described(milestones)}")
    analysis = _analysis(data["analysis"], f"{where}: [analysis]", blocks, prof) if "analysis" in data else None
    return Experiment(name, description, prof, methods, tuple(blocks), tuple(figures),
                      tuple(compare), tuple(claims), source, factorial, tuple(milestones), analysis)


def _choice(where: str, value, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise unknown(where, value, choices)
    return value


def _analysis(row, where: str, blocks: list[Block], prof: Profile) -> Analysis:
    _table(where, row, "{ seeds = [0, 1, 2, 3, 4], alpha = 0.05 }")
    _only(row, set(KEYS["analysis"]), where)
    if "seeds" not in row:
        raise UsageError(f"{where} needs seeds: the confirmatory seeds, declared before the runs start")
    seeds = _seeds(f"{where} seeds", row["seeds"])
    planned = {s for block in blocks for s in (block.seeds or prof.seeds)}
    if set(seeds) - planned:
        raise UsageError(f"{where}: seeds {sorted(set(seeds) - planned)} are not planned by any matrix block "
                         f"(planned: {sorted(planned)})")
    alpha = row.get("alpha", 0.05)
    if not isinstance(alpha, float) or not 0 < alpha < 1:
        raise UsageError(f"{where}: alpha must be a probability between 0 and 1, e.g. 0.05; got {described(alpha)}")
    looks = row.get("looks", [])
    if (not isinstance(looks, list) or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 2 for n in looks)
            or looks != sorted(set(looks)) or (looks and looks[-1] != len(seeds))):
        raise UsageError(f"{where}: looks must be increasing seed counts per method, each at least 2, the last "
                         f"all {len(seeds)} seeds (e.g. [3, {len(seeds)}]); got {described(looks)}")
    return Analysis(seeds, _choice(f"statistic in {where}", row.get("statistic", "final"), STATISTICS),
                    _choice(f"test in {where}", row.get("test", "mann-whitney-exact"), TESTS), alpha, tuple(looks),
                    _choice(f"multiplicity in {where}", row.get("multiplicity", "holm"), MULTIPLICITY),
                    _text(f"{where} registered", row.get("registered", "")))


def _factor(value, where: str) -> Factor:
    if not isinstance(value, dict) or not isinstance(value.get("name"), str):
        raise UsageError(f"{where} must be a table with name and levels, e.g. {{ name = \"target\", levels = "
                         f"[\"one-step\", \"adaptive\"] }}; got {described(value)}")
    _only(value, set(KEYS["factorial.rows"]), where)
    return Factor(value["name"], _strings(f"{where} levels", value.get("levels")))


def _factorial(row, where: str, blocks: list[Block]) -> Factorial:
    _table(where, row, '{ env = "Hopper-v5", rows = {...}, columns = {...}, cells = [[...]] }')
    _only(row, set(KEYS["factorial"]), where)
    env = row.get("env")
    env_spec(env)
    rows, columns = _factor(row.get("rows"), f"{where} rows"), _factor(row.get("columns"), f"{where} columns")
    cells = row.get("cells")
    if (not isinstance(cells, list) or len(cells) != len(rows.levels)
            or any(not isinstance(r, list) or len(r) != len(columns.levels) for r in cells)):
        raise UsageError(f"{where}: cells must be {len(rows.levels)} lists (one per level of {rows.name!r}) of "
                         f"{len(columns.levels)} methods (one per level of {columns.name!r}); got {shown(cells)}")
    planned = {m for block in blocks if env in block.envs for m in block.methods}
    for method_name in (m for r in cells for m in r):
        if method_name not in planned:
            raise unknown(f"method of {where} (the matrix must plan it on {env})", method_name, planned)
    return Factorial(env, rows, columns, tuple(tuple(r) for r in cells))
