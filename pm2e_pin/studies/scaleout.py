"""Running the chunks of a map or a sweep: in this process, or as tasks on Dask (``--workers``, ``--scheduler``).

A study is cut into chunks (blocks of poses, or designs) that do not depend on each other, so that
the same chunks give the same numbers whoever computes them: :func:`run_chunks` runs them one after
the other here, or submits each as a task to a ``dask.distributed`` cluster, a ``LocalCluster`` of
N worker processes (``workers=N``) or a running scheduler (``scheduler="tcp://host:8786"``), and
gathers the results in chunk order. Dask is an optional extra (``pip install 'pm2e-pin[dask]'``),
imported only here and only when asked for.

A progress bar (tqdm, with rate and ETA) goes to stderr when stderr is a terminal, and nothing
otherwise. Ctrl-C (KeyboardInterrupt) stops the run: the chunks done so far are returned and the
run is marked partial, so that the caller writes what it has.
"""
from __future__ import annotations

import contextlib
import logging
import sys
from dataclasses import dataclass

from ..errors import Pm2eError

CONNECT_TIMEOUT = 5.0  # s: a scheduler that does not answer within this is reported as unreachable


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
        return _serial(fn, jobs, sizes, progress)
    with dask_client(workers, scheduler) as client:
        return _on_dask(client, fn, jobs, sizes, progress)


def _serial(fn, jobs, sizes, progress) -> Outcome:
    results = [None] * len(jobs)
    try:
        for k, job in enumerate(jobs):
            results[k] = fn(job, progress.update if progress is not None else None)
    except Interrupted as exc:
        results[k] = exc.result
        return Outcome(results, True)
    except KeyboardInterrupt:
        return Outcome(results, True)
    return Outcome(results, False)


def _on_dask(client, fn, jobs, sizes, progress) -> Outcome:
    from distributed import as_completed
    futures = client.map(fn, jobs, pure=False)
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
def dask_client(workers: int | None, scheduler: str | None):
    """A ``distributed.Client``: on a new LocalCluster of ``workers`` processes, or connected to
    ``scheduler`` (fails within CONNECT_TIMEOUT seconds, with one line, if it cannot be reached)."""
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
        try:
            cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                               dashboard_address=None, silence_logs=logging.ERROR)
        except (RuntimeError, OSError) as exc:
            raise ScaleOutError(None, "--workers", f"cannot start a Dask LocalCluster of {workers} worker processes "
                                f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
        client = distributed.Client(cluster)
        try:
            yield client
        finally:
            client.close()
            cluster.close()
        return
    try:
        client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError, ValueError) as exc:
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ScaleOutError(None, "--scheduler", f"cannot reach the Dask scheduler at '{scheduler}' within "
                            f"{CONNECT_TIMEOUT:g} s ({detail})") from None
    try:
        yield client
    finally:
        client.close()
