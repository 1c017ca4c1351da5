"""rerun recordings: what a run logs, read back with rerun's own reader; the `--rerun` and `suite view` edges."""

import collections

import pandas as pd
import rerun.chunk

from conftest import SMALL_NETS, suite_cli

RUN = ["run", "--algo", "amtd", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--steps", "1500"]


def rows_per_entity(path) -> dict[str, int]:
    rows = collections.Counter()
    for chunk in rerun.chunk.RrdReader(str(path)).stream():
        rows[chunk.entity_path] += chunk.num_rows
    return rows


def test_a_saved_recording_holds_the_curves_and_the_method_diagnostics(results):
    suite_cli(*RUN, "--results", str(results), "--rerun", "--set", *SMALL_NETS, check=True)
    run_dir = results / "smoke" / "InvertedPendulum-v5" / "amtd" / "seed-0"
    rows = rows_per_entity(run_dir / "run.rrd")
    evaluations, episodes = pd.read_csv(run_dir / "eval.csv"), pd.read_csv(run_dir / "episodes.csv")
    assert rows["/curves/eval/return"] == len(evaluations) == 4           # steps 0, 500, 1000, 1500
    assert rows["/curves/train/return"] == len(episodes)
    for entity in ("/agent/losses/critic", "/agent/losses/classifier", "/agent/td/abs_error",
                   "/agent/context/b2_on", "/agent/context/classifier_accuracy", "/agent/selection/mean_gap",
                   "/curves/speed/steps_per_second"):
        assert rows[entity] > 0, entity
    assert rows["/trace/score"] >= 1 and rows["/trace/kept"] == rows["/trace/score"]
    reader = rerun.chunk.RrdReader(str(run_dir / "run.rrd"))
    assert [r.recording_id for r in reader.recordings()] == ["InvertedPendulum-v5/amtd/seed-0"]
    assert len(reader.blueprints()) == 1                                   # the default layout travels along


def test_viewer_flags_are_checked_and_view_explains_itself_without_a_display(results):
    bad = suite_cli(*RUN, "--results", str(results), "--rerun-addr", "rerun+http://localhost:9876/proxy")
    assert bad.returncode == 2 and "--rerun" in bad.stderr and not results.exists()
    headless = suite_cli(*RUN, "--results", str(results), "--rerun", "spawn")
    assert headless.returncode == 2 and "no display" in headless.stderr and not results.exists()
    missing = suite_cli("view", str(results))
    assert missing.returncode == 2 and "no recording" in missing.stderr
    suite_cli(*RUN, "--steps", "500", "--results", str(results), "--rerun", "save", "--set", *SMALL_NETS, check=True)
    run_dir = results / "smoke" / "InvertedPendulum-v5" / "amtd" / "seed-0"
    view = suite_cli("view", str(run_dir))
    assert view.returncode == 0 and "run.rrd" in view.stdout


def test_view_refuses_a_recording_that_is_a_link_or_a_fifo(tmp_path):
    """A run directory from somebody else: its run.rrd linked elsewhere, or a FIFO that would hang the viewer,
    is named and not opened (exit 2), whatever the display."""
    import os
    for kind in ("link", "fifo"):
        run_dir = tmp_path / kind
        run_dir.mkdir()
        if kind == "link":
            (tmp_path / "elsewhere.rrd").write_bytes(b"")
            (run_dir / "run.rrd").symlink_to(tmp_path / "elsewhere.rrd")
        else:
            os.mkfifo(run_dir / "run.rrd")
        view = suite_cli("view", str(run_dir))
        said = "a symbolic link" if kind == "link" else "not a regular file"
        assert view.returncode == 2 and said in view.stderr and "opening" not in view.stdout, view.stderr
