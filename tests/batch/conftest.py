"""Fixtures for the batch tests: one 2-worker LocalCluster (processes, loopback TCP).

The cluster is shared by the whole session: starting worker processes costs seconds on
two cores. Images are tiny (48×48) so every test stays quick once kernels are cached.
"""

from __future__ import annotations

import pytest

from crystal_studio.batch.cluster import local_cluster


@pytest.fixture(scope="session")
def cluster():
    """A LocalCluster of two single-threaded worker processes on tcp://127.0.0.1."""
    with local_cluster(2) as c:
        yield c


@pytest.fixture(scope="session")
def client(cluster):
    from distributed import Client

    with Client(cluster, set_as_default=False) as c:
        c.wait_for_workers(2, timeout=120)
        yield c


#: A tiny crystal-sphere turntable: 48×48, 1 sample per pixel.
def turntable_spec(frames=12, **extra):
    return {"scene": "crystal-sphere", "width": 48, "height": 48, "samples": 1,
            "turntable": {"frames": frames, "axis": [0, 1, 0], "degrees": 360}, **extra}
