"""scripts/mutation_score.py narrows mutmut's configuration to the modules and tests asked for, and nothing else."""

import importlib.util
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location("mutation_score", ROOT / "scripts" / "mutation_score.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_narrowing_replaces_one_list_of_the_projects_mutmut_table_and_keeps_the_other():
    """Catches: --tests replacing the modules (or the first list of the file), a value with regex
    metacharacters or a backslash mangled on its way into the file, the other keys lost."""
    script, text = _script(), (ROOT / "pyproject.toml").read_text()
    original = tomllib.loads(text)["tool"]["mutmut"]
    tests = ["tests/run/test_store_reads.py", r"tests/a\b.py::test_[x]"]
    narrowed = tomllib.loads(script.narrowed(text, "pytest_add_cli_args_test_selection", tests))["tool"]["mutmut"]
    assert narrowed["pytest_add_cli_args_test_selection"] == tests
    assert {k: v for k, v in narrowed.items() if k != "pytest_add_cli_args_test_selection"} == \
        {k: v for k, v in original.items() if k != "pytest_add_cli_args_test_selection"}
    modules = tomllib.loads(script.narrowed(text, "only_mutate", ["suite/run/store.py"]))["tool"]["mutmut"]
    assert modules["only_mutate"] == ["suite/run/store.py"]
    assert modules["pytest_add_cli_args_test_selection"] == original["pytest_add_cli_args_test_selection"]
