"""One BLAS thread per process.

pm2e's linear algebra is many small systems (at most a few hundred rows: a pose's equilibrium, a
batch of 6 x 6 blocks), solved one after the other or in parallel processes (``--workers``, Dask).
A multithreaded BLAS gains nothing on matrices that small and loses much where the cores are busy:
its threads wait for each other and for the other processes. Measured on this 2-core machine with
other work running (OpenBLAS, 2 threads by default), one ``exact`` K of Mechanism IV took 654 ms,
and 17.5 ms with one thread (``scripts/benchmark.py`` reports the single-pose latencies).

:func:`one_thread_per_process` is what the ``pm2e`` command does first; maps, sweeps and designs
run each chunk of work under :func:`one_blas_thread` (for Python callers and Dask workers). Either
leaves the thread count alone where the user has set it (``OPENBLAS_NUM_THREADS``,
``OMP_NUM_THREADS`` or ``MKL_NUM_THREADS`` in the environment).
"""
from __future__ import annotations

import contextlib
import os

VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def user_chose() -> bool:
    """Whether the environment sets a BLAS thread count."""
    return any(v in os.environ for v in VARIABLES)


def one_thread_per_process() -> None:
    """One BLAS thread in this process and in the processes it starts (module docstring), unless the
    user chose a count."""
    if user_chose():
        return
    for v in VARIABLES:
        os.environ[v] = "1"  # read by a BLAS loaded later here, and by every worker process started
    from threadpoolctl import threadpool_limits
    threadpool_limits(limits=1, user_api="blas")  # the BLAS already loaded (numpy's, scipy's)


@contextlib.contextmanager
def one_blas_thread():
    """One BLAS thread inside the block (module docstring), unless the user chose a count."""
    if user_chose():
        yield
        return
    from threadpoolctl import threadpool_limits
    with threadpool_limits(limits=1, user_api="blas"):
        yield
