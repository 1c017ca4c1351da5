"""The checkpoint module in one process: what a checkpoint holds and refuses, which file a run resumes from,
and what `--retry-failed` does with each kind of damage. Each test names the bug it would catch (the CLI's
resume and fault tests exercise the same code from outside, where mutation testing cannot see it)."""

import json

import numpy as np
import pytest
import torch

from suite.run import checkpoint, checksum
from suite.run.checkpoint import LATEST, PREVIOUS, CorruptCheckpoint
from suite.run.rundir import RunDir


def save_at(directory, step: int, rng: np.random.Generator) -> None:
    checkpoint.save(directory, {"env_steps": step, "episodes": step // 10}, {"weights": torch.full((2,), float(step))},
                    rng)


def test_a_save_keeps_the_previous_checkpoint_and_a_read_gets_the_latest_back(tmp_path):
    """Catches: the previous checkpoint overwritten before the new one is complete, or the names swapped."""
    rng = np.random.default_rng(0)
    save_at(tmp_path, 100, rng)
    save_at(tmp_path, 200, rng)
    assert checkpoint.latest(tmp_path) == tmp_path / LATEST
    assert checkpoint.read(tmp_path / LATEST)["progress"]["env_steps"] == 200
    assert checkpoint.read(tmp_path / PREVIOUS)["progress"]["env_steps"] == 100
    assert not list(tmp_path.glob(".*.tmp"))


def test_restore_puts_back_the_agent_and_both_random_streams(tmp_path):
    """Catches: the harness's numpy RNG or torch's global RNG left unrestored (a resumed run draws other
    numbers), or the agent's state not loaded."""
    rng = np.random.default_rng(7)
    torch.manual_seed(7)
    save_at(tmp_path, 300, rng)
    expected_np, expected_torch = rng.random(3), torch.rand(3)
    loaded = {}

    class Agent:
        def load_state_dict(self, state):
            loaded.update(state)

    other = np.random.default_rng(99)
    torch.manual_seed(99)
    progress = checkpoint.restore(checkpoint.read(tmp_path / LATEST), Agent(), other)
    assert progress == {"env_steps": 300, "episodes": 30}
    assert other.random(3).tolist() == expected_np.tolist() and torch.equal(torch.rand(3), expected_torch)
    assert torch.equal(loaded["weights"], torch.full((2,), 300.0))


def test_only_plain_data_may_be_saved_and_the_refusal_names_where(tmp_path):
    """Catches: a pickled object let through at save time (it would fail to load with weights_only=True, or
    run code when loaded without it), or a container not walked into."""
    checkpoint.check_plain({"a": [1, 2.0, "x", None, True, b"y", (torch.zeros(1),)], 3: {"b": torch.ones(2)}})
    for value, where in [({"a": np.zeros(2)}, "state['a']"), ({"a": [1, {"b": {1, 2}}]}, "state['a'][1]['b']"),
                         ({"a": (object(),)}, "state['a'][0]")]:
        with pytest.raises(TypeError, match=where.replace("[", r"\[")):
            checkpoint.check_plain(value)
    with pytest.raises(TypeError, match="key"):
        checkpoint.check_plain({(1, 2): 0})
    with pytest.raises(TypeError, match="state\\['progress'\\]"):
        checkpoint.save(tmp_path, {"env_steps": np.int64(3)}, {}, np.random.default_rng(0))
    assert checkpoint.latest(tmp_path) is None                          # nothing written


def test_latest_falls_back_to_the_previous_file_and_is_none_without_either(tmp_path):
    """Catches: a save cut between its two renames (only state.prev.pt left) resumed from zero."""
    assert checkpoint.latest(tmp_path) is None
    save_at(tmp_path, 100, np.random.default_rng(0))
    (tmp_path / LATEST).rename(tmp_path / PREVIOUS)
    assert checkpoint.latest(tmp_path) == tmp_path / PREVIOUS


def test_a_save_that_fails_leaves_no_partial_file_and_the_old_checkpoint(tmp_path, monkeypatch):
    """Catches: a half-written temporary file left on a full disk, or the old checkpoint moved away first."""
    save_at(tmp_path, 100, np.random.default_rng(0))

    def full_disk(state, path):
        open(path, "wb").write(b"partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(torch, "save", full_disk)
    with pytest.raises(OSError):
        save_at(tmp_path, 200, np.random.default_rng(0))
    assert not list(tmp_path.glob(".*.tmp"))
    assert checkpoint.read(tmp_path / LATEST)["progress"]["env_steps"] == 100


def test_a_changed_file_an_alien_file_and_garbage_are_each_refused_by_name(tmp_path):
    """Catches: a checkpoint changed after it was written resumed anyway, or a file that loads but is not a
    checkpoint of this suite taken for one."""
    save_at(tmp_path, 100, np.random.default_rng(0))
    data = bytearray((tmp_path / LATEST).read_bytes())
    data[len(data) // 2] ^= 0xFF
    (tmp_path / LATEST).write_bytes(bytes(data))
    with pytest.raises(CorruptCheckpoint, match="is not resumed"):
        checkpoint.read(tmp_path / LATEST)
    torch.save({"weights": torch.ones(1)}, tmp_path / "alien.pt")
    with pytest.raises(CorruptCheckpoint, match="not a checkpoint of this suite"):
        checkpoint.load_plain(tmp_path / "alien.pt")
    (tmp_path / "garbage.pt").write_bytes(b"not a zip archive")
    with pytest.raises(CorruptCheckpoint, match="garbage.pt does not load as a checkpoint with weights_only=True"):
        checkpoint.load_plain(tmp_path / "garbage.pt")


def run_dir_with_two_checkpoints(tmp_path) -> RunDir:
    run_dir = RunDir(tmp_path / "run")
    run_dir.path.mkdir()
    rng = np.random.default_rng(0)
    save_at(run_dir.checkpoint, 100, rng)
    save_at(run_dir.checkpoint, 200, rng)
    return run_dir


def test_retry_sets_a_changed_latest_aside_and_resumes_from_the_previous(tmp_path):
    """Catches: the changed file deleted (the evidence lost) or used, or the previous one not tried."""
    run_dir = run_dir_with_two_checkpoints(tmp_path)
    (run_dir.checkpoint / LATEST).write_bytes(b"changed")
    assert checkpoint.recover_corrupt(run_dir) == "the last good checkpoint (state.prev.pt, step 100)"
    assert (run_dir.checkpoint / (LATEST + ".corrupt")).read_bytes() == b"changed"


def test_retry_without_a_readable_manifest_trusts_the_newest_file_that_loads_as_plain_data(tmp_path):
    """Catches: every checkpoint thrown away when only the manifest is damaged, or the file used without a
    new manifest recording it (the next resume would refuse it)."""
    run_dir = run_dir_with_two_checkpoints(tmp_path)
    (run_dir.checkpoint / checksum.MANIFEST).write_text("{garbled")
    said = checkpoint.recover_corrupt(run_dir)
    assert said.startswith("the newest checkpoint that loads with weights_only=True (state.pt, step 200)")
    assert checksum.why_not_vouched(run_dir.checkpoint / LATEST) is None
    assert json.loads((run_dir.checkpoint / checksum.MANIFEST).read_text())["sha256"]


def test_retry_with_no_good_checkpoint_restarts_from_zero_and_forgets_the_progress(tmp_path):
    """Catches: a run left pointing at tables of steps it will compute again, or keeping the provenance of the
    attempt it no longer continues (the restart records its own)."""
    run_dir = run_dir_with_two_checkpoints(tmp_path)
    for name in (LATEST, PREVIOUS):
        (run_dir.checkpoint / name).write_bytes(b"changed")
    (run_dir.path / "eval.csv").write_text("step,return_mean\n0,1.0\n")
    run_dir.config_path.write_text('{"provenance": {"commit": "the-corrupt-attempt"}}')
    assert checkpoint.recover_corrupt(run_dir) == "zero (no good checkpoint is left)"
    assert not (run_dir.path / "eval.csv").exists() and checkpoint.latest(run_dir.checkpoint) is None
    assert not run_dir.config_path.exists()


def test_every_refusal_says_whole_what_is_wrong(tmp_path):
    """Catches: a refusal's text cut, upper-cased or naming the wrong type (a user reads it to know what to fix)."""
    with pytest.raises(TypeError) as refused:
        checkpoint.check_plain({"a": np.zeros(2)})
    assert str(refused.value) == ("checkpoint value state['a'] is a ndarray: a checkpoint holds only tensors, "
                                  "numbers, strings and containers of them (it must load with weights_only=True)")
    with pytest.raises(TypeError) as refused:
        checkpoint.check_plain({(1, 2): 0})
    assert str(refused.value) == "checkpoint key state[(1, 2)] is a tuple, not a str or int"
    (tmp_path / "empty.pt").write_bytes(b"")
    with pytest.raises(CorruptCheckpoint) as refused:
        checkpoint.load_plain(tmp_path / "empty.pt")
    assert str(refused.value) == f"{tmp_path / 'empty.pt'} does not load as a checkpoint with weights_only=True (EOFError: )"


class RunsCode:
    """A pickled object that, loaded without weights_only, would run a command."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_a_checkpoint_holding_a_pickled_object_is_corrupt_and_runs_nothing(tmp_path):
    """Catches: a checkpoint loaded without weights_only=True (the object's code would run), or the refusal
    not naming torch's reason (its first line, not a later one)."""
    marker = tmp_path / "ran"
    path = tmp_path / "crafted.pt"
    torch.save({"progress": RunsCode(marker), "rng": 0, "agent": {}, "torch_rng": 0}, path)
    with pytest.raises(Exception) as direct:
        torch.load(path, weights_only=True)
    with pytest.raises(CorruptCheckpoint) as refused:
        checkpoint.load_plain(path)
    assert str(refused.value) == (f"{path} does not load as a checkpoint with weights_only=True "
                                  f"(UnpicklingError: {str(direct.value).splitlines()[0]})")
    assert not marker.exists()


def test_retry_refuses_a_latest_that_loads_but_that_the_manifest_does_not_vouch_for(tmp_path):
    """Catches: a readable manifest ignored on retry (a checkpoint changed after it was written, yet loadable
    as plain data, would be resumed)."""
    run_dir = run_dir_with_two_checkpoints(tmp_path)
    torch.save({"progress": {"env_steps": 999}, "rng": {}, "agent": {}, "torch_rng": torch.get_rng_state()},
               run_dir.checkpoint / LATEST)
    assert checkpoint.recover_corrupt(run_dir) == "the last good checkpoint (state.prev.pt, step 100)"
    assert (run_dir.checkpoint / (LATEST + ".corrupt")).exists()


def test_retry_after_a_save_cut_between_its_renames_resumes_from_the_previous_file(tmp_path):
    """Catches: the search stopped at the missing latest file instead of going on to the previous one."""
    run_dir = run_dir_with_two_checkpoints(tmp_path)
    (run_dir.checkpoint / LATEST).unlink()
    assert checkpoint.recover_corrupt(run_dir) == "the last good checkpoint (state.prev.pt, step 100)"


def test_retry_without_a_manifest_says_which_manifest_and_what_it_did_instead(tmp_path):
    """Catches: the manifest's problem or the rest of the explanation dropped from what retry prints."""
    run_dir = run_dir_with_two_checkpoints(tmp_path)
    (run_dir.checkpoint / checksum.MANIFEST).unlink()
    assert checkpoint.recover_corrupt(run_dir) == (
        f"the newest checkpoint that loads with weights_only=True (state.pt, step 200): the manifest "
        f"{run_dir.checkpoint / checksum.MANIFEST} is missing, so it was checked by torch's own archive checks "
        "instead, and a new manifest records it")


def test_a_save_that_fails_before_writing_anything_raises_its_own_error(tmp_path, monkeypatch):
    """Catches: the clean-up of the temporary file raising FileNotFoundError over the real error when the
    save failed before the file existed."""
    def refused(state, path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(torch, "save", refused)
    with pytest.raises(OSError, match="No space left on device"):
        save_at(tmp_path, 100, np.random.default_rng(0))
