"""The sweep cache: an interrupted sweep resumes from its finished chunks with the uninterrupted result,
a damaged chunk is recomputed, never trusted, and a changed gain or setting misses."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.batch_runs import EngineResult
from ibismc_sym.simulation.nmpc_engine import NmpcResult, SolveStats
from ibismc_sym.simulation.sweep_cache import CACHE_ENV, SweepCache, default_folder, run_sweep, sweep_cache

ROOT = Path(__file__).resolve().parents[1]
BANDS = np.array([0.02, 0.05, 0.0175, 0.05])
CHUNK = 6


@pytest.fixture(scope="module")
def engine(cart_synthesis):
    return BatchEngine(cart_synthesis)


@pytest.fixture(scope="module")
def grid(engine):
    """30 starts over a wide box (some settle, some do not), 2 s runs."""
    starts = np.array([[p, 0.0, a, 0.0] for p in (-0.8, 0.0, 0.8) for a in np.linspace(-1.2, 1.2, 10)])
    return engine.runs(q0=starts, duration=2.0)


@pytest.fixture(scope="module")
def clean(engine, grid):
    """The uninterrupted run, without a cache."""
    return engine.run(grid, settle_band=BANDS)


def _assert_same(a: EngineResult, b: EngineResult) -> None:
    for name, value in b.to_arrays().items():
        np.testing.assert_array_equal(getattr(a, name), value, err_msg=name)


def _chunk_files(folder: Path) -> list[Path]:
    return sorted(folder.rglob("*.npz"))


def test_an_interrupted_sweep_resumes_with_the_uninterrupted_result(engine, grid, clean, tmp_path):
    assert 0 < np.mean(clean.settled) < 1  # both kinds of outcome are compared

    def stop_after_two(done: int, total: int) -> None:
        if done >= 2 * CHUNK:
            raise KeyboardInterrupt
    lines: list[str] = []
    with sweep_cache(tmp_path, report=lines.append) as cache:
        with pytest.raises(KeyboardInterrupt):
            run_sweep(engine, grid, BANDS, on_chunk=stop_after_two, chunk_runs=CHUNK, label="grid")
        assert len(_chunk_files(tmp_path)) == 2
        resumed = run_sweep(engine, grid, BANDS, chunk_runs=CHUNK, label="grid")
        assert cache is not None and cache.stats.reused == 2 * CHUNK and cache.stats.rejected == 0
    assert lines == [f"grid: reused {2 * CHUNK} of {len(grid)} runs from the cache"]
    _assert_same(resumed, clean)
    assert len(_chunk_files(tmp_path)) == len(grid) // CHUNK
    with sweep_cache(tmp_path) as again:  # now whole: every run is read back
        _assert_same(run_sweep(engine, grid, BANDS, chunk_runs=CHUNK), clean)
        assert again is not None and again.stats.reused == len(grid)


def test_a_damaged_chunk_is_recomputed_not_trusted(engine, grid, clean, tmp_path):
    with sweep_cache(tmp_path):
        run_sweep(engine, grid, BANDS, chunk_runs=CHUNK)
    files = _chunk_files(tmp_path)
    assert len(files) == 5
    raw = files[0].read_bytes()
    files[0].write_bytes(raw[: len(raw) // 2])                     # truncated
    files[1].write_bytes(b"not a chunk at all")                   # garbage
    with np.load(files[2]) as z:                                   # a value changed, the checksum kept
        arrays = {k: z[k] for k in z.files}
    arrays["outcome"] = 1 - np.clip(arrays["outcome"], 0, 1)
    np.savez(files[2], **arrays)
    with np.load(files[3]) as z:                                   # another chunk's content under this name
        arrays = {k: z[k] for k in z.files}
    np.savez(files[3], **{**arrays, "key": np.asarray("0" * 64)})
    with sweep_cache(tmp_path) as cache:
        again = run_sweep(engine, grid, BANDS, chunk_runs=CHUNK)
        assert cache is not None and cache.stats.rejected == 4 and cache.stats.reused == CHUNK
    _assert_same(again, clean)
    with sweep_cache(tmp_path) as cache:  # the damaged chunks were written anew
        run_sweep(engine, grid, BANDS, chunk_runs=CHUNK)
        assert cache is not None and cache.stats.reused == len(grid) and cache.stats.rejected == 0


def test_a_changed_gain_model_or_setting_misses(cart_synthesis, engine, grid, tmp_path):
    kappa = engine.param_names.index("kappa1")
    changed_gain = grid.ctrl_params.copy()
    changed_gain[:, kappa] *= 1.01
    variants = {
        "gain": (engine, dataclasses.replace(grid, ctrl_params=changed_gain), BANDS),
        "duration": (engine, dataclasses.replace(grid, duration=grid.duration + 0.1), BANDS),
        "band": (engine, grid, BANDS * 2),
        "controller": (BatchEngine(cart_synthesis, controller="lqr"), None, BANDS),
        "disturbance": (BatchEngine(cart_synthesis, with_disturbance=False), grid, BANDS),
    }
    with sweep_cache(tmp_path) as cache:
        assert cache is not None
        run_sweep(engine, grid, BANDS, chunk_runs=CHUNK)
        for what, (eng, runs, bands) in variants.items():
            runs = eng.own(grid) if runs is None else runs
            before = cache.stats.reused
            run_sweep(eng, runs, bands, chunk_runs=CHUNK)
            assert cache.stats.reused == before, what
        run_sweep(engine, grid, BANDS, chunk_runs=CHUNK)  # the original still hits
        assert cache.stats.reused == len(grid)


def test_a_killed_writers_temporary_file_is_removed_once_stale(engine, grid, tmp_path):
    folder = tmp_path / engine.name
    folder.mkdir()
    old, young = folder / ".abc.npz.x1.tmp", folder / ".abc.npz.x2.tmp"
    for f in (old, young):
        f.write_bytes(b"half a chunk")
    os.utime(old, (time.time() - 2 * 3600,) * 2)
    with sweep_cache(tmp_path):
        run_sweep(engine, grid.take(slice(0, 2)), BANDS, chunk_runs=CHUNK)
    assert not old.exists() and young.exists()


def test_no_cache_reads_and_writes_nothing(engine, grid, clean, tmp_path):
    with sweep_cache(tmp_path):
        with sweep_cache(tmp_path, enabled=False) as none:
            assert none is None
            _assert_same(run_sweep(engine, grid, BANDS, chunk_runs=CHUNK), clean)
    assert _chunk_files(tmp_path) == []


def test_the_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "here"))
    assert default_folder() == tmp_path / "here"
    assert SweepCache().folder == tmp_path / "here"
    monkeypatch.delenv(CACHE_ENV)
    assert default_folder().name == "sweeps" and default_folder().parent.name == "ibismc-sym"


def test_an_nmpc_result_reads_back_whole(engine, grid, clean, tmp_path):
    """The solves' record of an NMPC chunk survives the cache (no NLP solved: a record is made up)."""
    R = len(grid)
    rng = np.random.default_rng(3)
    solves = SolveStats(n_solves=np.full(R, 3), n_failed=np.arange(R) % 2, n_late=np.zeros(R, int),
                        median_s=rng.random(R), max_s=rng.random(R), iterations=np.full(R, 7),
                        times=rng.random(3 * R), messages={"Solve_Succeeded": 2 * R, "Maximum_Iterations": R})
    result = NmpcResult(clean, solves, "nmpc: horizon 40")

    class Stub:  # what the cache asks of an engine to store and read
        name = "cart_pendulum"
        result_type = NmpcResult
    cache = SweepCache(tmp_path)
    cache.store(Stub(), "k" * 64, result)  # type: ignore[arg-type]
    back = cache.load(Stub(), "k" * 64, R)  # type: ignore[arg-type]
    assert isinstance(back, NmpcResult) and back.options == result.options
    _assert_same(back, clean)
    for name in ("n_solves", "n_failed", "median_s", "times", "iterations"):
        np.testing.assert_array_equal(getattr(back.solves, name), getattr(solves, name))
    assert back.solves.messages == solves.messages
    joined = NmpcResult.concat([back, back])
    assert len(joined.outcome) == 2 * R and joined.solves.times.size == 6 * R
    assert cache.load(Stub(), "k" * 64, R - 1) is None  # another length: not this chunk  # type: ignore[arg-type]


def _robustness(out: Path, cache: Path, *extra: str) -> subprocess.Popen:
    env = {**os.environ, CACHE_ENV: str(cache), "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "ibismc_sym.cli", "robustness",
                             str(ROOT / "tests" / "models" / "sim_linear.yaml"), "-o", str(out), "--quick", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


@pytest.mark.slow
def test_robustness_stopped_by_sigterm_resumes_with_the_clean_report(tmp_path):
    cache = tmp_path / "cache"
    proc = _robustness(tmp_path / "a", cache)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None and not _chunk_files(cache):
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    stored = len(_chunk_files(cache))
    assert stored > 0 and not (tmp_path / "a" / "sim_linear" / "robustness.json").exists()
    resumed = _robustness(tmp_path / "a", cache)
    clean = _robustness(tmp_path / "b", tmp_path / "unused", "--no-cache")
    _, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    line = [t for t in err.splitlines() if "runs from the cache (" in t][-1]  # the total over the sweeps
    reused, total = (int(w) for w in line.split("reused ")[1].split(" runs")[0].split(" of "))
    assert 0 < reused < total, line
    _, err = clean.communicate(timeout=300)
    assert clean.returncode == 0, err
    assert "from the cache" not in err and not (tmp_path / "unused").exists()
    a = json.loads((tmp_path / "a" / "sim_linear" / "robustness.json").read_text())
    b = json.loads((tmp_path / "b" / "sim_linear" / "robustness.json").read_text())
    assert a == b


def test_tune_evaluations_inside_a_context_are_stored_and_reused(cart_synthesis, tmp_path):
    """tune's Evaluator runs through run_sweep: inside a sweep_cache context a gain set judged again is read back."""
    from ibismc_sym.analysis.tuning import Evaluator
    from ibismc_sym.core.symbols import GAIN_NAMES
    from ibismc_sym.model.scenarios import Scenarios

    ev = Evaluator(cart_synthesis, Scenarios(count=1, draws=0, duration=2.0))
    g = np.array([[cart_synthesis.model.gains[n] * f for n in GAIN_NAMES] for f in (1.0, 0.5)])
    plain = ev(g)
    with sweep_cache(tmp_path) as cache:
        assert cache is not None
        first = ev(g)
        assert cache.stats.reused == 0 and cache.stats.total > 0
        again = ev(g)
        assert cache.stats.reused == cache.stats.total // 2
    for e in (first, again):
        np.testing.assert_array_equal(e.J, plain.J)
        np.testing.assert_array_equal(e.settled, plain.settled)
