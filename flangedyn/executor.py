"""The one parallel runner of the studies (`flangedyn.sweep`, `flangedyn.bifurcation`).

``run_chunks(fn, cases, chunk_size, *args, ...)`` calls ``fn(chunk_of_cases, *args)``
for consecutive chunks of ``cases`` and returns one result per case, in the cases'
order, whichever way it ran:

- in this process (``workers`` 0 or 1);
- on local worker processes (the default): started from a fork server, never forked
  from the caller (a process forked from a server would keep its listening socket,
  and forking a process with threads, a server or a dashboard, is unsafe), each with
  the kernels warm (`warm`) and, with ``nice``, at a lower priority;
- on a Dask cluster (``client``: a ``dask.distributed.Client`` or a scheduler address).

``cancel`` (a ``threading.Event``) stops it: pending chunks are dropped, the local
workers still computing a chunk are stopped (not waited for: a niced worker on a
busy machine took minutes to end a chunk nobody wanted, and held the server's
workers from the next study in line), and the cases not done have None.
``progress(done, total)`` is called after each chunk.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

#: how long to wait for a dask scheduler before giving up with a message
SCHEDULER_TIMEOUT = "5s"
#: how often a local run looks at ``cancel`` [s]
POLL_S = 0.2


def warm(nice: int = 0) -> None:
    """A worker's set-up: its priority lowered by ``nice`` (background work: the
    machine's interactive processes come first) and every kernel compiled."""
    if nice:
        os.nice(nice)
    from .solvers import warmup
    warmup()


def chunked(total: int, chunk_size: int) -> list[list[int]]:
    """The indices ``0..total-1`` in consecutive chunks of ``chunk_size``."""
    size = max(1, int(chunk_size))
    return [list(range(i, min(total, i + size))) for i in range(0, total, size)]


def run_chunks(fn: Callable, cases: Sequence, chunk_size: int, *args,
               workers: int | None = None, client=None, nice: int = 0,
               progress: Callable[[int, int], None] | None = None,
               cancel: threading.Event | None = None, warm_here: bool = True) -> list:
    """``fn(chunk, *args)`` (a list of results, one per case of the chunk) over
    ``cases``; the results in order, None for a case cancelled.

    ``fn`` must be a module-level function (it is sent to the workers by name).
    ``workers``: local processes (default: all cores; 0 or 1: in this process, after
    `warm` unless ``warm_here`` is False); ``client``: a Dask cluster instead."""
    cases = list(cases)
    total = len(cases)
    out: list = [None] * total
    done = 0

    def record(idx, rows):
        nonlocal done
        for i, r in zip(idx, rows):
            out[i] = r
        done += len(idx)
        if progress:
            progress(done, total)

    chunks = chunked(total, chunk_size)
    workers = (os.cpu_count() or 1) if workers is None else workers
    if client is not None:
        _run_dask(client, fn, cases, chunks, args, record, cancel)
    elif workers <= 1:
        if warm_here:
            warm()
        for idx in chunks:
            if cancel is not None and cancel.is_set():
                break
            record(idx, fn([cases[i] for i in idx], *args))
    else:
        with ProcessPoolExecutor(max_workers=workers, initializer=warm, initargs=(nice,),
                                 mp_context=multiprocessing.get_context("forkserver")) as ex:
            pending = {ex.submit(fn, [cases[i] for i in idx], *args): idx for idx in chunks}
            cancelled = False
            try:
                while pending:
                    finished, _ = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
                    for f in finished:
                        record(pending.pop(f), f.result())
                    if cancel is not None and cancel.is_set():
                        cancelled = True
                        for f in pending:
                            f.cancel()
                        break
            finally:
                if cancelled:
                    stop_workers(ex)
                ex.shutdown(wait=True, cancel_futures=True)
    return out


def stop_workers(ex: ProcessPoolExecutor) -> None:
    """Stop ``ex``'s worker processes now, whatever chunk they are computing (the
    executor's own ``terminate_workers`` from Python 3.14 on; before it, its process
    table, the one way there is)."""
    if hasattr(ex, "terminate_workers"):
        ex.terminate_workers()
        return
    for proc in list(getattr(ex, "_processes", {}).values()):
        if proc.is_alive():
            proc.terminate()


def _run_dask(client, fn, cases, chunks, args, record, cancel) -> None:
    from dask.distributed import Client, as_completed

    own = False
    if isinstance(client, str):
        address = client
        try:
            client = Client(address, timeout=SCHEDULER_TIMEOUT)
        except (OSError, TimeoutError) as e:
            raise ValueError(f"cannot reach the dask scheduler at {address} within "
                             f"{SCHEDULER_TIMEOUT}: {type(e).__name__}") from None
        own = True
    try:
        futures = {}
        for idx in chunks:
            f = client.submit(fn, [cases[i] for i in idx], *args, pure=False)
            futures[f] = idx
        for f in as_completed(list(futures)):
            record(futures[f], f.result())
            if cancel is not None and cancel.is_set():
                client.cancel([g for g in futures if not g.done()])
                break
    finally:
        if own:
            client.close()
