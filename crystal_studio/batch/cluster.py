"""A Dask client: on an existing scheduler, or on a LocalCluster sized to this machine."""

from __future__ import annotations

import contextlib
import logging
import os
import re
from collections.abc import Iterator
from pathlib import Path

from .errors import BatchError

__all__ = ["dask_client", "local_cluster"]

#: The renderer's threads per process (read by renderer.threads when it is imported).
THREADS_ENV = "CRYSTAL_STUDIO_THREADS"
#: How long to wait for a scheduler that does not answer (seconds).
CONNECT_TIMEOUT = 10
#: ``tcp://HOST:PORT`` (or tls://, ws://, wss://; the scheme may be left out).
_ADDRESS = re.compile(r"((tcp|tls|ws|wss)://)?(\[[0-9A-Fa-f:]+\]|[A-Za-z0-9_.-]+):\d{1,5}")


def local_cluster(workers: int | None = None, *, processes: bool = True):
    """A ``LocalCluster`` on loopback: ``workers`` single-threaded processes (default one a core).

    Each worker's renders get cores / workers threads (``CRYSTAL_STUDIO_THREADS``, which
    the renderer reads at import), so the machine is used once, not oversubscribed; a
    value already in the environment wins. No dashboard is started.
    """
    import dask
    from distributed import LocalCluster

    cores = os.cpu_count() or 1
    n = workers or cores
    options = dict(n_workers=n, threads_per_worker=1, processes=processes,
                   dashboard_address=None, silence_logs=logging.ERROR)
    if not processes:
        return LocalCluster(**options)
    threads = os.environ.get(THREADS_ENV) or str(max(1, cores // n))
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


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator:
    """Yield a ``distributed.Client``; close it (and a cluster started here) on exit.

    Parameters
    ----------
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running scheduler, or the JSON file a scheduler wrote
        (``dask scheduler --scheduler-file``). Without it a LocalCluster starts.
    workers : int, optional
        LocalCluster worker processes (default: one per core).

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
        where = {"address": scheduler}
        if scheduler.endswith(".json") and Path(scheduler).is_file():
            where = {"scheduler_file": scheduler}
        elif not _ADDRESS.fullmatch(scheduler):
            raise BatchError("expected a scheduler address tcp://HOST:PORT or a scheduler "
                             "file (.json)", source=scheduler)
        try:
            client = Client(**where, timeout=CONNECT_TIMEOUT, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            raise BatchError(f"cannot reach the Dask scheduler: {exc}",
                             source=scheduler) from None
        try:
            yield client
        finally:
            client.close()
        return
    with local_cluster(workers) as cluster, Client(cluster, set_as_default=False) as client:
        yield client
