"""A results directory cannot make the suite write outside it through a link, nor exhaust or hang a reader
with a special file: links and special files where a run's file or folder belongs are refused, by name."""

import json
import os
from pathlib import Path

import pytest

from conftest import suite_cli
from conftest import ARGS, ENV, STEPS, stopped_run


def done_run(results: Path) -> Path:
    assert suite_cli("run", *ARGS, "--results", str(results)).returncode == 0
    return results / "smoke" / ENV / "td3" / "seed-0"


def test_a_lock_linked_to_a_file_outside_is_never_written_even_for_a_done_run(tmp_path):
    run_dir = done_run(tmp_path / "results")
    outside = tmp_path / "precious.txt"
    outside.write_text("keep me\n")
    (run_dir / ".lock").unlink(missing_ok=True)
    (run_dir / ".lock").symlink_to(outside)
    result = suite_cli("run", *ARGS, "--results", str(tmp_path / "results"))
    assert outside.read_text() == "keep me\n"
    assert result.returncode == 1 and ".lock is a symbolic link" in result.stderr



@pytest.mark.parametrize("linked", ["videos/eval.mp4", "videos"])
def test_eval_never_writes_its_video_through_a_link_in_the_run(tmp_path, linked):
    """`suite eval RUN --video` writes RUN/videos/eval.mp4: a run whose video (or its folder) links to a file
    of yours is refused before anything is played, and that file is left as it was."""
    run_dir = done_run(tmp_path / "results")
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "eval.mp4").write_text("keep me\n")
    (run_dir / "videos").mkdir()
    target = outside / "eval.mp4" if linked == "videos/eval.mp4" else outside
    if linked == "videos":
        (run_dir / "videos").rmdir()
    (run_dir / linked).symlink_to(target)
    result = suite_cli("eval", str(run_dir), "--video", "--episodes", "1")
    assert result.returncode == 1 and f"{linked} is a symbolic link" in result.stderr, result.stderr
    assert (outside / "eval.mp4").read_text() == "keep me\n" and [p.name for p in outside.iterdir()] == ["eval.mp4"]

@pytest.mark.parametrize("linked", ["checkpoint", "checkpoint/agent/replay", "run directory", "replay file"])
def test_a_resumed_run_never_writes_through_a_linked_folder_or_file(tmp_path, linked):
    results = tmp_path / "results"
    run_dir = stopped_run(results)
    outside = tmp_path / "outside"
    if linked == "run directory":
        run_dir.rename(outside)
        run_dir.symlink_to(outside, target_is_directory=True)
    elif linked == "replay file":
        replay = next((run_dir / "checkpoint" / "agent" / "replay").glob("*.npy"))
        outside.mkdir()
        os.replace(replay, outside / replay.name)
        replay.symlink_to(outside / replay.name)
    else:
        (run_dir / linked).rename(outside)
        (run_dir / linked).symlink_to(outside, target_is_directory=True)
    before = {p: p.stat().st_mtime_ns for p in outside.rglob("*")}
    result = suite_cli("run", *ARGS, "--results", str(results))
    assert result.returncode == 1 and "is a symbolic link" in result.stderr, result.stderr
    assert {p: p.stat().st_mtime_ns for p in outside.rglob("*")} == before


def test_a_status_linked_to_dev_zero_or_a_fifo_is_corrupt_not_read(tmp_path):
    results = tmp_path / "results"
    run_dir = done_run(results)
    (run_dir / "status.json").unlink()
    (run_dir / "status.json").symlink_to("/dev/zero")
    status = suite_cli("status", "--results", str(results))
    assert "symbolic link" in status.stderr
    (run_dir / "status.json").unlink()
    os.mkfifo(run_dir / "status.json")
    status = suite_cli("status", "--results", str(results))
    assert "is a FIFO" in status.stderr
    rerun = suite_cli("run", *ARGS, "--results", str(results))
    assert rerun.returncode == 1 and "is a FIFO" in rerun.stderr


def test_a_stored_file_over_its_size_cap_is_not_read(tmp_path):
    from suite.run import store
    big = tmp_path / "status.json"
    big.write_bytes(b" " * (store.MAX_BYTES[".json"] + 1))
    with pytest.raises(store.UnreadableFile, match="larger than"):
        store.read_json(big)
    big.write_text(json.dumps({"state": "done"}))
    assert store.read_json(big) == {"state": "done"}


def test_one_bad_file_makes_its_run_corrupt_named_and_counted_never_a_crash_nor_a_number(tmp_path):
    """Copies of one finished run, each with one bad file: a status that is a list, a string or names no state;
    an eval.csv with text, inf or NaN in its return column or without it; a config.json naming another
    environment than its directory. `suite status` counts and names every one as corrupt (json too), the
    report excludes each with its reason and computes its tables from the good run alone."""
    import shutil
    import pandas as pd
    results = tmp_path / "results"
    at_profile_budget = [a for a in ARGS if a not in ("--steps", str(STEPS))]      # so that the report counts it
    assert suite_cli("run", *at_profile_budget, "--results", str(results)).returncode == 0
    good = results / "smoke" / ENV / "td3" / "seed-0"
    eval_text = (good / "eval.csv").read_text()
    header, first, *rest = eval_text.splitlines()
    column = header.split(",").index("return_mean")
    def with_return(value):
        cells = rest[-1].split(",")
        cells[column] = value
        return "\n".join([header, first, *rest[:-1], ",".join(cells)]) + "\n"
    bad = {1: ("status.json", "[1, 2]"), 2: ("status.json", '"done"'), 3: ("status.json", '{"env_steps": 5}'),
           4: ("eval.csv", with_return("lots")), 5: ("eval.csv", with_return("inf")), 6: ("eval.csv", with_return("nan")),
           7: ("eval.csv", eval_text.replace("return_mean", "return_avg")), 8: ("config.json", None)}
    for seed, (name, text) in bad.items():
        copy = good.parent / f"seed-{seed}"
        shutil.copytree(good, copy, ignore=shutil.ignore_patterns("checkpoint", ".lock"))
        config = json.loads((copy / "config.json").read_text())
        config["run"]["seed"] = seed
        if name == "config.json":
            config["run"]["env"] = "Hopper-v5"
        (copy / "config.json").write_text(json.dumps(config))
        if text is not None:
            (copy / name).write_text(text)
    status = suite_cli("status", "--results", str(results), "--format", "json")
    states = {Path(r["path"]).name: (r["state"], r["reason"]) for r in json.loads(status.stdout)}
    assert states["seed-0"][0] == "done" and "Traceback" not in status.stderr
    assert all(states[f"seed-{s}"][0] == "corrupt" for s in bad), [k for k, v in states.items() if v[0] != "corrupt"]
    assert "names no state" in states["seed-3"][1] and "not a finite number" in states["seed-5"][1]
    assert "no return_mean column" in states["seed-7"][1] and "env 'Hopper-v5'" in states["seed-8"][1]
    summary = suite_cli("status", "--results", str(results))
    assert "9" in summary.stdout and "corrupt" in summary.stdout
    report = suite_cli("report", "--results", str(results), "--profile", "smoke", "--out", str(tmp_path / "r"))
    assert report.returncode == 0 and "Traceback" not in report.stderr, report.stderr
    readme = (tmp_path / "r" / "README.md").read_text()
    assert all(f"td3/seed-{s}: corrupt" in readme for s in bad)
    table = pd.read_csv(tmp_path / "r" / "table1.csv")
    assert table.query("env == @ENV and algo == 'td3'")["seeds"].item() == 1


@pytest.mark.parametrize("name", ["td3\u202eevil", "td3\u200b", "\ufefftd3"])
def test_a_name_with_an_invisible_or_direction_changing_character_is_refused(tmp_path, name):
    result = suite_cli("run", "--algo", "td3", "--env", ENV, "--name", name, "--steps", "200",
                       "--results", str(tmp_path / "results"))
    assert result.returncode == 2 and "invisible or direction-changing character" in result.stderr
    assert not (tmp_path / "results").exists() or not any((tmp_path / "results").rglob("config.json"))


def test_escape_sequences_in_stored_text_reach_neither_the_terminal_nor_the_report(tmp_path):
    from conftest import write_finished_run as write_run
    from suite.run import store
    results = tmp_path / "results"
    write_run(results, "Hopper-v5", "td3", 0, [0, 100, 200, 300])
    run_dir = results / "quick" / "Hopper-v5" / "td3" / "seed-0"
    config = json.loads((run_dir / "config.json").read_text())
    config["run"].update(profile="quick", env="Hopper-v5", seed=0)
    store.write_json(run_dir / "config.json", config)
    store.write_json(run_dir / "status.json", {"state": "failed", "reason": "boom\u001b[2J\ncleared | row"})
    status = suite_cli("status", "--results", str(results), "--full")
    assert "\u001b" not in status.stdout and "boom" in status.stdout
    suite_cli("report", "--results", str(results), "--out", str(tmp_path / "r"), check=True)
    readme = (tmp_path / "r" / "README.md").read_text()
    line = next(l for l in readme.splitlines() if "boom" in l)
    assert "\u001b" not in readme and "cleared" in line
