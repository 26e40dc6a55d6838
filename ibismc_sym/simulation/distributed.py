"""Batch runs on a dask.distributed cluster, sharded by runs (candidates x scenarios).

The client sends the workers what they run, not what to derive it from: the `EngineSpec` of
the controller (ibismc_sym.simulation.engine_spec: its generated C and numpy code, the plant's
equations, the reference, the domain), with every task.  A worker builds the batch engine
from it (once per spec and path, then cached) and runs its shards; it never reads the model
file, synthesizes, proves the certificate, starts a process or uses a signal, none of which a
nanny's daemonic worker thread may do.  The shards' results are put back in row order, and a
worker runs the same path (C or numpy) as the client's engine, so a cluster gives exactly the
local result.

A worker process may die in the middle of a sweep (killed, out of memory, its machine gone):
the scheduler then runs its tasks again on the workers left, or on the one its nanny starts.
For that to lose and duplicate nothing, every task is pure and keyed by what it computes (the
spec's digest, the path, the bands and the shard's runs, `Runs.digest`), a result is put in
the row range of its shard whichever worker gave it and however often, and a task depends on
nothing a worker holds: it carries the spec itself (its pickle, some 100 kB, unpickled once a
worker), not a reference to data on another worker, which dies with the worker and stalls
the others fetching it, and a worker's engine cache is rebuilt from that.  A task that
raises is retried `RETRIES` times.

Start a scheduler and workers, then point `ibismc-synth tune --scheduler` at it::

    dask scheduler --port 8786 &
    dask worker tcp://127.0.0.1:8786 --nthreads 1 &
"""

from __future__ import annotations

import hashlib
import pickle
import threading
from typing import Any, Callable, Sequence

import numpy as np

from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.batch_runs import EngineResult, Runs

__all__ = ["run_batch", "run_on_cluster", "run_shards", "close_clients", "SHARD_RUNS", "RETRIES"]

SHARD_RUNS = 256  # runs per task
RETRIES = 2  # a task that raised runs again this often (a lost worker's tasks are rescheduled anyway)

# On a worker: the engines built from the specs it received, by (digest, path).
_ENGINES: dict[tuple[str, str], BatchEngine] = {}
_ENGINES_LOCK = threading.Lock()


def _worker_engine(spec_bytes: bytes, digest: str, backend: str) -> BatchEngine:
    key = (digest, backend)
    with _ENGINES_LOCK:
        if key not in _ENGINES:
            spec = pickle.loads(spec_bytes)  # the client's own pickle of its EngineSpec (see run_shards)
            # one thread: the worker's own processes and threads are the cluster's parallelism
            _ENGINES[key] = BatchEngine(spec, backend, threads=1)
        return _ENGINES[key]


def _shard(spec_bytes: bytes, digest: str, backend: str, runs: Runs, bands: np.ndarray) -> EngineResult:
    return _worker_engine(spec_bytes, digest, backend).run(runs, settle_band=bands)


# On the client: one Client per scheduler address, and each spec's pickle (some 100 kB).
_CLIENTS: dict[str, Any] = {}
_SPECS: dict[str, bytes] = {}


def _client(address: str):
    if address not in _CLIENTS:
        # dask.distributed's import takes about a second: only a run with --scheduler pays for it
        from dask.distributed import Client
        _CLIENTS[address] = Client(address)
    return _CLIENTS[address]


def run_batch(engine: BatchEngine, runs: Runs, bands, scheduler: str | None = None) -> EngineResult:
    """The batch on this machine, or on the dask cluster at `scheduler`: the same result either way.

    Parameters
    ----------
    engine : BatchEngine
    runs : Runs
    bands : sequence of 4 floats
        Absolute settling bands.
    scheduler : str, optional
        A dask.distributed scheduler address; None runs locally.

    Returns
    -------
    EngineResult
    """
    if scheduler is None:
        return engine.run(runs, settle_band=bands)
    return run_on_cluster(scheduler, engine, runs, bands)


def close_clients() -> None:
    """Close the clients this process opened (one per scheduler address)."""
    for client in list(_CLIENTS.values()):
        client.close()
    _CLIENTS.clear()
    _SPECS.clear()


def run_on_cluster(address: str, engine: BatchEngine, runs: Runs, bands) -> EngineResult:
    """Run the batch on the cluster at `address`; the same result as ``engine.run``.

    Parameters
    ----------
    address : str
        The scheduler, e.g. ``tcp://127.0.0.1:8786``.
    engine : BatchEngine
        Its spec is sent to the workers, which run its path (``engine.backend``).
    runs : Runs
    bands : sequence of 4 floats
        Absolute settling bands.

    Returns
    -------
    EngineResult
    """
    n = len(runs)
    shards = [runs.take(slice(i, min(n, i + SHARD_RUNS))) for i in range(0, n, SHARD_RUNS)]
    parts = run_shards(address, engine, shards, bands)
    result = EngineResult.concat(parts)
    result.backend = f"dask {address} ({parts[0].backend if parts else engine.backend})"
    return result


def run_shards(address: str, engine: BatchEngine, shards: Sequence[Runs], bands,
               on_done: Callable[[int, EngineResult], None] | None = None) -> list[EngineResult]:
    """Run each shard as one task on the cluster at `address`; their results, in the shards' order.

    Parameters
    ----------
    address : str
        The scheduler.
    engine : BatchEngine
        Its spec and path (``engine.backend``) are what the workers run.
    shards : sequence of Runs
    bands : sequence of 4 floats
        Absolute settling bands.
    on_done : callable, optional
        Called as ``on_done(i, result)`` as shard i's result arrives (in the order they finish,
        once per shard), e.g. to store it before the others are done.

    Returns
    -------
    list of EngineResult
        Row i is shard i's result.
    """
    client = _client(address)
    digest = engine.spec.digest
    if digest not in _SPECS:
        _SPECS[digest] = pickle.dumps(engine.spec)
    spec = _SPECS[digest]
    b = np.asarray(bands, dtype=float)
    common = hashlib.sha256(f"{digest}:{engine.backend}:{b.tobytes().hex()}".encode()).hexdigest()
    futures: dict[str, Any] = {}
    rows: dict[str, list[int]] = {}
    for i, shard in enumerate(shards):  # equal shards are one task, their rows filled from it
        key = f"ibismc-shard-{hashlib.sha256((common + shard.digest()).encode()).hexdigest()}"
        if key not in futures:
            futures[key] = client.submit(_shard, spec, digest, engine.backend, shard, b, key=key, pure=False,
                                         retries=RETRIES)
        rows.setdefault(key, []).append(i)
    # dask.distributed loads only on this path (see _client)
    from dask.distributed import as_completed
    out: list[EngineResult | None] = [None] * len(shards)
    for future in as_completed(list(futures.values())):
        part = future.result()
        for i in rows[future.key]:
            out[i] = part
            if on_done is not None:
                on_done(i, part)
    missing = [i for i, r in enumerate(out) if r is None]
    assert not missing, f"shards {missing} had no result"  # as_completed yields every future once
    return [r for r in out if r is not None]
