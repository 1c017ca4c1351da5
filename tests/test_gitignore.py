"""What the suite writes by default stays out of git whatever the experiment or profile is named, and what the
repository tracks (the committed studies) is never ignored."""

import shutil
import subprocess
import uuid

import pytest

from conftest import ROOT, SMALL_NETS, suite_cli

pytestmark = pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(),
                                reason="needs the repository's git checkout")


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout


def test_no_tracked_file_is_ignored():
    """A committed study whose folder .gitignore does not list would be ignored: its next run or report would
    silently stay out of git."""
    assert git("ls-files", "--cached", "--ignored", "--exclude-standard") == ""


def test_an_experiment_with_its_own_profile_leaves_git_status_clean(tmp_path):
    """Run and report an experiment whose profile and name git has never seen, at the default places
    (results/<profile>/ and reports/<experiment>/ of the repository): nothing shows in `git status`."""
    name = f"gitignore-check-{uuid.uuid4().hex[:8]}"
    experiment = tmp_path / f"{name}.toml"
    experiment.write_text(f'profile = {{ name = "{name}", extends = "smoke", budgets = {{ "Pendulum-v1" = 300 }} }}\n'
                          '[[matrix]]\nenvs = ["Pendulum-v1"]\nmethods = ["td3"]\n')
    written = [ROOT / "results" / name, ROOT / "reports" / name]
    try:
        suite_cli("run", "--all", "--experiment", str(experiment), "--workers", "1", "--set", *SMALL_NETS, check=True)
        suite_cli("report", "--experiment", str(experiment), check=True)
        assert all(path.is_dir() for path in written)
        assert git("status", "--porcelain", "--untracked-files=all", "--", *map(str, written)) == ""
    finally:
        for path in written:
            shutil.rmtree(path, ignore_errors=True)
