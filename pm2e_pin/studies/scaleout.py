"""Running the chunks of a map or a sweep: in this process, or as tasks on Dask (``--workers``, ``--scheduler``).

A study is cut into chunks (blocks of poses, or designs) that do not depend on each other, so that
the same chunks give the same numbers whoever computes them: :func:`run_chunks` runs them one after
the other here, or submits each as a task to a ``dask.distributed`` cluster, a ``LocalCluster`` of
N worker processes (``workers=N``) or a running scheduler (``scheduler="tcp://host:8786"``), and
gathers the results in chunk order. Dask is an optional extra (``pip install 'pm2e-pin[dask]'``),
imported only here and only when asked for. ``workers=N`` starts at most as many processes as there
are tasks and cores; a scheduler's address is checked first (:func:`check_scheduler`: a Dask
handshake within HANDSHAKE_TIMEOUT, or one line naming what answered instead).

A progress bar (tqdm, with rate and ETA) goes to stderr when stderr is a terminal, and nothing
otherwise. Ctrl-C (KeyboardInterrupt) stops the run: the chunks done so far are returned and the
run is marked partial, so that the caller writes what it has. A LocalCluster's worker processes
ignore SIGINT (:func:`_sigint_ignored`): this process stops them.
"""
from __future__ import annotations

import contextlib
import contextvars
import functools
import logging
import os
import signal
import socket
import struct
import sys
import threading
import time
from dataclasses import dataclass

from ..errors import Pm2eError
from ..threads import one_blas_thread

#: s: to connect to a ``--scheduler`` and read its Dask handshake (and then for Dask's own connection);
#: an address that does not answer within it (non-routable, firewalled, a server that says nothing) is an error
HANDSHAKE_TIMEOUT = 5.0
HANDSHAKE_BYTES = 1 << 16  # a Dask handshake is about 60 bytes; an answer announcing more is not one
SCHEMES = ("tcp", "tls")  # the schemes --scheduler takes (Dask's default: tcp)
DEFAULT_PORT = 8786  # Dask's scheduler port
# the level of a LocalCluster's logs: what fails reaches this process through its task; an ERROR such
# as a heartbeat lost while the cluster closes would only be a traceback on stderr
WORKER_LOGS = logging.CRITICAL
# a LocalCluster's scheduler: no dashboard, and its HTTP server (which it starts anyway) on a free port
# of 127.0.0.1 (its default, 8787, may be taken: a warning on stderr)
NO_DASHBOARD = {"dashboard": False, "dashboard_address": "127.0.0.1:0"}


#: the Dask client of :func:`spreading`, while it is open (None: none)
_SPREAD = contextvars.ContextVar("pm2e_spread_client", default=None)


class ScaleOutError(Pm2eError):
    """Dask is missing, or its scheduler cannot be reached."""


@dataclass
class Progress:
    """A tqdm bar on stderr when stderr is a terminal (silent otherwise); ``update(n)`` as work is done."""

    total: int
    unit: str = "pose"
    label: str = ""

    def __enter__(self):
        self.bar = None
        if _is_terminal(sys.stderr):
            from tqdm import tqdm
            self.bar = tqdm(total=self.total, unit=self.unit, desc=self.label or None, file=sys.stderr,
                            dynamic_ncols=True, leave=False)
        return self

    def update(self, n: int) -> None:
        if self.bar is not None and n:
            self.bar.update(n)

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()
        return False


def progress_bar(enabled: bool, total: int, unit: str = "pose", label: str = ""):
    """A :class:`Progress` (a context manager), or one that gives None when ``enabled`` is false."""
    return Progress(total, unit, label) if enabled else contextlib.nullcontext(None)


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class Interrupted(KeyboardInterrupt):
    """A KeyboardInterrupt that carries the part of a chunk done before it (or None)."""

    def __init__(self, result=None):
        super().__init__()
        self.result = result


@dataclass
class Outcome:
    """The results of :func:`run_chunks` in chunk order (None for a chunk not done) and whether
    the run was interrupted."""

    results: list
    partial: bool


def run_chunks(fn, jobs: list, sizes: list, workers: int | None = None, scheduler: str | None = None,
               progress: Progress | None = None) -> Outcome:
    """``[fn(job) for job in jobs]``, here or on Dask (module docstring); ``sizes``: the work of
    each job, for the progress bar."""
    if workers is None and scheduler is None:
        s = _SPREAD.get()
        if s is None or len(jobs) < 2:
            return _serial(fn, jobs, sizes, progress)
        return _on_dask(s.client, fn, jobs, sizes, progress)
    outcome = Outcome([None] * len(jobs), True)
    try:
        with dask_client(workers, scheduler, len(jobs)) as client:
            outcome = _on_dask(client, fn, jobs, sizes, progress)
    except KeyboardInterrupt:  # while the cluster starts or stops: what is done is kept
        outcome.partial = True
    return outcome


@dataclass
class _Spread:
    client: object
    shared: tuple = (None, None)  # (the object, its future on every worker)


@contextlib.contextmanager
def spreading(workers: int | None, scheduler: str | None):
    """A Dask client (:func:`dask_client`) that, while open, runs the tasks of :func:`spread` and the
    chunks of every study this process runs without workers of its own (:func:`run_chunks`): a study
    with fewer independent parts than workers spreads its inner ones (``pm2e design``'s designs of a
    gradient, a map's chunks). Yields the number of worker threads."""
    with dask_client(workers, scheduler) as client:
        token = _SPREAD.set(_Spread(client))
        try:
            yield sum(client.nthreads().values())
        finally:
            _SPREAD.reset(token)


def spread(fn, common, items: list) -> list:
    """``[fn(common, item) for item in items]``: as tasks on the client of :func:`spreading` (``common``
    sent to every worker once), else here."""
    s = _SPREAD.get()
    if s is None or len(items) < 2:
        return [fn(common, item) for item in items]
    if s.shared[0] is not common:
        s.shared = (common, s.client.scatter(common, broadcast=True, hash=False))
    return s.client.gather(s.client.map(fn, [s.shared[1]] * len(items), items, pure=False))


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


def worker_count(workers: int, tasks: int) -> int:
    """``--workers N`` capped at the tasks and the cores (no process would have work), with a note on stderr."""
    cores = available_cores()
    n = max(1, min(workers, tasks, cores))
    if n < workers:
        print(f"pm2e: note: --workers {workers}: starting {n} worker process{'es' if n > 1 else ''} "
              f"({tasks} task{'s' if tasks != 1 else ''}, {cores} core{'s' if cores != 1 else ''})", file=sys.stderr)
    return n


def single_threaded(fn, job, update=None):
    """``fn(job, update)``, a chunk's work, with one BLAS thread (:mod:`pm2e_pin.threads`)."""
    with one_blas_thread():
        return fn(job, update)


def run_here(fn, jobs: list, sizes: list, progress: Progress | None = None) -> Outcome:
    """:func:`run_chunks` in this process, one job after the other (also while :func:`spreading`)."""
    return _serial(fn, jobs, sizes, progress)


def _serial(fn, jobs, sizes, progress) -> Outcome:
    results = [None] * len(jobs)
    try:
        for k, job in enumerate(jobs):
            results[k] = single_threaded(fn, job, progress.update if progress is not None else None)
    except Interrupted as exc:
        results[k] = exc.result
        return Outcome(results, True)
    except KeyboardInterrupt:
        return Outcome(results, True)
    return Outcome(results, False)


def _on_dask(client, fn, jobs, sizes, progress) -> Outcome:
    from distributed import as_completed
    futures = client.map(functools.partial(single_threaded, fn), jobs, pure=False)
    index = {f.key: k for k, f in enumerate(futures)}
    results = [None] * len(jobs)
    try:
        for future in as_completed(futures):
            k = index[future.key]
            results[k] = future.result()
            if progress is not None:
                progress.update(sizes[k])
    except KeyboardInterrupt:
        client.cancel(futures)
        return Outcome(results, True)
    return Outcome(results, False)


@contextlib.contextmanager
def dask_client(workers: int | None, scheduler: str | None, tasks: int | None = None):
    """A ``distributed.Client``: on a new LocalCluster of ``workers`` processes (at most ``tasks``
    and the cores: :func:`worker_count`), or connected to ``scheduler`` (:func:`check_scheduler`:
    one line within HANDSHAKE_TIMEOUT if no scheduler answers there)."""
    if workers is not None and scheduler is not None:
        raise ScaleOutError(None, "--workers/--scheduler", "give --workers N (local processes) or --scheduler "
                            "ADDRESS (a running cluster), not both")
    if workers is not None and workers < 1:
        raise ScaleOutError(None, "--workers", f"{workers}: the number of worker processes must be at least 1")
    try:
        import distributed
    except ImportError:
        raise ScaleOutError(None, "--workers" if workers is not None else "--scheduler",
                            "needs Dask: pip install 'pm2e-pin[dask]'") from None
    for name in ("distributed", "distributed.worker", "distributed.nanny", "distributed.scheduler"):
        logging.getLogger(name).setLevel(logging.ERROR)
    if workers is not None:
        workers = worker_count(workers, workers if tasks is None else tasks)
        with contextlib.ExitStack() as batch:
            with _sigint_ignored():
                try:
                    cluster = batch.enter_context(distributed.LocalCluster(
                        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                        scheduler_kwargs=NO_DASHBOARD, silence_logs=WORKER_LOGS))
                except (RuntimeError, OSError) as exc:
                    raise ScaleOutError(None, "--workers", f"cannot start a Dask LocalCluster of {workers} worker "
                                        f"processes ({_first_line(exc)})") from None
                client = batch.enter_context(distributed.Client(cluster))
            yield client
        return
    address, security = check_scheduler(scheduler)
    try:
        client = distributed.Client(address, timeout=HANDSHAKE_TIMEOUT, security=security)
    except (OSError, TimeoutError, ValueError, TypeError, MemoryError) as exc:
        raise SchedulerError(scheduler, f"cannot connect to the Dask scheduler ({_first_line(exc)})") from None
    try:
        yield client
    finally:
        client.close()


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored while a LocalCluster starts: its worker processes inherit that, so that a Ctrl-C
    in the terminal (which signals every process of the group) stops this process only, which then
    stops them. A Ctrl-C during those seconds is ignored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler if old is None else old)


class SchedulerError(ScaleOutError):
    """``--scheduler ADDRESS``: the address is malformed or no Dask scheduler answers there."""

    def __init__(self, address: str, problem: str):
        super().__init__(None, f"--scheduler {address if address.isprintable() else ascii(address)}", problem)


def _first_line(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc).strip() else type(exc).__name__


def check_scheduler(scheduler: str, timeout: float | None = None):
    """Connect to ``--scheduler`` and read the Dask handshake it sends, within ``timeout`` seconds and
    HANDSHAKE_BYTES, before Dask connects: what is not a scheduler (nothing listening, no route, a
    server that says nothing, an HTTP server) is an error here rather than a hang in Dask or an
    allocation of the size an HTTP status line reads as. Returns Dask's address
    (``scheme://host:port``) and its Security (TLS from the Dask configuration)."""
    from distributed.security import Security
    timeout = HANDSHAKE_TIMEOUT if timeout is None else timeout
    scheme, sep, location = scheduler.rpartition("://")
    scheme = scheme if sep else "tcp"
    if scheme not in SCHEMES:
        raise SchedulerError(scheduler, f"'{scheme}://' is not a scheme pm2e connects to (give tcp://HOST:PORT "
                             "or tls://HOST:PORT)")
    host, port = _host_port(scheduler, location)
    security = Security()
    context = None
    if scheme == "tls":
        context = security.get_connection_args("client")["ssl_context"]
        if context is None:
            raise SchedulerError(scheduler, "tls:// needs Dask's TLS configuration (distributed.comm.tls: ca-file, "
                                 "client.cert, client.key)")
    deadline = time.monotonic() + timeout
    with _connect(scheduler, host, port, timeout) as sock:
        try:
            if context is None:
                _read_handshake(scheduler, sock, deadline)
            else:
                sock.settimeout(_left(deadline))
                with context.wrap_socket(sock, server_hostname=host if context.check_hostname else None) as tls:
                    _read_handshake(scheduler, tls, deadline)
        except TimeoutError:
            raise SchedulerError(scheduler, f"connected, but no Dask handshake within {timeout:g} s: the server there "
                                 "is not a Dask scheduler") from None
        except OSError as exc:  # reset; a TLS handshake that fails (ssl.SSLError)
            raise SchedulerError(scheduler, f"connected, but the server there is not a Dask scheduler "
                                 f"({exc.strerror or _first_line(exc)})") from None
    return f"{scheme}://{host if ':' not in host else f'[{host}]'}:{port}", security


def _connect(scheduler: str, host: str, port: int, timeout: float) -> socket.socket:
    try:
        return socket.create_connection((host, port), timeout=timeout)
    except socket.gaierror as exc:
        raise SchedulerError(scheduler, f"unknown host {host!r} ({exc.strerror or exc})") from None
    except TimeoutError:
        raise SchedulerError(scheduler, f"no connection within {timeout:g} s (no route to that address, or a "
                             "firewall)") from None
    except OSError as exc:  # refused, unreachable
        raise SchedulerError(scheduler, f"cannot connect ({exc.strerror or _first_line(exc)})") from None


def _host_port(scheduler: str, location: str) -> tuple[str, int]:
    host, sep, port = location.rpartition(":") if not location.endswith("]") else (location, "", "")
    if not sep:
        host, port = location, str(DEFAULT_PORT)
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    if not host or not (port.isascii() and port.isdigit()) or not 0 < int(port) < 65536:
        raise SchedulerError(scheduler, "not an address: give [tcp://]HOST[:PORT] (PORT 1 to 65535, default "
                             f"{DEFAULT_PORT})")
    return host, int(port)


def _read_handshake(scheduler: str, sock, deadline: float) -> None:
    """The first message a Dask scheduler sends on a new connection: its length (8 bytes), then that
    many bytes of frames, by ``deadline`` (time.monotonic)."""
    head = _read_exactly(scheduler, sock, 8, deadline)
    (size,) = struct.unpack("Q", head)  # as Dask's TCP comm writes it
    if not 8 <= size <= HANDSHAKE_BYTES:
        raise SchedulerError(scheduler, f"connected, but the server there is not a Dask scheduler: it answers "
                             f"{ascii(head.decode('latin-1'))}")
    _read_exactly(scheduler, sock, size, deadline)


def _read_exactly(scheduler: str, sock, n: int, deadline: float) -> bytes:
    data = b""
    while len(data) < n:
        sock.settimeout(_left(deadline))
        chunk = sock.recv(n - len(data))
        if not chunk:
            raise SchedulerError(scheduler, "connected, but the server there closed the connection without a Dask "
                                 "handshake")
        data += chunk
    return data


def _left(deadline: float) -> float:
    left = deadline - time.monotonic()
    if left <= 0:
        raise TimeoutError
    return left
