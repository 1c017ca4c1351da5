"""Table 1 ("Max Average Return"), computed from stored evaluation curves, and its renderings.

The statistic itself is `suite.report.metrics.max_average_return` (method.md §3).
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pandas as pd

from suite.report.metrics import Cell, max_average_return, of_method

PAPER_SEEDS = 5


def table1(evaluations: pd.DataFrame, envs, methods, x: str = "step") -> dict[tuple[str, str], Cell | None]:
    """The Max Average Return of each (environment, method) of one matrix block (None: no shared trained point)."""
    cells = {}
    for env in envs:
        for method in methods:
            cells[(env, method)] = max_average_return(of_method(evaluations, env, method), x)
    return cells


def joined(blocks: list[dict]) -> list[dict]:
    """The matrix blocks' cells as the tables a reader compares: blocks that share an environment or a method
    are one table, as in the paper's Table 1 (the reproduction's amtd/td3 block and its ddpg block on the same
    three tasks are one table with three rows), so that the best per environment is over every method run on
    it. A pair that no block plans stays absent ("—"); the tables keep the blocks' order."""
    tables: list[dict] = []
    for cells in blocks:
        envs, methods = {env for env, _ in cells}, {method for _, method in cells}
        touching = [i for i, table in enumerate(tables)
                    if envs & {env for env, _ in table} or methods & {method for _, method in table}]
        merged = {key: cell for i in touching for key, cell in tables[i].items()} | cells
        first = touching[0] if touching else len(tables)
        tables = [merged if i == first else table for i, table in enumerate(tables) if i == first or i not in touching]
        if not touching:
            tables.append(merged)
    return tables


def best_per_env(cells: dict) -> dict[str, set[str]]:
    """The methods with the highest value per environment (all of them when tied)."""
    top: dict[str, float] = {}
    for (env, _), cell in cells.items():
        if cell is not None:
            top[env] = max(top.get(env, -np.inf), cell.value)
    return {env: {m for (e, m), c in cells.items() if e == env and c is not None and c.value == value}
            for env, value in top.items()}


def published() -> pd.DataFrame:
    """The paper's Table 1, as published (suite/data/published_results.csv, copied from the paper's table):
    `env` the paper's name of a task, `task` the suite's environment id it is compared with (the join key)."""
    with resources.files("suite.data").joinpath("published_results.csv").open() as handle:
        return pd.read_csv(handle)


def _cell_text(cell: Cell | None, paper_budget: int | None, bold: bool, latex: bool) -> str:
    if cell is None:
        return "missing"
    spread = "" if cell.std != cell.std else (f" ± {cell.std:.2f}" if not latex else f" \\pm {cell.std:.2f}")
    number = f"{cell.value:.2f}{spread}"
    notes = []
    if cell.seeds != PAPER_SEEDS:
        notes.append(f"{cell.seeds} seed" + ("s" if cell.seeds != 1 else ""))
    if paper_budget is not None and cell.budget != paper_budget:
        notes.append(f"{cell.budget:,} steps")
    if latex:
        number = f"$\\mathbf{{{number}}}$" if bold else f"${number}$"
        return number + (f" \\scriptsize({', '.join(notes)})" if notes else "")
    number = f"**{number}**" if bold else number
    return number + (f" ({', '.join(notes)})" if notes else "")


def render(cells: dict, display: dict[str, str], env_names: dict[str, str], fmt: str, mark_best: bool = True) -> str:
    """Markdown or LaTeX (booktabs) in the paper's layout: methods as rows, environments as columns; a pair
    that `cells` does not hold (a method not run on that environment) is "—", one it holds as None "missing";
    the best cell of each environment in bold where `mark_best`."""
    envs = list(dict.fromkeys(env for env, _ in cells))
    methods = list(dict.fromkeys(method for _, method in cells))
    best = best_per_env(cells) if mark_best else {}
    budgets = paper_budgets()
    latex = fmt == "latex"
    rows = [[display[m]] + [_cell_text(cells[(e, m)], budgets.get(e), m in best.get(e, ()), latex)
                            if (e, m) in cells else "—" for e in envs] for m in methods]
    header = ["Method"] + [env_names[e] for e in envs]
    if latex:
        lines = ["\\begin{tabular}{l" + "c" * len(envs) + "}", "\\toprule",
                 " & ".join(header) + " \\\\", "\\midrule"]
        lines += [" & ".join(r) + " \\\\" for r in rows]
        return "\n".join(lines + ["\\bottomrule", "\\end{tabular}"]) + "\n"
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows]) + "\n"


def paper_budgets() -> dict[str, int]:
    """Environment id → the paper's budget for it."""
    frame = published()
    return dict(zip(frame["task"], frame["budget_steps"]))


def cells_frame(cells: dict, display: dict[str, str]) -> pd.DataFrame:
    best = best_per_env(cells)
    return pd.DataFrame([{"env": env, "method": display[method], "algo": method,
                          "max_average_return": np.nan if c is None else c.value,
                          "std": np.nan if c is None else c.std, "at_step": None if c is None else c.at_step,
                          "seeds": 0 if c is None else c.seeds, "budget": None if c is None else c.budget,
                          "best": method in best.get(env, ())} for (env, method), c in cells.items()])


def render_published(fmt: str, tasks: list[str] | None = None) -> str:
    """The published table in the paper's layout, of `tasks` (environment ids) only where given."""
    frame = published()
    frame = frame if tasks is None else frame[frame.task.isin(tasks)]
    envs = list(dict.fromkeys(frame["env"]))
    methods = list(dict.fromkeys(frame["method"]))
    text = lambda r: f"{r['max_average_return']:g}" + ("" if pd.isna(r['std']) else f" ± {r['std']:g}")
    rows = [[m] + [text(frame[(frame.method == m) & (frame.env == e)].iloc[0]) for e in envs] for m in methods]
    if fmt == "latex":
        lines = ["\\begin{tabular}{l" + "c" * len(envs) + "}", "\\toprule", " & ".join(["Method (published)"] + envs)
                 + " \\\\", "\\midrule"] + [" & ".join(r).replace("±", "$\\pm$") + " \\\\" for r in rows]
        return "\n".join(lines + ["\\bottomrule", "\\end{tabular}"]) + "\n"
    lines = ["| Method (published) | " + " | ".join(envs) + " |", "|" + "---|" * (len(envs) + 1)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows]) + "\n"
