"""A Dask client: on an existing scheduler, or on a LocalCluster sized to this machine."""

from __future__ import annotations

import contextlib
import logging
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from .errors import BatchError

__all__ = ["LocalMode", "check_scheduler", "dask_client", "local_cluster", "render_threads"]

#: The renderer's threads per process (read by renderer.threads when it is imported).
THREADS_ENV = "CRYSTAL_STUDIO_THREADS"
#: How long to wait for a scheduler that does not answer (seconds).
CONNECT_TIMEOUT = 10
#: ``tcp://HOST:PORT`` (or tls://, ws://, wss://; the scheme may be left out).
_ADDRESS = re.compile(r"((tcp|tls|ws|wss)://)?(\[[0-9A-Fa-f:]+\]|[A-Za-z0-9_.-]+):\d{1,5}")


def render_threads(workers: int | None = None) -> int:
    """Renderer threads for each of ``workers`` renders running at once on this machine.

    cores / workers (at least 1); ``CRYSTAL_STUDIO_THREADS`` set by hand wins.
    """
    cores = os.cpu_count() or 1
    return int(os.environ.get(THREADS_ENV) or max(1, cores // (workers or cores)))


@dataclass(frozen=True)
class LocalMode:
    """How a local cluster was started, for the frames' tasks.

    ``threads`` is the renderer thread cap each task sets for itself (in-process
    workers share this process's renderer, so each keeps to its share of the cores);
    None for worker processes, which read ``CRYSTAL_STUDIO_THREADS`` at import.
    """

    processes: bool
    workers: int
    threads: int | None


def local_cluster(workers: int | None = None, *, processes: bool = True):
    """A ``LocalCluster`` sized to this machine (default: one worker a core). No dashboard.

    Parameters
    ----------
    workers : int, optional
        Frames rendered at once (default: one per core).
    processes : bool
        True: ``workers`` single-threaded worker processes on 127.0.0.1 (TCP), each
        renderer given cores / workers threads through ``CRYSTAL_STUDIO_THREADS`` (a value
        already in the environment wins). False: one worker in this process with
        ``workers`` task threads and an in-process scheduler: no process to spawn and the
        kernels already loaded here; the tasks cap their own renderer threads (see
        :class:`LocalMode` and :func:`renderer.threads.limit`).
    """
    import dask
    from distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    # No dashboard; the scheduler's small HTTP server (health checks) on a free loopback
    # port rather than 8787 on every interface, which another cluster may hold.
    quiet = dict(dashboard_address=None, silence_logs=logging.ERROR,
                 scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
    if not processes:  # a failed frame is reported by run_batch, not logged by Dask again
        return LocalCluster(n_workers=1, threads_per_worker=n, processes=False,
                            **{**quiet, "silence_logs": logging.CRITICAL})
    options = dict(n_workers=n, threads_per_worker=1, processes=True, **quiet)
    threads = str(render_threads(n))
    # A spawned worker re-imports the parent's __main__ (and with it the renderer) before
    # the Nanny's `env` applies; only the environment it is spawned with comes early
    # enough. The Nanny sets that in this process: put back what was here afterwards.
    saved = os.environ.get(THREADS_ENV)
    try:
        with dask.config.set({f"distributed.nanny.pre-spawn-environ.{THREADS_ENV}": threads}):
            return LocalCluster(**options, host="127.0.0.1", protocol="tcp",
                                env={THREADS_ENV: threads})
    finally:
        if saved is None:
            os.environ.pop(THREADS_ENV, None)
        else:
            os.environ[THREADS_ENV] = saved


def check_scheduler(scheduler: str) -> dict:
    """The ``distributed.Client`` arguments for a scheduler address or scheduler file.

    Raises
    ------
    BatchError
        Neither ``tcp://HOST:PORT`` (scheme optional) nor an existing ``.json`` file.
    """
    if scheduler.endswith(".json") and Path(scheduler).is_file():
        return {"scheduler_file": scheduler}
    if not _ADDRESS.fullmatch(scheduler):
        raise BatchError("expected a scheduler address tcp://HOST:PORT or a scheduler "
                         "file (.json)", source=scheduler)
    return {"address": scheduler}


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None, *,
                processes: bool = False) -> Iterator[tuple[object, LocalMode | None]]:
    """Yield ``(client, mode)``; close the client (and a cluster started here) on exit.

    ``mode`` is the :class:`LocalMode` of a local cluster started here, None for a
    scheduler.

    Parameters
    ----------
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running scheduler, or the JSON file a scheduler wrote
        (``dask scheduler --scheduler-file``). Without it a LocalCluster starts.
    workers : int, optional
        Local cluster workers: frames rendered at once (default: one per core).
    processes : bool
        Local cluster of worker processes instead of task threads in this process
        (see :func:`local_cluster`).

    Raises
    ------
    BatchError
        When the scheduler cannot be reached, or Dask is not installed.
    """
    try:
        from distributed import Client
    except ImportError as exc:
        raise BatchError(f"batch rendering needs dask[distributed] ({exc})") from None
    if scheduler is not None:
        where = check_scheduler(scheduler)
        try:
            client = Client(**where, timeout=CONNECT_TIMEOUT, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise BatchError(f"cannot reach the Dask scheduler: {exc}",
                             source=scheduler) from None
        try:
            yield client, None
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    mode = LocalMode(processes=processes, workers=n,
                     threads=None if processes else render_threads(n))
    with (local_cluster(n, processes=processes) as cluster,
          Client(cluster, set_as_default=False) as client):
        yield client, mode
