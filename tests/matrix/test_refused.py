"""A run the matrix refuses (a link or a shared file in its directory) fails the matrix: exit 1, counted as
refused with its reason, never 'stopped' and exit 0."""

import subprocess

import pytest

from conftest import SMALL_NETS, suite_cli
from suite.core import config as cfg
from suite.run.runner import build_spec, execute
from suite.run.spec import RunRequest
from suite.run.state import RunState

EXPERIMENT = '[[matrix]]\nenvs = ["InvertedPendulum-v5"]\nmethods = ["td3"]\nseeds = [0]\nprofile = "smoke"\n'


def stopped_matrix_run(results):
    spec = build_spec("td3", "InvertedPendulum-v5", 0, "smoke", RunRequest(overrides=cfg.parse_assignments(SMALL_NETS),
                      checkpoint_every_s=0.0))
    asked = iter([False, True])
    assert execute(spec, results, stop_requested=lambda: next(asked, True)) == RunState.STOPPED
    return spec.key.directory(results)


@pytest.mark.parametrize("flags", [[], ["--retry-failed"]])
@pytest.mark.parametrize("hostile", ["symlinked lock", "hard-linked buffer"])
def test_a_refused_run_makes_the_matrix_exit_1_with_its_reason(tmp_path, flags, hostile):
    experiment = tmp_path / "one.toml"
    experiment.write_text('profile = "smoke"\n' + EXPERIMENT.replace('profile = "smoke"\n', ""))
    results = tmp_path / "results"
    run_dir = stopped_matrix_run(results)
    outside = tmp_path / "outside.txt"
    outside.write_text("keep me\n")
    if hostile == "symlinked lock":
        (run_dir / ".lock").unlink(missing_ok=True)
        (run_dir / ".lock").symlink_to(outside)
        words = "symbolic link"
    else:
        buffer = next((run_dir / "checkpoint").rglob("obs.npy"))
        subprocess.run(["cp", "-al", str(buffer), str(tmp_path / "copy.npy")], check=True)
        words = "hard link shared with another file"
    result = suite_cli("run", "--all", "--experiment", str(experiment), "--results", str(results), "--workers", "1",
                       "--set", *SMALL_NETS, *flags)
    assert result.returncode == 1, result.stdout + result.stderr
    assert "1 refused" in result.stdout and "stopped" not in result.stdout.split("states:")[1].splitlines()[0]
    assert words in result.stderr and "Traceback" not in result.stderr
    assert outside.read_text() == "keep me\n"


@pytest.mark.xdist_group("ray")                 # test_ray's `ray stop --force` would stop its Ray
def test_under_ray_a_refused_run_is_named_with_the_reason_its_worker_gave(tmp_path):
    pytest.importorskip("ray", reason="Ray is an optional extra: pip install -e '.[ray]'")
    experiment = tmp_path / "one.toml"
    experiment.write_text('profile = "smoke"\n' + EXPERIMENT.replace('profile = "smoke"\n', ""))
    results = tmp_path / "results"
    run_dir = stopped_matrix_run(results)
    buffer = next((run_dir / "checkpoint").rglob("obs.npy"))
    subprocess.run(["cp", "-al", str(buffer), str(tmp_path / "copy.npy")], check=True)
    result = suite_cli("run", "--all", "--experiment", str(experiment), "--results", str(results), "--executor", "ray",
                       "--set", *SMALL_NETS)
    assert result.returncode == 1, result.stdout + result.stderr
    assert "1 refused" in result.stdout and "hard link shared with another file" in result.stderr
    assert "disappeared while the matrix ran" not in result.stderr
