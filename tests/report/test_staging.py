"""A report replaces the previous one in its folder: the previous report's files that it no longer writes go,
the folder's other files stay, and a manifest that names anything but the folder's own plain files (a path
outside it, a link) removes nothing."""

from __future__ import annotations

import json
import os

from suite.report.staging import MANIFEST, staged


def report(out, files: dict[str, str]) -> None:
    with staged(out) as folder:
        for name, text in files.items():
            (folder / name).parent.mkdir(parents=True, exist_ok=True)
            (folder / name).write_text(text)


def test_a_new_report_removes_the_old_reports_files_it_no_longer_writes_and_nothing_else(tmp_path):
    out = tmp_path / "report"
    report(out, {"README.md": "old", "fig_dropped.png": "x", "sub/table.csv": "a", "kept.csv": "1"})
    (out / "notes.txt").write_text("the user's own")
    report(out, {"README.md": "new", "kept.csv": "2"})
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) == \
        sorted([MANIFEST, "README.md", "kept.csv", "notes.txt"])
    assert (out / "README.md").read_text() == "new" and (out / "kept.csv").read_text() == "2"
    assert json.loads((out / MANIFEST).read_text()) == ["kept.csv", "README.md"]


def test_a_hostile_manifest_removes_nothing_outside_the_report_nor_through_a_link(tmp_path):
    out, outside = tmp_path / "report", tmp_path / "outside"
    outside.mkdir()
    (outside / "precious.txt").write_text("keep")
    report(out, {"README.md": "old"})
    os.symlink(outside, out / "linked")                       # a folder link inside the report
    os.symlink(outside / "precious.txt", out / "link.txt")    # a file link inside it
    (out / MANIFEST).write_text(json.dumps(["../outside/precious.txt", str(outside / "precious.txt"),
                                            "linked/precious.txt", "link.txt", "./README.md", 5, ""]))
    report(out, {"README.md": "new"})
    assert (outside / "precious.txt").read_text() == "keep"
    assert (out / "link.txt").is_symlink() and (out / "linked").is_symlink()


def test_a_manifest_replaced_by_a_link_is_neither_followed_nor_written_through(tmp_path):
    out, outside = tmp_path / "report", tmp_path / "elsewhere.json"
    outside.write_text(json.dumps(["README.md"]))
    report(out, {"README.md": "old"})
    (out / MANIFEST).unlink()
    os.symlink(outside, out / MANIFEST)
    report(out, {"README.md": "new"})
    assert json.loads(outside.read_text()) == ["README.md"] and not (out / MANIFEST).is_symlink()


def test_a_report_stopped_by_sigterm_leaves_no_staging_folder_and_the_previous_report(tmp_path):
    """SIGTERM (kill, a batch queue's stop) used to end the process where it stood, its staging folder left
    beside the report."""
    import signal
    import subprocess
    import sys
    import time
    from conftest import ROOT, write_finished_run
    results = tmp_path / "results"
    for seed in range(30):
        for algo in ("amtd", "td3"):
            write_finished_run(results, "Hopper-v5", algo, seed, [0, 100 + seed, 200, 300 + seed])
    out = tmp_path / "report"
    out.mkdir()
    (out / "README.md").write_text("the previous report\n")
    process = subprocess.Popen([sys.executable, "-m", "suite", "report", "--results", str(results), "--out", str(out)],
                               cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".report.staging-*")) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.02)
    process.send_signal(signal.SIGTERM)
    process.communicate(timeout=120)
    assert process.returncode != 0
    assert not list(tmp_path.glob(".report.staging-*"))
    assert (out / "README.md").read_text() == "the previous report\n"
