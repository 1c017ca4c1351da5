"""Executors of the matrix: local processes (default) or Ray tasks, through one worker function.

Each run executes in a process of its own with one torch thread, so that a run that crashes its
process (a segfault, the OOM killer) is marked failed while the others go on. Progress is read from
the runs' status files, which is the same for a local process and a Ray task on another node.
"""

from __future__ import annotations

import multiprocessing
import signal
import socket
import sys
import time
from pathlib import Path
from typing import Callable, NamedTuple

from suite.core.errors import UsageError
from suite.run.locks import RunLock
from suite.run.store import UnsafeRunDir, check_run_tree
from suite.run.rundir import RunDir
from suite.run.deadline import Deadline
from suite.run.runner import execute
from suite.run.spec import RunSpec
from suite.run.state import ENDED, RunState

POLL_S = 0.25


class Outcome(NamedTuple):
    """What a worker reports back, locally or from a Ray node: the run's final state, and where the run was
    refused (a link, a special or shared file in its directory) why, since nothing of it is written there."""

    state: RunState
    refused: str | None = None


def run_planned(spec: RunSpec, results: Path, stop_requested: Callable[[], bool] | None = None,
                retry: bool = False, deadline: Deadline | None = None) -> Outcome:
    """The worker's whole job, local or remote: take the run's lock, re-check its state, run or resume it,
    stopping at a signal (`stop_requested`) or before the `deadline` (--time-limit).

    Returns the final state (LOCKED when another live process holds the run), and the reason where it was
    refused.
    """
    if deadline is not None:
        stop_requested = deadline.or_asked(stop_requested)
    lock = RunLock(spec.key.directory(results))
    try:
        if not lock.acquire():
            return Outcome(RunState.LOCKED)
    except UnsafeRunDir as error:
        return Outcome(RunState.CORRUPT, str(error))
    try:                    # `execute` judges the stored run, under the lock, and leaves a finished one alone
        return Outcome(execute(spec, results, stop_requested=stop_requested, retry=retry))
    except UnsafeRunDir as error:
        return Outcome(RunState.CORRUPT, str(error))
    finally:
        lock.release()


def _local_worker(spec: RunSpec, results: Path, stop_event, retry: bool, deadline: Deadline | None, refusals) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C reaches the parent, which asks us to stop
    signal.signal(signal.SIGTERM, lambda *_: stop_event.set())
    outcome = run_planned(spec, results, stop_requested=stop_event.is_set, retry=retry, deadline=deadline)
    if outcome.refused is not None:
        refusals.put((spec.key, outcome.refused))


def mark_dead(spec: RunSpec, results: Path, exitcode: int) -> None:
    """A worker process died without recording an outcome: record it as failed, with how it died."""
    run_dir = RunDir(spec.key.directory(results))
    try:
        check_run_tree(results, run_dir.path)
        if (run_dir.status() or {}).get("state") in ENDED:
            return
    except UsageError:              # a link, a special file or an unreadable status: nothing is written there
        return
    how = f"signal {-exitcode}" if exitcode < 0 else f"exit code {exitcode}"
    try:
        run_dir.mark(RunState.FAILED, f"the worker process died ({how})")
    except OSError as error:        # the matrix goes on; `suite status` shows the run as stale
        print(f"{spec.key}: the worker process died ({how}) and its status cannot be written "
              f"({error.strerror or error}): the run shows as stale", file=sys.stderr, flush=True)


class LocalExecutor:
    """Up to `workers` runs at once, each in a process started by a fork server that has the suite imported."""

    def __init__(self, workers: int):
        self.workers = workers
        self.refused: dict = {}
        """Run key → why it was refused (nothing of it written), filled by `run`."""
        self.context = multiprocessing.get_context("forkserver")
        # Everything a worker runs is imported once, when the fork server starts: workers never mix the code
        # they were started with and files edited on disk since (a matrix outlives many edits).
        from suite.methods.registry import algorithms
        agents = sorted({entry.module for entry in algorithms().values()})
        self.context.set_forkserver_preload(["torch", "gymnasium", "suite.matrix.executors", *agents])

    def run(self, specs: list[RunSpec], results: Path, on_tick: Callable[[list[RunSpec]], None],
            retry: bool = False, deadline: Deadline | None = None) -> bool:
        """Run everything, or until the deadline leaves no time (runs not started then are left new); returns
        False if SIGINT/SIGTERM stopped it."""
        stop, refusals = self.context.Event(), self.context.SimpleQueue()
        previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
        pending, active = list(specs), {}
        try:
            while pending or active:
                while pending and len(active) < self.workers and not stop.is_set() and \
                        (deadline is None or deadline.leaves_time_to_start()):
                    spec = pending.pop(0)
                    process = self.context.Process(target=_local_worker,
                                                   args=(spec, results, stop, retry, deadline, refusals),
                                                   daemon=False)
                    process.start()
                    active[spec.key] = (spec, process)
                for key, (spec, process) in list(active.items()):
                    if not process.is_alive():
                        process.join()
                        while not refusals.empty():
                            refused_key, reason = refusals.get()
                            self.refused[refused_key] = reason
                        if process.exitcode != 0:
                            mark_dead(spec, results, process.exitcode)
                        del active[key]
                on_tick([spec for spec, _ in active.values()])
                if not active and (stop.is_set() or (deadline is not None and not deadline.leaves_time_to_start())):
                    break
                time.sleep(POLL_S)
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        return not stop.is_set()


LOCAL_RAY_ADDRESS = "127.0.0.2"
"""The node address of a Ray started here (no --ray-address): Ray replaces 127.0.0.1 by the machine's
interface address, but keeps any other loopback address, so a local Ray stays off the network."""
CONNECT_TIMEOUT_S = 15.0
"""How long a matrix waits for the Ray head named by --ray-address to answer before it says so and exits."""
NODE_FAILURE_RETRIES = 3
"""Times Ray runs a task again whose worker or node died (never for an exception the run raised): the run
resumes from its checkpoint on a live node."""


def _reachable(address: str) -> None:
    """UsageError where HOST:PORT takes no connection within CONNECT_TIMEOUT_S (ray.init would wait on it, for
    a stale or dead head, without end)."""
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        return                                   # 'auto' or a form Ray resolves itself
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
    except OSError as error:
        raise UsageError(f"--ray-address {address}: no Ray head answers there ({error.strerror or error}); start one "
                         "with `ray start --head`, or leave out --ray-address to run on a Ray of this matrix's "
                         "own") from None


def connect(ray, address: str | None) -> None:
    """Join the Ray cluster at `address`, or, without one, start a Ray of this matrix's own ('local': never the
    cluster a stale ray_current_cluster file names, which a matrix killed before left behind); what Ray raises
    while connecting is one line naming what to do."""
    if address is None:
        ray.init(address="local", ignore_reinit_error=True, log_to_driver=False, include_dashboard=False,
                 _node_ip_address=LOCAL_RAY_ADDRESS)
        return
    _reachable(address)
    try:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    except Exception as error:  # noqa: BLE001 - Ray's connection errors (ConnectionError, AuthenticationError, ...)
        first = (str(error).strip().splitlines() or [""])[0]
        raise UsageError(f"--ray-address {address}: Ray refused the connection ({type(error).__name__}: {first}); "
                         "check the address, and where the cluster uses token authentication copy its token "
                         "(`ray get-auth-token` on the head node) to ~/.ray/auth_token here") from None


class RayExecutor:
    """Each run a Ray task with 1 CPU, calling the same `run_planned` as a local worker.

    Storage assumption: the results directory is a path every node sees (a shared filesystem); runs
    write there directly, exactly as local workers do.
    """

    def __init__(self, address: str | None):
        self.address = address
        self.refused: dict = {}
        """Run key → why it was refused (nothing of it written), as the worker said, from its node."""

    def run(self, specs: list[RunSpec], results: Path, on_tick: Callable[[list[RunSpec]], None],
            retry: bool = False, deadline: Deadline | None = None) -> bool:
        import ray

        connect(ray, self.address)
        task = ray.remote(num_cpus=1, max_retries=NODE_FAILURE_RETRIES)(run_planned)
        refs = {task.remote(spec, results.resolve(), None, retry, deadline): spec for spec in specs}
        try:
            while refs:
                done, _ = ray.wait(list(refs), timeout=POLL_S)
                for ref in done:
                    spec = refs.pop(ref)
                    try:
                        outcome = ray.get(ref)
                        if outcome.refused is not None:
                            self.refused[spec.key] = outcome.refused
                    except Exception as error:   # the task's process died: Ray reports it here
                        RunDir(spec.key.directory(results)).mark(
                            RunState.FAILED, f"the Ray task died: {type(error).__name__}: {error}")
                on_tick(list(refs.values()))
        except KeyboardInterrupt:
            for ref in refs:
                ray.cancel(ref)
            return False
        return True
