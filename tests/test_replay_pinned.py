"""The replay buffer's persistence in one process: a checkpoint records only the cursor, and a resumed buffer
must hold exactly the rows it held at that checkpoint, after a wrap, from the previous checkpoint too, and
after it grew. Each test names the bug it would catch (the CLI resume tests reach this code only from a
subprocess)."""

import numpy as np
import pytest

from baselines.common.replay import ReplayBuffer, replay_capacity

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
                                                                      (10**6, None, 10**6), (10**8, None, 10**7)])
def test_the_capacity_is_the_smallest_of_the_setting_the_run_and_the_cap(buffer_size, max_transitions, expected):
    assert replay_capacity(buffer_size, max_transitions) == expected
