r"""How many threads the FE uses, and holding the libraries to it.

:func:`thread_count`
    The threads one job may use: ``MMC_THREADS`` if set, else the cores this process may run
    on divided among the jobs of a parallel ``make`` (``-jN`` in ``MAKEFLAGS``).
:func:`limit_threads`
    A context that holds the BLAS/LAPACK libraries (NumPy's and SciPy's bundled OpenBLAS, the
    system OpenBLAS CHOLMOD links, OpenMP) through :mod:`threadpoolctl`, and numba's parallel
    kernels through :func:`numba.set_num_threads`, to that count.

Notes
-----
The decision, first match wins:

1. ``MMC_THREADS=n`` (n ≥ 1) in the environment: ``n`` threads.  A sweep running several
   jobs side by side passes each its share this way.
2. ``MAKEFLAGS`` holds ``-jN`` (``make -jN`` exports it to its recipes): the cores divided by
   ``N``, at least 1, so that ``make paper -j2`` on 2 cores runs two single-threaded jobs
   instead of four threads fighting for two cores.
3. Otherwise the cores in the process's CPU affinity mask (``os.sched_getaffinity``; a
   ``taskset`` or a container's cpuset narrows it), else ``os.cpu_count()``.

Oversubscribed OpenBLAS threads spin-wait for each other at every panel, so more threads than
cores make the dense algebra many times slower, which is why the count is held, not left to
each library's default (all cores each).
"""
from __future__ import annotations

import contextlib
import os
import re

__all__ = ["thread_count", "limit_threads", "ENV"]

#: Environment variable that sets the thread count of a job.
ENV = "MMC_THREADS"


def _cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _make_jobs(makeflags: str) -> int:
    """``N`` of ``-jN`` / ``--jobs=N`` in ``MAKEFLAGS`` (1 if absent or unbounded)."""
    m = re.search(r"(?:^|\s)(?:-j\s*|--jobs=)(\d+)", makeflags or "")
    return int(m.group(1)) if m else 1


def thread_count(environ=None) -> int:
    """Threads this job may use (module notes).

    Parameters
    ----------
    environ : mapping, optional
        Environment to read (default ``os.environ``).

    Returns
    -------
    int
        At least 1.

    Raises
    ------
    ValueError
        If ``MMC_THREADS`` is set but not a positive integer.
    """
    env = os.environ if environ is None else environ
    raw = str(env.get(ENV, "")).strip()
    if raw:
        if not raw.isdigit() or int(raw) < 1:
            raise ValueError(f"{ENV}={raw!r}: expected a positive integer")
        return int(raw)
    return max(1, _cores() // _make_jobs(env.get("MAKEFLAGS", "")))


@contextlib.contextmanager
def limit_threads(n=None):
    """Hold BLAS/LAPACK/OpenMP (threadpoolctl) and numba to ``n`` threads inside the block.

    Parameters
    ----------
    n : int, optional
        Thread count (default :func:`thread_count`).

    Yields
    ------
    int
        The count in force.
    """
    from threadpoolctl import threadpool_limits

    n = thread_count() if n is None else max(1, int(n))
    numba_old = None
    try:
        import numba

        numba_old = numba.get_num_threads()
        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
    except (ImportError, ValueError):
        numba_old = None
    try:
        with threadpool_limits(limits=n):
            yield n
    finally:
        if numba_old is not None:
            numba.set_num_threads(numba_old)
