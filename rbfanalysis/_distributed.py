"""A chunked map, in-process or on a Dask cluster: the one way the package spreads work.

:func:`map_chunks` runs ``func(task)`` for each task and returns the results in task order. With
``client=None`` it runs them here, one after the other. With a ``distributed.Client`` (or a
scheduler address, for which a client is opened and closed again) each task is one Dask task with
its own key (``name``, a token of the call, the index): a worker that dies mid-task has its tasks
rescheduled by the scheduler on another worker (and ``retries`` re-runs a task that raised), and
the results are gathered by key, so every chunk is counted once. ``func`` must be a module-level
function (pickled by reference) and deterministic in its task: the numbers are then the same, bit
for bit, whichever worker runs a chunk (workers of one instruction set: see
:mod:`rbfanalysis.simulation.simd`).

Workers keep what a task built in their process (the compiled batch kernel is loaded once per
worker, :func:`rbfanalysis.simulation.simd.soa_kernel`). Dask is an optional extra
(``pip install "rbfanalysis[distributed]"``); it is imported only when a client is asked for.

Progress (when ``progress``): a tqdm bar on stderr over the finished tasks where stderr is a
terminal, with words (``campaign 3/10 chunks``); where it is not (a log), a line every
:data:`LOG_INTERVAL` seconds. Never on stdout, so ``--json`` output stays one object.

Ctrl-C on a cluster: the futures are cancelled and the cluster's own shutdown messages are kept
off stderr; the workers of :func:`local_client` ignore SIGINT (the terminal sends it to the
whole process group), so they stop when the command closes them, without tracebacks.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterable, Sequence

__all__ = ["require_distributed", "open_client", "local_client", "map_chunks", "progress_bar",
           "LogProgress", "LOG_INTERVAL", "SCHEDULER_TIMEOUT", "WORKER_LOG_VARIABLE",
           "quiet_cluster"]

LOG_INTERVAL = 5.0
"""Seconds between two progress lines where stderr is not a terminal."""
WORKER_LOG_VARIABLE = "DASK_LOGGING__DISTRIBUTED"
"""Dask's setting of its log level, from the environment the local workers start in."""
SCHEDULER_TIMEOUT = 5.0
"""Seconds to wait for a scheduler given by its address before giving up."""


def require_distributed():
    """The ``distributed`` module, or an ImportError saying how to install it."""
    try:
        import distributed
    except ImportError:
        raise ImportError("running on a Dask cluster needs the optional extra: "
                          "pip install \"rbfanalysis[distributed]\"") from None
    return distributed


@contextlib.contextmanager
def open_client(client):
    """``client`` as a ``distributed.Client``: a client is used as it is, an address string gets
    a client of its own (closed on exit), None stays None (in-process)."""
    if client is None or not isinstance(client, str):
        yield client
        return
    distributed = require_distributed()
    own = distributed.Client(client, set_as_default=False, timeout=SCHEDULER_TIMEOUT)
    try:
        yield own
    finally:
        with quiet_cluster():
            own.close()


@contextlib.contextmanager
def quiet_cluster():
    """Keep Dask's and tornado's log messages (a worker killed at shutdown, a closed connection,
    keys forgotten after a cancel) off stderr for the duration: what matters is said by the
    command (nested uses restore the levels in order)."""
    # every logger of the two families, not only their roots: Dask's logging configuration sets
    # levels of its own on children ("tornado.application: error"), which a root's level does
    # not override
    names = {"distributed", "tornado"} | {
        name for name in logging.root.manager.loggerDict
        if name.split(".")[0] in ("distributed", "tornado")}
    loggers = [logging.getLogger(name) for name in sorted(names)]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)


@contextlib.contextmanager
def local_client(n_workers: int, threads_per_worker: int = 1):
    """A ``LocalCluster`` of ``n_workers`` worker processes on this machine, and its client;
    both closed on exit."""
    distributed = require_distributed()
    # the worker processes inherit an ignored SIGINT (Ctrl-C reaches this process alone) and
    # log only what is critical: a task cancelled by Ctrl-C, a heartbeat lost while the cluster
    # shuts down are no news to the user (a task's own error reaches this process and is
    # reported by the command)
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    level = os.environ.get(WORKER_LOG_VARIABLE)
    os.environ[WORKER_LOG_VARIABLE] = "critical"
    try:
        cluster = distributed.LocalCluster(n_workers=int(n_workers),
                                           threads_per_worker=int(threads_per_worker),
                                           processes=True, dashboard_address=":0")
    finally:
        signal.signal(signal.SIGINT, previous)
        if level is None:
            os.environ.pop(WORKER_LOG_VARIABLE, None)
        else:
            os.environ[WORKER_LOG_VARIABLE] = level
    try:
        with distributed.Client(cluster, set_as_default=False) as client:
            yield client
    finally:
        with quiet_cluster():
            cluster.close(timeout=30)


def progress_bar(total: int, enabled: bool, desc: str, unit: str = "chunk",
                 leave: bool = True, initial: int = 0):
    """Progress on stderr: a tqdm bar with words (``desc n/total unit``) on a terminal, a line
    every :data:`LOG_INTERVAL` seconds elsewhere (a log), nothing when not ``enabled``; an
    object with ``update(n)`` and ``close()``."""
    if not enabled:
        return _NoBar()
    if _isatty(sys.stderr):
        from tqdm import tqdm
        return tqdm(total=total, desc=desc, file=sys.stderr, unit=unit, leave=leave,
                    initial=initial,
                    bar_format="{desc} {n_fmt}/{total_fmt} " + unit
                               + " |{bar}| {elapsed}<{remaining}")
    return LogProgress(total, desc, unit, initial)


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # None, or a closed stream
        return False


class _NoBar:
    def update(self, n=1):
        pass

    def close(self):
        pass


class LogProgress:
    """Progress lines for a log: ``desc n/total unit (p %), t s`` every ``interval`` seconds
    (from a daemon thread, so that a line comes while a long chunk runs), and a last line on
    close when any was written."""

    def __init__(self, total: int, desc: str, unit: str, initial: int = 0,
                 interval: float | None = None):
        self.total, self.desc, self.unit, self.n = int(total), desc, unit, int(initial)
        self.interval = LOG_INTERVAL if interval is None else float(interval)
        self._t0 = time.monotonic()
        self._written = None  # the count of the last line written
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._tick, daemon=True,
                                        name="rbfanalysis-progress")
        self._thread.start()

    def _tick(self) -> None:
        while not self._stop.wait(self.interval):
            self._write()

    def update(self, n: int = 1) -> None:
        self.n += n

    def _write(self) -> None:
        n = self.n
        share = 100.0 * n / self.total if self.total else 100.0
        with contextlib.suppress(OSError, ValueError, AttributeError):
            sys.stderr.write(f"{self.desc} {n}/{self.total} {self.unit} ({share:.0f} %), "
                             f"{time.monotonic() - self._t0:.0f} s\n")
            sys.stderr.flush()
        self._written = n

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        if self._written is not None and self._written != self.n:
            self._write()


def map_chunks(func: Callable, tasks: Iterable, client=None, progress: bool = False,
               name: str = "rbf-chunk", on_result: Callable | None = None,
               retries: int = 2, on_progress: Callable | None = None,
               sizes: Sequence[int] | None = None, desc: str | None = None,
               unit: str = "chunks", total: int | None = None) -> list:
    """``[func(t) for t in tasks]``, in-process or on a Dask cluster (see the module docstring).

    Parameters
    ----------
    func : callable
        A module-level function of one task.
    tasks : iterable
        The tasks (picklable).
    client : distributed.Client, str or None
        Where to run: a client, a scheduler address, or None for in-process.
    progress : bool
        Progress on stderr (:func:`progress_bar`).
    name : str
        Prefix of the Dask keys (``name-TOKEN-0``, ``name-TOKEN-1``, ..., the token new for
        each call), as the dashboard shows them.
    on_result : callable, optional
        ``on_result(index, result)`` as each task finishes (in the order they finish; on the
        client's side), for example to write each chunk to disk.
    retries : int
        Times Dask re-runs a task that raised (a dead worker's tasks are rescheduled anyway).
    on_progress : callable, optional
        ``on_progress(done)`` after each task, with the items of the finished tasks so far.
    sizes : sequence of int, optional
        Items per task for ``on_progress`` (default: 1 each).
    desc, unit : str, optional
        The words of the progress (default ``name`` and ``"chunks"``).
    total : int, optional
        Tasks in all, when some were done before (default: ``len(tasks)``); the progress
        starts at ``total - len(tasks)``.

    Returns
    -------
    list
        The results, in the order of ``tasks``.

    Examples
    --------
    >>> from rbfanalysis._distributed import map_chunks
    >>> map_chunks(abs, [-1, 2, -3], on_progress=print, sizes=[2, 2, 1])
    2
    4
    5
    [1, 2, 3]
    """
    tasks = list(tasks)
    sizes = [1] * len(tasks) if sizes is None else list(sizes)
    total = len(tasks) if total is None else max(int(total), len(tasks))
    bar = progress_bar(total, progress, desc or name, unit=unit, initial=total - len(tasks))
    results: list = [None] * len(tasks)
    done = 0

    def finished(i, res):
        nonlocal done
        results[i] = res
        if on_result is not None:
            on_result(i, res)
        bar.update(1)
        done += sizes[i]
        if on_progress is not None:
            on_progress(done)

    try:
        with open_client(client) as cl:
            if cl is None:
                for i, task in enumerate(tasks):
                    finished(i, func(task))
                return results
            distributed = require_distributed()
            call = uuid.uuid4().hex[:12]  # two calls never share keys (nor results)
            keys = [f"{name}-{call}-{i}" for i in range(len(tasks))]
            index = {key: i for i, key in enumerate(keys)}
            futures = cl.map(func, tasks, key=keys, retries=int(retries), pure=False)
            try:
                # one future per key, yielded once (a retried or rescheduled task stays the
                # same future): each chunk is stored and counted once
                for fut, res in distributed.as_completed(futures, loop=cl.loop,
                                                         with_results=True):
                    finished(index[fut.key], res)
            except BaseException:
                # Ctrl-C or a failed task: the others are cancelled, quietly
                with quiet_cluster(), contextlib.suppress(Exception):
                    cl.cancel(futures)
                raise
            return results
    finally:
        bar.close()
