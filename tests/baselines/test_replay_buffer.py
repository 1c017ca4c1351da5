"""The replay buffer's persistence in one process: a checkpoint records only the cursor, and a resumed buffer
must hold exactly the rows it held at that checkpoint, after a wrap, from the previous checkpoint too, and
after it grew. Each test names the bug it would catch (the CLI resume tests reach this code only from a
subprocess)."""

import numpy as np
import pytest
import torch

from baselines.common.replay import ReplayBuffer, replay_capacity

pytestmark = pytest.mark.pinned

FIELDS = {"obs": ((2,), np.float32), "reward": ((), np.float32)}


def row(i: int) -> dict:
    return {"obs": np.array([i, -i], np.float32), "reward": np.float32(10 * i)}


def contents(buffer: ReplayBuffer) -> list[float]:
    return buffer.tensors["reward"][: buffer.size].tolist()


def fill(buffer: ReplayBuffer, rows) -> None:
    for i in rows:
        buffer.add(**row(i))


def test_a_buffer_resumed_after_a_wrap_holds_its_checkpoints_rows_and_continues_identically(tmp_path):
    """Catches: a replaced row not logged before it changes, the log not replayed, or the cursor restored
    wrong. Capacity 4: rows 0–5 (a wrap), a checkpoint, rows 6–8 replace three of them, then a kill."""
    buffer = ReplayBuffer(tmp_path, 4, FIELDS)
    fill(buffer, range(6))
    state = buffer.state_dict()
    at_checkpoint = contents(buffer)
    fill(buffer, range(6, 9))
    resumed = ReplayBuffer(tmp_path, 4, FIELDS)                   # the process was killed: a new one starts
    resumed.load_state_dict(state)
    assert contents(resumed) == at_checkpoint == [40.0, 50.0, 20.0, 30.0]
    assert (resumed.size, resumed.position) == (4, 2)
    assert resumed.tensors["obs"][0].tolist() == [4.0, -4.0]
    straight = ReplayBuffer(tmp_path / "straight", 4, FIELDS)
    fill(straight, range(6))
    for buffer_ in (resumed, straight):
        fill(buffer_, range(6, 11))
    assert contents(resumed) == contents(straight) and resumed.position == straight.position


def test_the_previous_checkpoint_is_restored_through_both_undo_logs(tmp_path):
    """Catches: the undo log of an older generation deleted too early (a save cut between its renames
    resumes from the previous checkpoint), or the logs replayed oldest first."""
    buffer = ReplayBuffer(tmp_path, 3, FIELDS)
    fill(buffer, range(4))
    first = buffer.state_dict()
    at_first = contents(buffer)
    fill(buffer, range(4, 6))
    buffer.state_dict()
    fill(buffer, range(6, 8))
    resumed = ReplayBuffer(tmp_path, 3, FIELDS)
    resumed.load_state_dict(first)
    assert contents(resumed) == at_first == [30.0, 10.0, 20.0] and resumed.position == first["position"]


def test_a_row_replaced_twice_between_checkpoints_is_put_back_to_its_checkpoint_value(tmp_path):
    """Catches: the second replacement logged over the first (the checkpoint's value lost)."""
    buffer = ReplayBuffer(tmp_path, 2, FIELDS)
    fill(buffer, range(2))
    state = buffer.state_dict()
    fill(buffer, range(2, 7))                                      # each row replaced two or three times
    resumed = ReplayBuffer(tmp_path, 2, FIELDS)
    resumed.load_state_dict(state)
    assert contents(resumed) == [0.0, 10.0]


def test_a_buffer_made_for_a_smaller_budget_grows_keeps_its_rows_and_appends_after_them(tmp_path):
    """Catches: the rows lost when the file grows, or a buffer that had just filled (position 0) writing its
    next row over row 0 of the larger buffer."""
    small = ReplayBuffer(tmp_path, 3, FIELDS)
    fill(small, range(3))
    state = small.state_dict()
    grown = ReplayBuffer(tmp_path, 6, FIELDS)
    grown.load_state_dict(state)
    assert grown.capacity == 6 and contents(grown) == [0.0, 10.0, 20.0] and grown.position == 3
    grown.add(**row(3))
    assert contents(grown) == [0.0, 10.0, 20.0, 30.0]
    larger = ReplayBuffer(tmp_path, 2, FIELDS)                     # a file larger than asked for is used as it is
    assert larger.capacity == 2 and larger.tensors["reward"].shape[0] == 6


def test_sampling_draws_only_filled_rows_and_gathers_every_field_of_them(tmp_path):
    """Catches: an index drawn past the rows written, or a field gathered from other rows."""
    buffer = ReplayBuffer(tmp_path, 100, FIELDS)
    fill(buffer, range(5))
    batch = buffer.sample(400)
    assert set(batch["reward"].tolist()) == {0.0, 10.0, 20.0, 30.0, 40.0}
    assert (batch["obs"][:, 0] * 10 == batch["reward"]).all()


@pytest.mark.parametrize("buffer_size, max_transitions, expected", [(10**6, 1000, 1000), (500, 1000, 500),
                                                                      (10**6, None, 10**6), (10**8, None, 10**7),
                                                                      (10**8, 10**8, 10**7)])
def test_the_capacity_is_the_smallest_of_the_setting_the_run_and_the_cap(buffer_size, max_transitions, expected):
    assert replay_capacity(buffer_size, max_transitions) == expected


def undo_files(directory) -> list[str]:
    return sorted(p.name for p in directory.glob("undo-*.bin"))


def test_a_row_is_logged_once_per_checkpoint_and_old_logs_are_removed(tmp_path):
    """Catches: a row logged again at every replacement (the log grows with the training, not the buffer),
    undo logs never removed, or one removed that the previous checkpoint still needs."""
    buffer = ReplayBuffer(tmp_path, 2, FIELDS)
    fill(buffer, range(2))
    record = 8 + 2 * 4 + 4                                         # index, obs (2 × float32), reward
    fill(buffer, range(2, 8))                                      # each row replaced three times
    assert (tmp_path / "undo-0.bin").stat().st_size == 2 * record
    for generation in range(1, 6):
        buffer.state_dict()
        fill(buffer, range(2))
        # kept: the generation being written and the two before it (a resume from the previous checkpoint
        # replays the logs since that one)
        assert undo_files(tmp_path) == [f"undo-{g}.bin" for g in range(max(0, generation - 2), generation + 1)]


def test_a_resume_removes_the_logs_written_after_its_checkpoint(tmp_path):
    """Catches: a later generation's log kept after a resume from an earlier checkpoint (it would be replayed
    again, over rows written since)."""
    buffer = ReplayBuffer(tmp_path, 2, FIELDS)
    fill(buffer, range(3))
    first = buffer.state_dict()
    fill(buffer, range(3, 5))
    buffer.state_dict()
    fill(buffer, range(5, 7))
    assert undo_files(tmp_path) == ["undo-0.bin", "undo-1.bin", "undo-2.bin"]
    resumed = ReplayBuffer(tmp_path, 2, FIELDS)
    resumed.load_state_dict(first)                                 # generation 1: its log and the later one go
    assert undo_files(tmp_path) == ["undo-0.bin"]


def test_a_full_buffer_that_wrapped_to_row_0_resumes_at_row_0(tmp_path):
    """Catches: the grown-buffer repair (position = size) applied to a buffer of the same capacity that just
    wrapped, whose next row must replace row 0."""
    buffer = ReplayBuffer(tmp_path, 3, FIELDS)
    fill(buffer, range(6))
    state = buffer.state_dict()
    assert (state["size"], state["position"]) == (3, 0)
    resumed = ReplayBuffer(tmp_path, 3, FIELDS)
    resumed.load_state_dict(state)
    resumed.add(**row(6))
    assert (resumed.position, contents(resumed)) == (1, [60.0, 40.0, 50.0])


def test_a_state_from_before_the_undo_log_resumes_its_cursor(tmp_path):
    """Catches: a checkpoint written before the undo log existed (no generation, no capacity) refused or
    misread: its cursor is taken as it is and the next checkpoint starts generation 1."""
    buffer = ReplayBuffer(tmp_path, 4, FIELDS)
    fill(buffer, range(3))
    resumed = ReplayBuffer(tmp_path, 4, FIELDS)
    resumed.load_state_dict({"size": 3, "position": 3})
    assert (resumed.size, resumed.position, contents(resumed)) == (3, 3, [0.0, 10.0, 20.0])
    assert resumed.state_dict()["generation"] == 1


def test_a_buffer_of_one_row_wraps_and_resumes(tmp_path):
    """Catches: a row's size read from a second row (a buffer of capacity 1 has none)."""
    buffer = ReplayBuffer(tmp_path, 1, FIELDS)
    fill(buffer, range(2))
    state = buffer.state_dict()
    fill(buffer, range(2, 4))
    resumed = ReplayBuffer(tmp_path, 1, FIELDS)
    resumed.load_state_dict(state)
    assert contents(resumed) == [10.0]


def test_a_stored_field_of_another_dtype_is_made_anew_not_reused(tmp_path):
    """Catches: a file reused when only its shape matches (float64 rows read as float32 are garbage)."""
    np.lib.format.open_memmap(tmp_path / "reward.npy", mode="w+", dtype=np.float64, shape=(4,))[:] = 7.0
    buffer = ReplayBuffer(tmp_path, 4, FIELDS)
    assert buffer.tensors["reward"].dtype == torch.float32 and np.load(tmp_path / "reward.npy").dtype == np.float32


def test_a_buffer_that_cannot_be_allocated_says_how_large_and_what_to_do_and_leaves_no_file(tmp_path, monkeypatch):
    """Catches: the refusal's text or errno lost, or the sparse file left behind (it would be reused later,
    unallocated)."""
    import os

    def no_space(fd, offset, length):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "posix_fallocate", no_space)
    with pytest.raises(OSError) as refused:
        ReplayBuffer(tmp_path, 1000, FIELDS)
    assert refused.value.errno == 28
    assert str(refused.value) == (f"[Errno 28] cannot allocate the replay buffer {tmp_path / 'obs.npy'} "
                                  "(8,000 bytes): No space left on device; free disk space or lower buffer_size")
    assert not (tmp_path / "obs.npy").exists()


def test_a_buffer_whose_file_cannot_even_be_created_reports_that_not_a_missing_file(tmp_path, monkeypatch):
    """Catches: the clean-up of a file that was never made raising FileNotFoundError over the real error."""
    def no_space(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np.lib.format, "open_memmap", no_space)
    with pytest.raises(OSError) as refused:
        ReplayBuffer(tmp_path, 1000, FIELDS)
    assert refused.value.errno == 28 and "cannot allocate the replay buffer" in str(refused.value)
