"""The layout's promises: layers import only downward, and an algorithm joins the suite by one module
and one registry row."""

import ast
import shutil
from pathlib import Path

import pandas as pd

from conftest import ROOT, suite_cli

LAYERS = ["core", "envs", "methods", "viewer", "run", "matrix", "report", "tune", "cli"]
"""suite/'s packages, lowest first: each may import its own and those before it, never one after it."""
AGENT_PACKAGES = ("baselines", "algorithms")
"""The algorithms' packages: they may import suite.core (the agent contract) and each other, nothing else."""


def imported(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
    return names


def test_every_layer_imports_only_the_layers_below_it():
    assert sorted(p.name for p in (ROOT / "suite").iterdir() if (p / "__init__.py").exists()) == sorted(LAYERS)
    upward = []
    for layer in LAYERS:
        allowed = set(LAYERS[:LAYERS.index(layer) + 1])
        for path in (ROOT / "suite" / layer).rglob("*.py"):
            for name in imported(path):
                parts = name.split(".")
                if parts[0] == "suite" and len(parts) > 1 and parts[1] not in allowed:
                    upward.append(f"{path.relative_to(ROOT)} imports {name}")
                if parts[0] in AGENT_PACKAGES:
                    upward.append(f"{path.relative_to(ROOT)} imports {name} (agents are found through the registry)")
    for package in AGENT_PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            for name in imported(path):
                if name.startswith("suite") and not name.startswith("suite.core"):
                    upward.append(f"{path.relative_to(ROOT)} imports {name} (agents may import suite.core only)")
    assert not upward, "\n".join(upward)


NEW_ALGORITHM = '''"""TD3 under a name of its own, as a user's new algorithm would arrive: this module and a registry row."""

from dataclasses import dataclass

from baselines.td3 import TD3, TD3Config


@dataclass(frozen=True)
class TwinConfig(TD3Config):
    pass


class Twin(TD3):
    Config = TwinConfig
'''

REGISTRY_ROW = '''
[td3-twin]
kind = "continuous"
agent = "algorithms.td3_twin:Twin"
display = "TD3 twin"
summary = "a test's algorithm: TD3 in a module of its own"
'''


OWN_EXPERIMENT = """
description = "a test's algorithm beside TD3"
profile = "smoke"
compare = [["td3-twin", "td3"]]

[[matrix]]
envs = ["InvertedPendulum-v5"]
methods = ["td3-twin", "td3"]
"""


def test_an_algorithm_joins_the_suite_with_one_module_and_one_registry_row(tmp_path):
    """In a copy of the project, one new file and one row appended to suite/data/algorithms.toml: the
    algorithm is listed with its fields, runs in an experiment that names it and is in that report; the
    paper's experiment, which names the paper's methods, plans exactly the runs it planned before."""
    repo = tmp_path / "repo"
    for folder in ("suite", "baselines", "algorithms", "experiments"):
        shutil.copytree(ROOT / folder, repo / folder, ignore=shutil.ignore_patterns("__pycache__"))
    (repo / "algorithms" / "td3_twin.py").write_text(NEW_ALGORITHM)
    registry = repo / "suite" / "data" / "algorithms.toml"
    registry.write_text(registry.read_text() + REGISTRY_ROW)
    (repo / "experiments" / "twin.toml").write_text(OWN_EXPERIMENT)
    results, report = tmp_path / "results", tmp_path / "report"

    listed = suite_cli("list", "algos", cwd=repo, check=True).stdout
    assert "td3-twin" in listed and "a test's algorithm" in listed
    fields = suite_cli("list", "algos", "td3-twin", cwd=repo, check=True).stdout
    assert "td3-twin (continuous): a test's algorithm" in fields and "exploration_noise" in fields
    planned = suite_cli("run", "--all", "--profile", "smoke", "--dry-run", "--results", str(results), cwd=repo,
                        check=True).stdout
    from conftest import smoke_pairings
    assert "td3-twin" not in planned and f"{smoke_pairings()} runs" in planned
    suite_cli("run", "--all", "--experiment", "twin", "--results", str(results), cwd=repo, check=True)
    curve = pd.read_csv(results / "smoke" / "InvertedPendulum-v5" / "td3-twin" / "seed-0" / "eval.csv")
    assert curve["step"].iloc[-1] == 1000
    suite_cli("report", "--experiment", "twin", "--results", str(results), "--out", str(report), cwd=repo,
              check=True)
    index = (report / "README.md").read_text()
    assert "TD3 twin" in index
    table = pd.read_csv(report / "table1.csv")
    assert {"td3-twin", "td3"} <= set(table[table.env == "InvertedPendulum-v5"].algo)


def test_a_registry_row_that_cannot_be_imported_is_named_in_one_line_and_the_others_still_list_and_run(tmp_path):
    repo = tmp_path / "repo"
    for folder in ("suite", "baselines", "algorithms", "experiments"):
        shutil.copytree(ROOT / folder, repo / folder, ignore=shutil.ignore_patterns("__pycache__"))
    registry = repo / "suite" / "data" / "algorithms.toml"
    registry.write_text(registry.read_text() + REGISTRY_ROW.replace("td3_twin:Twin", "td3:TD3Typo"))
    listed = suite_cli("list", "algos", cwd=repo)
    assert listed.returncode == 2 and "Traceback" not in listed.stderr
    assert listed.stderr.strip().count("\n") == 0
    assert ("suite/data/algorithms.toml: algorithm 'td3-twin': its agent 'algorithms.td3:TD3Typo' cannot be imported"
            in listed.stderr)
    assert "ddpg" in listed.stdout and "td3-twin" in listed.stdout
    broken = suite_cli("run", "--algo", "td3-twin", "--env", "InvertedPendulum-v5", "--steps", "200",
                       "--results", str(tmp_path / "results"), cwd=repo)
    assert broken.returncode == 2 and "cannot be imported" in broken.stderr and "Traceback" not in broken.stderr
    fine = suite_cli("list", "algos", "td3", cwd=repo, check=True).stdout
    assert "exploration_noise" in fine


def test_no_registered_algorithm_or_environment_id_is_named_in_suite_code():
    """The harness, planner and report read algorithms and environments from data (suite/data/*.toml,
    experiments/): a string literal equal to a registered id in suite/ (docstrings aside) is code that knows
    one of them, and breaks when that entry is renamed or another is added."""
    from suite.envs.registry import environments
    from suite.methods.registry import algorithms
    ids = set(algorithms()) | set(environments())
    named = []
    for path in sorted((ROOT / "suite").rglob("*.py")):
        tree = ast.parse(path.read_text())
        docstrings = {id(node.body[0].value) for node in ast.walk(tree)
                      if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
                      and node.body and isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant)}
        named += [f"{path.relative_to(ROOT)}:{node.lineno} {node.value!r}" for node in ast.walk(tree)
                  if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in ids
                  and id(node) not in docstrings]
    assert not named, "registry ids in suite/ code: " + ", ".join(named)


def test_no_committed_report_cites_a_path_outside_the_repository():
    """A clone has no ../shared/: a report that cites it sends its reader nowhere."""
    cited = [str(path.relative_to(ROOT)) for path in sorted((ROOT / "reports").rglob("README.md"))
             if "shared/" in path.read_text()]
    assert not cited, f"reports citing a path outside the repository: {cited}"


def test_the_first_algorithm_recipe_in_docs_gives_a_working_double_dqn_as_written(tmp_path):
    """docs/your-first-algorithm.md followed literally in a copy of the project: its module (under 30 lines),
    its registry row and its test; then ddqn lists, its test passes, and on the smoke profile both it and
    dqn take gradient updates and end with different evaluations (their targets differ)."""
    import re
    import subprocess
    import sys
    recipe = (ROOT / "docs" / "your-first-algorithm.md").read_text()
    python_blocks = re.findall(r"```python\n(.*?)```", recipe, re.S)
    toml_blocks = re.findall(r"```toml\n(.*?)```", recipe, re.S)
    module, test = python_blocks[0], python_blocks[1]
    assert len(module.strip().splitlines()) < 30
    repo = tmp_path / "repo"
    for folder in ("suite", "baselines", "algorithms", "experiments", "docs"):
        shutil.copytree(ROOT / folder, repo / folder, ignore=shutil.ignore_patterns("__pycache__"))
    (repo / "baselines" / "ddqn.py").write_text(module)
    registry = repo / "suite" / "data" / "algorithms.toml"
    registry.write_text(registry.read_text() + "\n" + toml_blocks[0])
    shutil.copytree(ROOT / "tests", repo / "tests", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", repo / "pyproject.toml")         # the tests' paths and markers
    (repo / "tests" / "baselines" / "test_ddqn.py").write_text(test)
    # its own test, and a fast selection of the suite's that runs over every registered algorithm
    tested = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rA", "tests/baselines/test_ddqn.py",
                             "tests/run/test_agent_state.py"],
                            cwd=repo, capture_output=True, text=True, timeout=600)
    assert tested.returncode == 0, tested.stdout[-3000:] + tested.stderr[-2000:]
    assert "PASSED tests/run/test_agent_state.py" in tested.stdout and "[ddqn]" in tested.stdout
    assert "ddqn" in suite_cli("list", "algos", cwd=repo, check=True).stdout
    results = tmp_path / "results"
    for algo in ("ddqn", "dqn"):
        suite_cli("run", "--algo", algo, "--env", "CartPole-v1", "--profile", "smoke", "--results", str(results),
                  cwd=repo, check=True)
    read = lambda algo, name: pd.read_csv(results / "smoke" / "CartPole-v1" / algo / "seed-0" / name)
    assert read("ddqn", "episodes.csv")["updates"].max() > 0 and read("dqn", "episodes.csv")["updates"].max() > 0
    assert not read("ddqn", "episodes.csv")["losses/td"].equals(read("dqn", "episodes.csv")["losses/td"])


def test_the_continuous_recipe_in_docs_gives_a_working_decaying_td3_as_written(tmp_path):
    """The second half of docs/your-first-algorithm.md followed literally in a copy of the project: its module
    (under 35 lines), its row and its test; its test and the agent-state tests over every registered algorithm
    pass, it lists its new field, and on the smoke profile it updates and explores otherwise than td3."""
    import re
    import subprocess
    import sys
    recipe = (ROOT / "docs" / "your-first-algorithm.md").read_text()
    python_blocks = re.findall(r"```python\n(.*?)```", recipe, re.S)
    toml_blocks = re.findall(r"```toml\n(.*?)```", recipe, re.S)
    module, test, row = python_blocks[2], python_blocks[3], toml_blocks[2]
    assert len(module.strip().splitlines()) < 35
    repo = tmp_path / "repo"
    for folder in ("suite", "baselines", "algorithms", "experiments", "docs", "tests"):
        shutil.copytree(ROOT / folder, repo / folder, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", repo / "pyproject.toml")
    (repo / "baselines" / "decaying_td3.py").write_text(module)
    registry = repo / "suite" / "data" / "algorithms.toml"
    registry.write_text(registry.read_text() + "\n" + row)
    (repo / "tests" / "baselines" / "test_decaying_td3.py").write_text(test)
    tested = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rA",
                             "tests/baselines/test_decaying_td3.py", "tests/run/test_agent_state.py"],
                            cwd=repo, capture_output=True, text=True, timeout=600)
    assert tested.returncode == 0, tested.stdout[-3000:] + tested.stderr[-2000:]
    assert "PASSED tests/baselines/test_decaying_td3.py" in tested.stdout and "[decaying-td3]" in tested.stdout
    assert "noise_decay_steps" in suite_cli("list", "algos", "decaying-td3", cwd=repo, check=True).stdout
    results = tmp_path / "results"
    for algo in ("decaying-td3", "td3"):
        suite_cli("run", "--algo", algo, "--env", "InvertedPendulum-v5", "--profile", "smoke", "--results",
                  str(results), "--set", "noise_decay_steps=300" if algo != "td3" else "tau=0.005", cwd=repo,
                  check=True)
    read = lambda algo: pd.read_csv(results / "smoke" / "InvertedPendulum-v5" / algo / "seed-0" / "episodes.csv")
    assert read("decaying-td3")["updates"].max() > 0
    assert not read("decaying-td3")["losses/critic"].equals(read("td3")["losses/critic"])   # other actions stored


NAMED_HERE = {("suite/envs/registry.py", "quick"): "DEFAULT_PROFILE, the one place the default profile is chosen",
              ("suite/matrix/experiment.py", "paper"): "the default experiment's name, and a claim's `paper` key"}
"""The only string constants of suite/ that spell a registered algorithm or profile, and why."""


def test_suite_code_names_no_algorithm_and_no_profile():
    """Methods, profiles and experiments are data: an algorithm's own columns come from its agent
    (FIGURE_COLUMNS), the default profile from one constant; no other line of suite/ names one."""
    from suite.envs.registry import profiles
    from suite.methods.registry import algorithms
    names = set(algorithms()) | set(profiles())
    found = []
    for path in sorted((ROOT / "suite").rglob("*.py")):
        where = str(path.relative_to(ROOT))
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and node.value in names and (where, node.value) not in NAMED_HERE:
                found.append(f"{where}:{node.lineno} names {node.value!r}")
    assert not found, "\n".join(found)


def test_the_figure_kinds_an_experiment_accepts_are_exactly_the_registered_drawers():
    from suite.matrix.experiment import figure_kinds
    from suite.report import kinds
    registered = figure_kinds()
    assert registered and all(callable(kinds.drawer(kind)) for kind in registered)
    for kind, row in registered.items():
        assert set(row) == {"draw", "description"}, kind


def draw_scatter_of_scores(record, figure, path):
    """A figure kind as a user adds one: a function and a registry row."""
    import matplotlib.pyplot as plt
    from suite.report.kinds import Drawn
    fig, ax = plt.subplots()
    ax.scatter(record.scores.seed, record.scores.score)
    fig.savefig(path.with_suffix(".png"))
    fig.savefig(path.with_suffix(".pdf"))
    plt.close(fig)
    return Drawn(notes=[f"{len(record.scores)} final scores scattered"])


def test_a_figure_kind_joins_by_one_registry_row(tmp_path, monkeypatch):
    from conftest import write_finished_run as write_run
    from suite.matrix import experiment
    from suite.report.build import build_report
    rows = {**experiment.figure_kinds(), "scatter": {"draw": "test_architecture:draw_scatter_of_scores",
                                                     "description": "every final score against its seed"}}
    monkeypatch.setattr(experiment, "figure_kinds", lambda: rows)
    monkeypatch.setattr("suite.report.kinds.figure_kinds", lambda: rows)
    write_run(tmp_path / "results", "Hopper-v5", "td3", 0, [0, 100, 200, 300])
    chosen = experiment.parse({"matrix": [{"envs": ["Hopper-v5"], "methods": ["td3"]}],
                               "figures": [{"name": "fig_scatter", "kind": "scatter", "envs": ["Hopper-v5"]}]}, "mine")
    build_report(tmp_path / "results", chosen, tmp_path / "report")
    assert (tmp_path / "report" / "fig_scatter.png").stat().st_size > 0
    assert "1 final scores scattered" in (tmp_path / "report" / "README.md").read_text()


def test_no_test_module_imports_another():
    """Shared helpers live in conftest.py and tests/agents.py: a test module importing another runs (and
    collects) that module's tests' setup for nothing, and ties one file's rewrite to the other's."""
    found = []
    for path in sorted((ROOT / "tests").rglob("test_*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = [node.module or ""] if isinstance(node, ast.ImportFrom) else \
                [alias.name for alias in node.names] if isinstance(node, ast.Import) else []
            found += [f"{path.relative_to(ROOT)}:{node.lineno} imports {name}" for name in names
                      if name.split(".")[-1].startswith("test_")]
    assert not found, "\n".join(found)


def _runtime_imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import that runs: `if TYPE_CHECKING:` blocks (types for annotations) left out."""
    tree = ast.parse(path.read_text())
    typing_only = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                   and getattr(node.test, "id", None) == "TYPE_CHECKING" for n in ast.walk(node)}
    found = []
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom):
            found += [(node.lineno, node.module or "")]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
    return found


def test_report_sections_import_no_other_section_and_the_power_analysis_reads_no_store():
    """A section renders what suite.report.findings (or its own module) computes; one that imports another
    section couples their order and computes twice. The power analysis takes its record's scores and run
    costs, never the planner or the stores (issue 54)."""
    sections = ROOT / "suite" / "report" / "sections"
    crossing = [f"{path.name}:{line} imports {module}" for path in sorted(sections.glob("*.py"))
                for line, module in _runtime_imports(path) if module.startswith("suite.report.sections.")]
    assert not crossing, "\n".join(crossing)
    power = [f"power.py:{line} imports {module}" for line, module in
             _runtime_imports(ROOT / "suite" / "report" / "power.py")
             if module.startswith(("suite.matrix", "suite.run"))]
    assert not power, "\n".join(power)


def test_every_section_has_the_same_two_functions_and_the_report_runs_each_the_same_way():
    """build.py treats no section specially (issue 54): each module of suite/report/sections is in SECTIONS
    once, says whether it shows (`shows(record)`) and renders with `write(record, out)` alone; what one
    section needs of another's work comes from suite.report.findings, never as an extra argument."""
    import inspect
    from suite.report import build
    modules = {path.stem for path in (ROOT / "suite" / "report" / "sections").glob("*.py")} - {"__init__"}
    listed = [section.__name__.rsplit(".", 1)[-1] for section in build.SECTIONS]
    assert sorted(listed) == sorted(modules) and len(set(listed)) == len(listed)
    for section in build.SECTIONS:
        assert list(inspect.signature(section.shows).parameters) == ["record"], section.__name__
        assert list(inspect.signature(section.write).parameters) == ["record", "out"], section.__name__
    source = inspect.getsource(build.write)
    assert not any(f"{name}." in source for name in listed), "build.write names a section"
