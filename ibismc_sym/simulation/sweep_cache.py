"""Sweeps that resume: the finished chunks of a batch kept on disk, reused when it runs again.

    with sweep_cache(report=print) as cache:         # the default folder, or sweep_cache(folder)
        res = run_sweep(engine, runs, bands, label="region of attraction")
    # resumed: "region of attraction: reused 120 of 609 runs from the cache"
    cache.stats.reused, cache.stats.total                # over every sweep of the context

`run_sweep` runs a batch (`BatchEngine`, `NmpcEngine`, locally or on a dask scheduler) in
chunks of `chunk_runs` consecutive runs, and, inside a `sweep_cache` context (or with a
`SweepCache` given), stores each chunk's result as soon as it is finished and reads back
the chunks already stored.  A sweep stopped by Ctrl-C, SIGTERM or a killed process
therefore loses at most the chunks that were running; run again with the same arguments it
reuses the others, and its result equals an uninterrupted run's exactly (row i is run i,
each run's metrics depend on that run alone).  Outside a context, and with
``sweep_cache(enabled=False)``, it is `run_batch`.

What a chunk is stored under decides when it is reused, and is a hash of everything its
result depends on: the engine's `identity` (the `EngineSpec`'s digest, so the model's
content and every generated code, not its path; the C or numpy path; the controller, an
NMPC's options), the settling bands, the chunk's runs (`Runs.digest`: the gains, the
starts, the plant parameters, the period and length, the sensor noise and seed, ...), the
tool's version and the engine's own source.  A changed gain or setting is a different key,
hence a miss, never a stale result.

Where the chunks live: `default_folder`, $IBISMC_SWEEP_CACHE if set, else ``sweeps`` in
the user's cache folder of the platform (~/.cache/ibismc-sym/sweeps on Linux), one folder a
model.  Each chunk is one ``.npz`` file written atomically (ibismc_sym.core.outputs.write_atomic)
that carries its key and a sha256 of its arrays: a file that does not load, names another
key or fails its checksum (truncated, corrupted, hand-edited) is ignored and recomputed;
the temporary file of a writer killed before its rename is removed once it is an hour old.
Deleting the folder clears the cache.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import io
import os
import re
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping

import numpy as np

from ibismc_sym.core.cbuild import cache_dir
from ibismc_sym.core.outputs import write_atomic
from ibismc_sym.core.templating import environment
from ibismc_sym.core.version import __version__
from ibismc_sym.simulation import batch, batch_c, batch_numpy, batch_runs, metrics, plant, sensing
from ibismc_sym.simulation.batch import BatchEngine, runs_bar
from ibismc_sym.simulation.batch_runs import EngineResult, Runs
from ibismc_sym.simulation.distributed import run_batch, run_shards

__all__ = ["CACHE_ENV", "CHUNK_RUNS", "SweepCache", "SweepStats", "default_folder", "sweep_cache", "active_cache",
           "run_sweep"]

CACHE_ENV = "IBISMC_SWEEP_CACHE"
CHUNK_RUNS = 32  # runs a chunk: what an interruption loses at most per thread, and a file's size (~10 kB)
_FORMAT = "ibismc-sweep-chunk-1"
_STALE_S = 3600.0  # a temporary chunk file this old is a killed writer's
# The modules whose code decides a run's metrics beside the spec: a new engine never reads an old one's results.
_ENGINE_MODULES = (batch, batch_c, batch_numpy, batch_runs, metrics, plant, sensing)
_ENGINE_TEMPLATES = ("batch_loop.c.j2",)  # the loop around the spec's code (the spec holds the rest)


def default_folder() -> Path:
    """Where the chunks are stored: $IBISMC_SWEEP_CACHE, else ``sweeps`` in the platform's user cache folder.

    Returns
    -------
    pathlib.Path
    """
    env = os.environ.get(CACHE_ENV, "").strip()
    return Path(env).expanduser() if env else cache_dir() / "sweeps"


def _source_digest() -> str:
    h = hashlib.sha256(__version__.encode())
    for m in _ENGINE_MODULES:
        h.update(Path(m.__file__ or "").read_bytes())
    env = environment()
    assert env.loader is not None  # the package's templates
    for name in _ENGINE_TEMPLATES:
        h.update(env.loader.get_source(env, name)[0].encode())
    return h.hexdigest()


# read when the engine's modules are imported, not at the first sweep: an edit in between is not the running code
_ENGINE_SOURCE = _source_digest()


@dataclass
class SweepStats:
    """What the sweeps of a context reused and ran.

    Parameters
    ----------
    reused, total : int
        Runs read from the cache, and runs asked for, over every sweep of the context.
    rejected : int
        Stored chunks that were found but not trusted (unreadable, another key, a bad checksum).
    """

    reused: int = 0
    total: int = 0
    rejected: int = 0


class SweepCache:
    """A folder of finished chunks (see the module docstring).

    Parameters
    ----------
    folder : path, optional
        Default `default_folder`.
    report : callable, optional
        Called with one line per sweep that reused some of its runs, not all (a resumed sweep:
        "region of attraction, IBISMC: reused 120 of 609 runs from the cache").

    Attributes
    ----------
    folder : pathlib.Path
    stats : SweepStats
    """

    def __init__(self, folder: str | os.PathLike | None = None, report: Callable[[str], None] | None = None):
        self.folder = Path(folder) if folder is not None else default_folder()
        self.report = report
        self.stats = SweepStats()
        self._swept: set[Path] = set()

    def key(self, engine: BatchEngine, bands: np.ndarray, runs: Runs) -> str:
        """The key a chunk of `runs` is stored under: a hash of what its result depends on.

        Parameters
        ----------
        engine : BatchEngine
        bands : numpy.ndarray
            The settling bands.
        runs : Runs
            The chunk.

        Returns
        -------
        str
            sha256, hexadecimal.
        """
        text = f"{_FORMAT}:{_ENGINE_SOURCE}:{engine.identity()}:{np.asarray(bands, float).tobytes().hex()}"
        return hashlib.sha256(f"{text}:{runs.digest()}".encode()).hexdigest()

    def _path(self, engine: BatchEngine, key: str) -> Path:
        model = re.sub(r"[^A-Za-z0-9_.-]", "_", engine.name)[:64] or "model"
        folder = self.folder / model
        if folder not in self._swept:  # a killed writer's temporary files, once a folder and process
            self._swept.add(folder)
            _remove_stale_temporaries(folder)
        return folder / f"{key}.npz"

    def load(self, engine: BatchEngine, key: str, n_runs: int) -> EngineResult | None:
        """The stored result of the chunk `key`, or None when there is none or it is not to be trusted.

        Parameters
        ----------
        engine : BatchEngine
            Its `result_type` reads the arrays back.
        key : str
        n_runs : int
            The chunk's runs: a result of another length is not trusted.

        Returns
        -------
        EngineResult or None
        """
        path = self._path(engine, key)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {name: z[name] for name in z.files}
            stored_key, checksum = str(arrays.pop("key")), str(arrays.pop("checksum"))
            result = engine.result_type.from_arrays(arrays)
            ok = stored_key == key and checksum == _checksum(arrays) and len(result.outcome) == n_runs
        except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile):
            ok = False
        if not ok:
            self.stats.rejected += 1
            return None
        return result

    def store(self, engine: BatchEngine, key: str, result: EngineResult) -> None:
        """Write the chunk's result atomically (a reader sees it whole or not at all).

        Parameters
        ----------
        engine : BatchEngine
        key : str
        result : EngineResult
        """
        path = self._path(engine, key)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = result.to_arrays()
        payload: dict[str, Any] = {**arrays, "key": np.asarray(key), "checksum": np.asarray(_checksum(arrays))}
        buf = io.BytesIO()
        np.savez(buf, **payload)
        write_atomic(path, buf.getvalue())


def _remove_stale_temporaries(folder: Path) -> None:
    """Remove write_atomic's temporary files older than `_STALE_S`: a writer killed before its rename
    left them (a younger one may be another process's write in progress)."""
    now = time.time()
    for tmp in folder.glob(".*.npz.*.tmp"):
        with contextlib.suppress(OSError):
            if now - tmp.stat().st_mtime > _STALE_S:
                tmp.unlink()


def _checksum(arrays: Mapping[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
        h.update(a.tobytes())
    return h.hexdigest()


_ACTIVE: contextvars.ContextVar[SweepCache | None] = contextvars.ContextVar("ibismc_sweep_cache", default=None)


def active_cache() -> SweepCache | None:
    """The cache of the innermost `sweep_cache` context, or None.

    Returns
    -------
    SweepCache or None
    """
    return _ACTIVE.get()


@contextlib.contextmanager
def sweep_cache(folder: str | os.PathLike | None = None, *, enabled: bool = True,
                report: Callable[[str], None] | None = None) -> Iterator[SweepCache | None]:
    """Every `run_sweep` inside stores and reuses its chunks in `folder`.

    Parameters
    ----------
    folder : path, optional
        Default `default_folder` ($IBISMC_SWEEP_CACHE, else the platform's user cache).
    enabled : bool, optional
        False: no cache inside (what ``--no-cache`` asks for), even where an outer context has one.
    report : callable, optional
        Given a line per sweep that reused some of its runs, not all (see `SweepCache`).

    Yields
    ------
    SweepCache or None
        Its `stats` count what the sweeps reused; None when not enabled.
    """
    cache = SweepCache(folder, report) if enabled else None
    token = _ACTIVE.set(cache)
    try:
        yield cache
    finally:
        _ACTIVE.reset(token)


def run_sweep(engine: BatchEngine, runs: Runs, bands, scheduler: str | None = None, *,
              cache: SweepCache | None = None, label: str = "", progress: bool = False,
              on_chunk: Callable[[int, int], None] | None = None, chunk_runs: int = CHUNK_RUNS) -> EngineResult:
    """The batch, its finished chunks stored and the stored ones reused (module docstring).

    Parameters
    ----------
    engine : BatchEngine
        A `BatchEngine` or an `NmpcEngine`.
    runs : Runs
    bands : sequence of 4 floats
        Absolute settling bands.
    scheduler : str, optional
        A dask.distributed scheduler; None runs in this process.  An `NmpcEngine` runs here.
    cache : SweepCache, optional
        Default `active_cache`; with neither, the plain `run_batch`.
    label : str, optional
        The sweep's name in the report line.
    progress : bool, optional
        A tqdm bar over the runs (the reused ones counted at once).
    on_chunk : callable, optional
        Called as ``on_chunk(done, total)`` (runs) after each chunk is stored.
    chunk_runs : int, optional
        Runs a chunk (part of the key: the same sweep with another size reuses nothing).

    Returns
    -------
    EngineResult
        Of ``engine.result_type``; equal, array by array, to ``engine.run(runs, settle_band=bands)``.

    Raises
    ------
    ValueError
        `chunk_runs` below 1.
    """
    if chunk_runs < 1:
        raise ValueError(f"chunk_runs must be at least 1, not {chunk_runs}")
    cache = cache if cache is not None else active_cache()
    b = np.asarray(bands, dtype=float)
    if cache is None:
        if scheduler is None or engine.result_type is not EngineResult:
            return engine.run(runs, settle_band=b)
        return run_batch(engine, runs, b, scheduler)
    n = len(runs)
    chunks = [runs.take(slice(a, min(n, a + chunk_runs))) for a in range(0, n, chunk_runs)]
    keys = [cache.key(engine, b, c) for c in chunks]
    parts: list[EngineResult | None] = [cache.load(engine, k, len(c)) for k, c in zip(keys, chunks)]
    reused = sum(len(c) for c, p in zip(chunks, parts) if p is not None)
    todo = [i for i, p in enumerate(parts) if p is None]
    done = reused
    with runs_bar(n, progress, label or "sweep") as bar:
        bar.update(reused)

        def finished(i: int, result: EngineResult) -> None:
            nonlocal done
            cache.store(engine, keys[i], result)
            parts[i] = result
            done += len(chunks[i])
            bar.update(len(chunks[i]))
            if on_chunk is not None:
                on_chunk(done, n)
        try:
            if scheduler is not None and engine.result_type is EngineResult and todo:
                run_shards(scheduler, engine, [chunks[i] for i in todo], b, lambda j, r: finished(todo[j], r))
            else:
                for i in todo:
                    finished(i, engine.run(chunks[i], settle_band=b))
        finally:
            cache.stats.reused += reused
            cache.stats.total += n
            if 0 < reused < n and cache.report is not None:  # a resumed sweep; whole ones are in the stats
                cache.report(f"{label + ': ' if label else ''}reused {reused} of {n} runs from the cache")
    out = [p for p in parts if p is not None]
    return engine.result_type.concat(out) if out else engine.run(runs, settle_band=b)
