"""Every start and resume of a run is recorded as a segment (commit, code, package versions, from which step),
and a run resumed under other package versions than it computed with says so before it resumes."""

import json
import shutil

import pytest

from suite.core.errors import UsageError
from suite.run import provenance
from suite.run.rundir import RunDir
from suite.run.runner import build_spec, execute
from suite.run.spec import RunRequest
from suite.run.state import RunState


def stopped_after_one_episode(tmp_path, same_versions=False):
    spec = build_spec("td3", "InvertedPendulum-v5", 0, "smoke", RunRequest(steps=600, checkpoint_every_s=0,
                      overrides={"actor_hidden": [16], "critic_hidden": [16]},
                      same_versions=same_versions))
    asked = iter([True])
    state = execute(spec, tmp_path, stop_requested=lambda: next(asked, False))
    assert state == RunState.STOPPED
    return spec, RunDir(spec.key.directory(tmp_path))


def test_each_start_and_resume_records_its_segment(tmp_path):
    spec, run_dir = stopped_after_one_episode(tmp_path)
    first, = run_dir.segments()
    assert first["start"] == 1 and first["from_step"] == 0 and first["packages"] == provenance.package_versions()
    assert {"commit", "code_digest", "changed_files", "host", "command"} <= first.keys()
    assert execute(spec, tmp_path) == RunState.DONE
    second = run_dir.segments()[1]
    assert second["start"] == 2 and second["from_step"] > 0
    assert second["from_step"] < json.loads((run_dir.path / "status.json").read_text())["env_steps"] == 600


def test_a_run_resumed_under_another_simulator_version_warns_naming_both(tmp_path, capsys):
    spec, run_dir = stopped_after_one_episode(tmp_path)
    segments = run_dir.segments()
    installed = segments[-1]["packages"]["mujoco"]
    segments[-1]["packages"]["mujoco"] = "3.0.0"
    run_dir.segments_path.write_text(json.dumps(segments))
    assert execute(spec, tmp_path) == RunState.DONE
    err = capsys.readouterr().err
    assert f"mujoco 3.0.0 → {installed}" in err and str(spec.key) in err


def test_same_versions_refuses_to_resume_under_another_torch(tmp_path):
    spec, run_dir = stopped_after_one_episode(tmp_path, same_versions=True)
    segments = run_dir.segments()
    segments[-1]["packages"]["torch"] = "1.0.0"
    run_dir.segments_path.write_text(json.dumps(segments))
    with pytest.raises(UsageError, match=r"torch 1\.0\.0 → .*--same-versions"):
        execute(spec, tmp_path)
    assert len(run_dir.segments()) == 1         # nothing resumed


def test_a_run_without_segments_is_compared_with_its_first_starts_versions(tmp_path, capsys):
    spec, run_dir = stopped_after_one_episode(tmp_path)
    run_dir.segments_path.unlink()
    config = json.loads(run_dir.config_path.read_text())
    config["provenance"]["packages"]["numpy"] = "1.0"
    run_dir.config_path.write_text(json.dumps(config))
    assert execute(spec, tmp_path) == RunState.DONE
    assert "numpy 1.0 → " in capsys.readouterr().err


def test_the_cpu_kernels_torch_dispatches_to_are_recorded_and_compared(tmp_path, capsys):
    """The same code and packages compute other numbers on AVX2 and AVX-512 kernels: a resume on other
    kernels warns like one under another package version."""
    spec, run_dir = stopped_after_one_episode(tmp_path)
    segments = run_dir.segments()
    here = segments[-1]["packages"][provenance.CPU_KERNELS]
    assert here == provenance.cpu_kernels() and here
    segments[-1]["packages"][provenance.CPU_KERNELS] = "ZARCH"
    run_dir.segments_path.write_text(json.dumps(segments))
    assert execute(spec, tmp_path) == RunState.DONE
    assert f"torch CPU kernels ZARCH → {here}" in capsys.readouterr().err


def test_a_run_whose_checkpoints_were_lost_restarts_as_a_new_run(tmp_path, capsys):
    """A machine not handed back keeps the run's tables (they are not ignored by git) but not its checkpoints:
    the restart from zero must not carry the lost attempt's segments, start count or tables along."""
    spec, run_dir = stopped_after_one_episode(tmp_path)
    reached = run_dir.status()["env_steps"]
    config = json.loads(run_dir.config_path.read_text())
    config["provenance"]["commit"] = "lost-attempt"
    run_dir.config_path.write_text(json.dumps(config))
    (run_dir.path / "traces").mkdir(exist_ok=True)
    (run_dir.path / "traces" / "episode-999.csv").write_text("step\n1\n")
    shutil.rmtree(run_dir.checkpoint)
    assert execute(spec, tmp_path) == RunState.DONE
    assert f"restarting from zero (it had reached step {reached}" in capsys.readouterr().out
    only, = run_dir.segments()
    assert only["start"] == 1 and only["from_step"] == 0 and run_dir.status()["starts"] == 1
    assert not (run_dir.path / "traces" / "episode-999.csv").exists()
    assert json.loads(run_dir.config_path.read_text())["provenance"]["commit"] != "lost-attempt"
