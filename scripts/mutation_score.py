"""Mutation score of the test suite over the modules where a wrong line changes a number (mutmut).

mutmut (a `dev` dependency) plants one plausible bug at a time (a flipped comparison, a changed constant, a
dropped call) in the modules of `[tool.mutmut] only_mutate` in pyproject.toml and runs the fast tests
listed there that reach the mutated function; a mutant that no test fails on "survived". This script runs
it in a scratch copy of the repository's tracked files (so the work tree gets no `mutants/` and a study
running from it is not disturbed), optionally narrowed to some of the modules, and prints the score and
every survivor, the lines that docs/mutation.md records. Tests that run the CLI in a subprocess are skipped
(SUITE_IN_PROCESS_TESTS_ONLY): mutmut maps a test to the functions it reaches in its own process only, so
they would run in its clean and stats passes and never for a mutant.

    python scripts/mutation_score.py --children 2                       # every scoped module
    python scripts/mutation_score.py --only "suite/report/*" --children 1
    python scripts/mutation_score.py --only "suite/run/store.py" --tests tests/run/test_store_reads.py

`--tests` narrows the tests too, for a module that slow end-to-end tests reach (every mutant runs each test
that reaches its function, and a survivor runs all of them).
"""

from __future__ import annotations

import argparse
import ast
import difflib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def scratch_copy(target: Path) -> None:
    """The tracked files (with their uncommitted edits) under `target`."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout.split(b"\0")
    for name in filter(None, (f.decode() for f in files)):
        if name.startswith(("results/", "reports/")):
            continue
        source = ROOT / name
        if source.is_file():
            (target / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target / name)


def narrowed(pyproject: str, key: str, values: list[str]) -> str:
    """pyproject.toml with the `[tool.mutmut]` list `key` replaced by `values`."""
    listed = "[" + ", ".join(json.dumps(v) for v in values) + "]"
    return re.sub(rf"{key} = \[[^\]]*\]", lambda _: f"{key} = {listed}", pyproject, count=1)


def mutant_changes(mutants: Path) -> dict[str, str]:
    """Mutant name → its changed lines ("- old | + new"), read from the mutated copies mutmut writes (every
    variant is a function `<name>__mutmut_<n>` beside `<name>__mutmut_orig`): one pass over the files
    instead of one `mutmut show` process per survivor."""
    changes: dict[str, str] = {}
    for path in mutants.rglob("*.py"):
        if "tests" in path.relative_to(mutants).parts:
            continue
        source = path.read_text()
        module = ".".join(path.relative_to(mutants).with_suffix("").parts)
        functions = {node.name: ast.get_source_segment(source, node).splitlines()[1:]
                     for node in ast.walk(ast.parse(source))
                     if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and "__mutmut_" in node.name}
        for name, body in functions.items():
            base, _, number = name.rpartition("__mutmut_")
            original = functions.get(f"{base}__mutmut_orig")
            if number == "orig" or original is None:
                continue
            diff = [line for line in difflib.unified_diff(original, body, lineterm="", n=0)
                    if line[:1] in "+-" and not line.startswith(("+++", "---"))]
            changes[f"{module}.{name}"] = " | ".join(f"{line[0]} {line[1:].strip()}" for line in diff)
    return changes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", action="append", help="glob of modules to mutate (repeatable); default: all scoped")
    parser.add_argument("--tests", action="append",
                        help="test file or node id to run against the mutants (repeatable); default: pyproject's list")
    parser.add_argument("--children", type=int, default=1, help="mutants tested at once (default 1)")
    parser.add_argument("--keep", type=Path, help="copy the mutants/ directory (mutmut's results) here")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="mutation-") as scratch:
        work = Path(scratch)
        scratch_copy(work)
        config = (work / "pyproject.toml").read_text()
        if args.only:
            config = narrowed(config, "only_mutate", args.only)
        if args.tests:
            config = narrowed(config, "pytest_add_cli_args_test_selection", args.tests)
        (work / "pyproject.toml").write_text(config)
        scope = tomllib.loads(config)["tool"]["mutmut"]["only_mutate"]
        started = time.monotonic()
        run = subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", str(args.children)], cwd=work,
                             capture_output=True, text=True, env={**os.environ, "SUITE_IN_PROCESS_TESTS_ONLY": "1"})
        results = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=work,
                                 capture_output=True, text=True)
        if run.returncode != 0 and not results.stdout.strip():
            print(run.stdout[-4000:], run.stderr[-4000:], sep="\n")
            return 1
        states: dict[str, str] = {}
        for line in results.stdout.splitlines():
            name, _, state = line.strip().rpartition(": ")
            if name:
                states[name] = state
        if args.keep:
            shutil.copytree(work / "mutants", args.keep, dirs_exist_ok=True)
        counts = {state: list(states.values()).count(state) for state in sorted(set(states.values()))}
        tested = counts.get("killed", 0) + counts.get("survived", 0) + counts.get("timeout", 0)
        killed = counts.get("killed", 0) + counts.get("timeout", 0)
        print(f"scope: {', '.join(scope)}")
        print(f"mutants: {len(states)} ({', '.join(f'{n} {s}' for s, n in counts.items())}); "
              f"{time.monotonic() - started:.0f} s")
        if tested:
            print(f"score: {killed} of {tested} killed ({100 * killed / tested:.1f}%)")
        changes = mutant_changes(work / "mutants")
        for name, state in sorted(states.items()):
            if state == "survived":
                print(f"survived {name}: {changes.get(name, '(its source was not found)')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
