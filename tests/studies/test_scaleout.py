"""Running chunks (pm2e_pin.studies.scaleout) without a cluster: the serial path (results in chunk
order, a Ctrl-C keeping what is done), spread() here, --workers capped at the work and the cores, the
refusals of dask_client before any cluster starts, and check_scheduler against servers started here
on 127.0.0.1 (an unused port, one that says nothing, an HTTP server, one that hangs up, one that sends
a Dask-sized handshake). No cluster is started; the only wait is the module's own timeout, 0.3 s here."""
from __future__ import annotations

import os
import socket
import struct
import threading

import pytest

import distributed  # noqa: F401  (in the test extras: a missing one fails, not skips)
from pm2e_pin.studies import scaleout
from pm2e_pin.studies.scaleout import (HANDSHAKE_BYTES, Interrupted, SchedulerError, ScaleOutError, available_cores,
                                       check_scheduler, dask_client, progress_bar, run_chunks, run_here, spread,
                                       worker_count)

TIMEOUT = 0.3  # s, check_scheduler's timeout here


def square(job, update):
    if update is not None:
        update(job)
    return job * job


def test_the_serial_path_gives_every_result_in_chunk_order():
    out = run_chunks(square, [3, 1, 2], [3, 1, 2])
    assert (out.results, out.partial) == ([9, 1, 4], False)
    assert run_here(square, [5], [1]).results == [25]
    assert run_chunks(square, [], []).results == []


def test_a_ctrl_c_keeps_the_chunks_done_and_the_part_of_the_one_it_stopped():
    def stops_at_two(job, update):
        if job == 2:
            raise Interrupted(result="half of 2")
        if job == 3:
            raise KeyboardInterrupt
        return job * 10

    out = run_chunks(stops_at_two, [0, 1, 2, 4], [1] * 4)
    assert (out.results, out.partial) == ([0, 10, "half of 2", None], True)
    out = run_chunks(stops_at_two, [1, 3, 4], [1] * 3)
    assert (out.results, out.partial) == ([10, None, None], True)


def test_the_serial_path_counts_the_work_done_on_the_progress():
    class Count:
        n = 0

        def update(self, k):
            self.n += k
    count = Count()
    run_chunks(square, [3, 1, 2], [3, 1, 2], progress=count)
    assert count.n == 6
    with progress_bar(False, 10) as bar:
        assert bar is None


def test_spread_without_a_cluster_runs_here_in_order():
    assert spread(lambda common, item: common + item, 10, [1, 2, 3]) == [11, 12, 13]


def test_available_cores_are_this_processs_affinity():
    assert available_cores() == len(os.sched_getaffinity(0))


@pytest.mark.parametrize("workers, tasks, cores, n, note", [
    (2, 10, 4, 2, None),
    (8, 3, 4, 3, "--workers 8: starting 3 worker processes (3 tasks, 4 cores)"),
    (8, 100, 4, 4, "--workers 8: starting 4 worker processes (100 tasks, 4 cores)"),
    (3, 1, 4, 1, "--workers 3: starting 1 worker process (1 task, 4 cores)"),
    (2, 0, 1, 1, "--workers 2: starting 1 worker process (0 tasks, 1 core)")])
def test_workers_are_capped_at_the_tasks_and_the_cores_with_a_note(monkeypatch, capsys, workers, tasks, cores, n,
                                                                   note):
    monkeypatch.setattr(scaleout, "available_cores", lambda: cores)
    assert worker_count(workers, tasks) == n
    err = capsys.readouterr().err
    assert err == (f"pm2e: note: {note}\n" if note else "")


@pytest.mark.parametrize("workers, scheduler, problem", [
    (2, "tcp://127.0.0.1:1", "--workers/--scheduler: give --workers N (local processes) or --scheduler ADDRESS"),
    (0, None, "--workers: 0: the number of worker processes must be at least 1"),
    (-3, None, "--workers: -3: the number of worker processes must be at least 1")])
def test_dask_client_refuses_before_starting_anything(workers, scheduler, problem):
    with pytest.raises(ScaleOutError) as err:
        with dask_client(workers, scheduler):
            pass
    assert str(err.value).startswith(problem)


def unused_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_port_where_nothing_listens_is_refused_naming_the_address():
    address = f"tcp://127.0.0.1:{unused_port()}"
    with pytest.raises(SchedulerError) as err:
        check_scheduler(address, TIMEOUT)
    assert str(err.value) == f"--scheduler {address}: cannot connect (Connection refused)"


class Server:
    """A server on a free port of 127.0.0.1 answering each connection with ``answer(conn)`` (a thread)."""

    def __init__(self, answer):
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.conns = []
        self.thread = threading.Thread(target=self._serve, args=(answer,), daemon=True)
        self.thread.start()

    def _serve(self, answer):
        try:
            conn, _ = self.sock.accept()
        except OSError:
            return
        self.conns.append(conn)
        answer(conn)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.sock.close()
        for c in self.conns:
            c.close()
        self.thread.join(timeout=5)


@pytest.mark.parametrize("answer, problem", [
    (lambda c: None, f"connected, but no Dask handshake within {TIMEOUT:g} s: the server there is not a Dask "
                     "scheduler"),
    (lambda c: c.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n"),
     "connected, but the server there is not a Dask scheduler: it answers 'HTTP/1.1'"),
    (lambda c: c.close(), "connected, but the server there closed the connection without a Dask handshake"),
    (lambda c: c.sendall(struct.pack("Q", HANDSHAKE_BYTES + 1)), "connected, but the server there is not a Dask "
                                                                 "scheduler: it answers")])
def test_a_server_that_is_not_a_scheduler_is_refused_within_the_timeout(answer, problem):
    with Server(answer) as server:
        address = f"tcp://127.0.0.1:{server.port}"
        with pytest.raises(SchedulerError) as err:
            check_scheduler(address, TIMEOUT)
    assert str(err.value).startswith(f"--scheduler {address}: {problem}")


def test_a_server_that_sends_a_handshake_gives_dasks_address():
    """A length (8 bytes, as Dask's TCP comm writes it), then that many bytes: a handshake; the address
    defaults to tcp:// and is returned as Dask takes it."""
    payload = b"x" * 60
    with Server(lambda c: c.sendall(struct.pack("Q", len(payload)) + payload)) as server:
        address, security = check_scheduler(f"127.0.0.1:{server.port}", TIMEOUT)
    assert address == f"tcp://127.0.0.1:{server.port}"
    assert type(security).__name__ == "Security"


@pytest.mark.parametrize("scheduler, problem", [
    ("http://127.0.0.1:8786", "'http://' is not a scheme pm2e connects to"),
    ("tcp://127.0.0.1:0", "not an address: give [tcp://]HOST[:PORT] (PORT 1 to 65535, default 8786)"),
    ("tcp://127.0.0.1:65536", "not an address"),
    ("tcp://127.0.0.1:8x", "not an address"),
    ("tcp://:8786", "not an address")])
def test_a_malformed_address_is_refused_before_any_connection(scheduler, problem):
    with pytest.raises(SchedulerError) as err:
        check_scheduler(scheduler, TIMEOUT)
    assert str(err.value).startswith(f"--scheduler {scheduler}: {problem}")
