"""Hard links: O_NOFOLLOW stops symbolic links only. A lock hard-linked to a file outside, or a run copied with
`cp -al` (whose files share inodes with the original), is refused by name before anything is written."""

import subprocess

from conftest import suite_cli
from conftest import ARGS, stopped_run


def snapshot(path):
    return {p: p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def test_a_lock_hard_linked_to_a_file_outside_is_never_written(tmp_path):
    run_dir = stopped_run(tmp_path / "results")
    outside = tmp_path / "precious.txt"
    outside.write_text("keep me\n")
    (run_dir / ".lock").unlink(missing_ok=True)
    (run_dir / ".lock").hardlink_to(outside)
    result = suite_cli("run", *ARGS, "--results", str(tmp_path / "results"))
    assert outside.read_text() == "keep me\n"
    assert result.returncode == 1 and "is a hard link shared with another file" in result.stderr


def test_a_run_copied_with_shared_inodes_is_refused_and_the_original_is_untouched(tmp_path):
    original = stopped_run(tmp_path / "original")
    (original / ".lock").unlink(missing_ok=True)
    copy = tmp_path / "copy"
    subprocess.run(["cp", "-al", str(tmp_path / "original"), str(copy)], check=True)
    before = snapshot(original)
    result = suite_cli("run", *ARGS, "--results", str(copy))
    assert result.returncode == 1 and "hard link shared with another file" in result.stderr
    assert "cp -a" in result.stderr
    assert snapshot(original) == before
