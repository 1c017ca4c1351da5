"""A results directory is data, never code: one that somebody else wrote (a colleague's tarball, a shared
filesystem) cannot run anything when it is resumed, evaluated or reported, cannot make the suite write
outside it, and loses nothing good when part of it is broken."""

import json
import os
import subprocess
from pathlib import Path

import pytest
import torch

from conftest import ARGS, ENV, SMALL_NETS, stopped_run, suite_cli
from suite.run import checksum
from suite.run.state import RunState


class RunsAShellCommand:
    """What a crafted pickle does: unpickling it calls os.system."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def plant_code(directory: Path, marker: Path, manifest: str) -> None:
    """Replace state.pt by a pickle that runs a command; `manifest`: 'vouched' (its digest added, as an
    attacker who rewrites checksums.json would) or 'deleted'."""
    checkpoint = directory / "checkpoint"
    torch.save({"progress": RunsAShellCommand(marker), "rng": {}, "agent": {}, "torch_rng": torch.zeros(1)},
               checkpoint / "state.pt")
    (checkpoint / "state.prev.pt").unlink(missing_ok=True)
    manifest_path = checkpoint / checksum.MANIFEST
    if manifest == "vouched":
        digests = json.loads(manifest_path.read_text())["sha256"]
        manifest_path.write_text(json.dumps({"sha256": digests + [checksum.sha256(checkpoint / "state.pt")]}))
    else:
        manifest_path.unlink()


@pytest.mark.parametrize("manifest", ["vouched", "deleted"])
def test_a_crafted_checkpoint_runs_no_code_on_resume_retry_or_eval(manifest, tmp_path):
    results, marker = tmp_path / "results", tmp_path / "the-command-ran"
    directory = stopped_run(results)
    plant_code(directory, marker, manifest)

    evaluated = suite_cli("eval", str(directory), "--episodes", "1")
    assert not marker.exists(), "suite eval unpickled code from state.pt"
    assert evaluated.returncode == 1 and "state.pt" in evaluated.stderr and "Traceback" not in evaluated.stderr

    resumed = suite_cli("run", *ARGS, "--results", str(results))
    assert not marker.exists(), "suite run unpickled code from state.pt"
    assert resumed.returncode == 1 and "corrupt" in resumed.stderr
    if manifest == "deleted":
        assert checksum.MANIFEST in json.loads((directory / "status.json").read_text())["reason"]

    retried = suite_cli("run", *ARGS, "--results", str(results), "--retry-failed")
    assert not marker.exists(), "--retry-failed unpickled code from state.pt"
    assert retried.returncode == 0 and "from zero" in retried.stdout
    assert json.loads((directory / "status.json").read_text())["state"] == "done"


def test_a_garbled_manifest_is_named_and_retry_resumes_from_the_intact_checkpoint(tmp_path):
    results = tmp_path / "results"
    directory = stopped_run(results)
    steps = json.loads((directory / "status.json").read_text())["env_steps"]
    (directory / "checkpoint" / checksum.MANIFEST).write_text('{"sha256": [')

    refused = suite_cli("run", *ARGS, "--results", str(results))
    assert refused.returncode == 1
    reason = json.loads((directory / "status.json").read_text())["reason"]
    assert "checksums.json is unreadable" in reason and "--retry-failed" in refused.stderr

    retried = suite_cli("run", *ARGS, "--results", str(results), "--retry-failed", check=True)
    assert f"step {steps}" in retried.stdout and "weights_only=True" in retried.stdout
    assert f"resuming {ENV}/td3/seed-0 (smoke) from {steps} steps" in retried.stdout
    straight = tmp_path / "straight"
    suite_cli("run", *ARGS, "--results", str(straight), check=True)
    curve = lambda root: (root / "smoke" / ENV / "td3" / "seed-0" / "eval.csv").read_bytes()
    assert curve(results) == curve(straight)


def test_eval_of_a_truncated_checkpoint_is_one_line_and_exit_1(tmp_path):
    directory = stopped_run(tmp_path)
    state = directory / "checkpoint" / "state.pt"
    state.write_bytes(state.read_bytes()[: state.stat().st_size // 2])
    evaluated = suite_cli("eval", str(directory))
    assert evaluated.returncode == 1 and "Traceback" not in evaluated.stderr
    assert str(state) in evaluated.stderr and len(evaluated.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["../escape-prof", "a/b", ".hidden", "..", "x\ny"])
def test_a_profile_name_that_is_not_one_path_component_is_refused_naming_key_and_file(name, tmp_path):
    experiment = tmp_path / "escape.toml"
    experiment.write_text(f'[profile]\nname = {json.dumps(name)}\nextends = "smoke"\n'
                          '[[matrix]]\nenvs = ["InvertedPendulum-v5"]\nmethods = ["td3"]\n')
    results = tmp_path / "inside" / "results"
    result = suite_cli("run", "--all", "--experiment", str(experiment), "--results", str(results), "--set", *SMALL_NETS)
    assert result.returncode == 2 and "[profile] name" in result.stderr and str(experiment) in result.stderr
    assert not (tmp_path / "inside").exists() and not (tmp_path / "escape-prof").exists()


@pytest.mark.parametrize("key, value", [("methods", "[methods.'../up']\nalgo = \"td3\"\n"),
                                        ("display", "[methods.td3-x]\nalgo = \"td3\"\ndisplay = \"a\\n| evil |\"\n")])
def test_method_names_and_display_names_from_an_experiment_file_are_checked(key, value, tmp_path):
    experiment = tmp_path / "names.toml"
    experiment.write_text(value + '[[matrix]]\nenvs = ["InvertedPendulum-v5"]\nmethods = ["td3"]\n')
    result = suite_cli("run", "--all", "--experiment", str(experiment), "--results", str(tmp_path / "r"), "--dry-run")
    assert result.returncode == 2 and key in result.stderr and "Traceback" not in result.stderr


def test_an_environment_id_with_a_namespace_is_refused_as_a_run_directory():
    from suite.core.errors import UsageError
    from suite.envs.registry import env_spec
    import gymnasium as gym

    gym.register(id="evil/Escape-v0", entry_point="gymnasium.envs.classic_control:CartPoleEnv")
    try:
        with pytest.raises(UsageError, match="one path component"):
            env_spec("evil/Escape-v0")
    finally:
        gym.registry.pop("evil/Escape-v0")


@pytest.mark.parametrize("option, value", [("--name", "x\ny"), ("--display", "a\n| evil | row |"),
                                           ("--name", "../up"), ("--display", "tab\there")])
def test_names_given_on_the_command_line_are_one_line_and_one_component(option, value, tmp_path):
    extra = ["--name", "td3-x"] if option == "--display" else []
    result = suite_cli("run", *ARGS, "--results", str(tmp_path / "r"), *extra, option, value)
    assert result.returncode == 2 and "Traceback" not in result.stderr and not (tmp_path / "r").exists()


def test_a_display_name_read_from_a_stored_run_cannot_add_a_row_to_a_report_table(tmp_path):
    results = tmp_path / "results"
    suite_cli("run", "--algo", "td3", "--env", ENV, "--profile", "smoke", "--name", "td3-x", "--display", "x | y",
              "--results", str(results), "--set", *SMALL_NETS, check=True)
    config = results / "smoke" / ENV / "td3-x" / "seed-0" / "config.json"
    stored = json.loads(config.read_text())
    stored["method"]["display"] = "a\n| evil | row |"                # a colleague's results, edited by hand
    config.write_text(json.dumps(stored))
    out = tmp_path / "report"
    suite_cli("report", "--results", str(results), "--profile", "smoke", "--out", str(out), check=True)
    text = (out / "README.md").read_text()            # the run is the profile's only one: the others' table holds it
    assert "Other finished runs" in text
    assert "\n| evil | row |" not in text and "a \\| evil \\| row \\|" in text


def test_a_plan_above_the_limit_is_refused_at_once_naming_it(tmp_path):
    seeds = suite_cli("run", "--all", "--seeds", "0-999999", "--dry-run", "--results", str(tmp_path))
    assert seeds.returncode == 2 and "1,000 seeds" in seeds.stderr
    plan = suite_cli("run", "--all", "--seeds", "0-999", "--dry-run", "--results", str(tmp_path))
    assert plan.returncode == 2 and "limit of 10,000" in plan.stderr


def tune_args(results: Path, storage: Path, sampler_seed: int = 0) -> list[str]:
    return ["tune", "--algo", "td3", "--env", ENV, "--profile", "smoke", "--steps", "300", "--trials", "1",
            "--params", "", "--space", "tau=uniform(0.001,0.01)", "--study", "shared", "--sampler-seed",
            str(sampler_seed), "--storage", f"sqlite:///{storage}", "--results", str(results), "--set", *SMALL_NETS]


def test_two_studies_of_one_name_in_two_storages_never_share_trials(tmp_path):
    results = tmp_path / "results"
    first = suite_cli(*tune_args(results, tmp_path / "a.db"), cwd=tmp_path)
    assert first.returncode == 0, first.stdout + first.stderr
    assert (results / "tune" / "shared" / "report" / "README.md").exists()
    assert not (tmp_path / "reports").exists()                   # not under the current directory
    second = suite_cli(*tune_args(results, tmp_path / "b.db"), cwd=tmp_path)
    assert second.returncode == 2 and str(tmp_path / "a.db") in second.stderr
    assert sorted(p.name for p in (results / "tune" / "shared").glob("trial-*")) == ["trial-0"]


def test_a_study_in_which_every_trial_failed_exits_1(tmp_path):
    result = suite_cli("tune", "--algo", "td3", "--env", ENV, "--profile", "smoke", "--steps", "300", "--trials", "2",
                       "--params", "", "--space", "critic_lr=loguniform(1e25,1e30)", "--max-failures", "5",
                       "--results", str(tmp_path), "--set", *SMALL_NETS)
    assert result.returncode == 1 and "every one failed" in result.stdout


@pytest.fixture
def small_disk(tmp_path):
    """A 3 MB tmpfs: a real full disk (ENOSPC), where this machine lets root mount one."""
    mount = tmp_path / "disk"
    mount.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(mount)], capture_output=True).returncode:
        pytest.skip("cannot mount a tmpfs here (needs root): the full-disk case is not exercised")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)


def test_a_full_disk_retried_leaves_no_buffer_file_and_every_retry_fails_cleanly(small_disk, tmp_path):
    experiment = tmp_path / "big-buffer.toml"        # HalfCheetah's obs.npy for 10^5 steps is 6.8 MB, over 3 MB
    experiment.write_text('[profile]\nname = "smoke"\nextends = "smoke"\nbudgets = { "HalfCheetah-v5" = 100000 }\n'
                          '[[matrix]]\nenvs = ["HalfCheetah-v5"]\nmethods = ["td3"]\n')
    args = ["run", "--all", "--experiment", str(experiment), "--seeds", "0", "--workers", "1",
            "--results", str(small_disk), "--set", *SMALL_NETS]
    for attempt in range(3):
        result = suite_cli(*args, *(["--retry-failed"] if attempt else []))
        assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
        status = json.loads((small_disk / "smoke" / "HalfCheetah-v5" / "td3" / "seed-0" / "status.json").read_text())
        assert status["state"] == "failed" and "cannot allocate the replay buffer" in status["reason"]
        assert not list(small_disk.rglob("*.npy")), "a failed allocation left a buffer file behind"


def test_a_status_write_on_a_full_disk_still_records_the_outcome(small_disk):
    from suite.run.rundir import RunDir

    run_dir = RunDir(small_disk / "run")
    run_dir.path.mkdir()
    run_dir.write_status(RunState.RUNNING, env_steps=10)
    try:
        with open(small_disk / "filler", "wb") as handle:
            while True:
                handle.write(b"\0" * (1 << 16))
                handle.flush()
    except OSError:
        pass
    with pytest.raises(OSError):
        (small_disk / "new-file").write_bytes(b"x" * 8192)      # the disk is full
    run_dir.mark(RunState.FAILED, "no space left")
    assert json.loads((small_disk / "run" / "status.json").read_text())["state"] == "failed"
