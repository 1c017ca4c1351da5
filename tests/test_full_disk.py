"""A full disk is one line naming what could not be written, exit 1; a run it stops stays resumable and a
report it stops leaves the previous one intact. A file-size limit (RLIMIT_FSIZE, EFBIG) stands in for it."""

import resource
import signal
import subprocess
import sys

from conftest import ROOT, suite_cli, write_finished_run

SMALL = ["--set", "actor_hidden=[16]", "critic_hidden=[16]"]
RUN = ["run", "--algo", "td3", "--env", "InvertedPendulum-v5", "--profile", "smoke", "--checkpoint-every", "0", *SMALL]


def limited(args: list[str], limit: int) -> subprocess.CompletedProcess:
    def small_files():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return subprocess.run([sys.executable, "-m", "suite", *args], cwd=ROOT, capture_output=True, text=True,
                          preexec_fn=small_files, timeout=600)


def test_a_run_whose_checkpoint_cannot_be_written_says_the_disk_is_full_and_resumes_later(tmp_path):
    """The replay arrays (16 kB) fit under 18 kB, the checkpoint (19 kB) does not: torch.save's RuntimeError
    ('basic_ios::clear: iostream error' here, 'enforce fail at inline_container.cc' elsewhere) is named for what
    it is, with the file."""
    result = limited([*RUN, "--results", str(tmp_path)], 18_000)
    assert result.returncode == 1, result.stdout + result.stderr
    assert "the disk is full writing " in result.stderr and "state.pt" in result.stderr
    assert "iostream" not in result.stderr.split("(")[0] and "Traceback" not in result.stderr
    retried = suite_cli(*RUN, "--results", str(tmp_path), "--retry-failed")
    assert retried.returncode == 0 and "done:" in retried.stdout, retried.stdout + retried.stderr


def test_a_report_on_a_full_disk_is_one_line_and_the_previous_report_stays(tmp_path):
    for seed in range(3):
        write_finished_run(tmp_path / "results", "Hopper-v5", "td3", seed, [0, 100, 200, 300])
    args = ["report", "--results", str(tmp_path / "results"), "--out", str(tmp_path / "report")]
    suite_cli(*args, check=True)
    before = (tmp_path / "report" / "README.md").read_text()
    result = limited(args, 2_000)
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "the disk is full writing" in result.stderr
    assert (tmp_path / "report" / "README.md").read_text() == before
    assert not [p for p in tmp_path.iterdir() if ".staging-" in p.name]
