"""Batch runs on a dask.distributed cluster, sharded by runs (candidates x scenarios).

The client sends the workers what they run, not what to derive it from: the `EngineSpec` of
the controller (ibismc_sym.simulation.engine_spec: its generated C and numpy code, the plant's
equations, the reference, the domain), scattered to every worker once per cluster.  A worker
builds the batch engine from it (once per spec and path, then cached) and runs its shards;
it never reads the model file, synthesizes, proves the certificate, starts a process or
uses a signal, none of which a nanny's daemonic worker thread may do.  The shards' results
are put back in row order, and a worker runs the same path (C or numpy) as the client's
engine, so a cluster gives exactly the local result.

Start a scheduler and workers, then point `ibismc-synth tune --scheduler` at it::

    dask scheduler --port 8786 &
    dask worker tcp://127.0.0.1:8786 --nthreads 1 &
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.batch_runs import EngineResult, Runs
from ibismc_sym.simulation.engine_spec import EngineSpec

__all__ = ["run_batch", "run_on_cluster", "close_clients", "SHARD_RUNS"]

SHARD_RUNS = 256  # runs per task

# On a worker: the engines built from the specs it received, by (digest, path).
_ENGINES: dict[tuple[str, str], BatchEngine] = {}
_ENGINES_LOCK = threading.Lock()


def _worker_engine(spec: EngineSpec, backend: str) -> BatchEngine:
    key = (spec.digest, backend)
    with _ENGINES_LOCK:
        if key not in _ENGINES:
            # one thread: the worker's own processes and threads are the cluster's parallelism
            _ENGINES[key] = BatchEngine(spec, backend, threads=1)
        return _ENGINES[key]


def _shard(spec: EngineSpec, backend: str, runs: Runs, bands: np.ndarray) -> EngineResult:
    return _worker_engine(spec, backend).run(runs, settle_band=bands)


# On the client: one Client per scheduler address, and the spec futures already scattered.
_CLIENTS: dict[str, Any] = {}
_SCATTERED: dict[tuple[str, str], Any] = {}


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
    _SCATTERED.clear()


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
    client = _client(address)
    key = (address, engine.spec.digest)
    if key not in _SCATTERED:
        _SCATTERED[key] = client.scatter(engine.spec, broadcast=True, hash=False)
    spec = _SCATTERED[key]
    n = len(runs)
    shards = [runs.take(slice(i, min(n, i + SHARD_RUNS))) for i in range(0, n, SHARD_RUNS)]
    futures = client.map(_shard, [spec] * len(shards), [engine.backend] * len(shards), shards,
                         [np.asarray(bands, dtype=float)] * len(shards), pure=False)
    parts = client.gather(futures)
    result = EngineResult.concat(parts)
    result.backend = f"dask {address} ({parts[0].backend if parts else engine.backend})"
    return result
