"""What the sweep cache costs and saves on the region-of-attraction grid, against the plain batch in one run.

    .venv/bin/python bench/bench_sweep_cache.py [MODEL.yaml] [--repeat 3]

The baseline is `BatchEngine.run` on the robustness command's full region-of-attraction grid
(ibismc_sym.analysis.robustness.roa_starts) without a cache.  Then, in a fresh cache folder:
`run_sweep` cold (every chunk computed and stored: the cache's overhead), interrupted by a
KeyboardInterrupt once half the runs are stored and run again (the resumed part), and warm (every
chunk read back).  Figures: each wall time as a ratio to the baseline (best of --repeat), the
runs reused, the bytes stored, and whether every result equals the baseline's array by array.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ibismc_sym.analysis.robustness import roa_starts  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.simulation.batch import BatchEngine  # noqa: E402
from ibismc_sym.simulation.scenario_runs import settle_bands  # noqa: E402
from ibismc_sym.simulation.sweep_cache import run_sweep, sweep_cache  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402


def _same(a, b) -> bool:
    return all(np.array_equal(getattr(a, n), v, equal_nan=v.dtype.kind == "f")
               for n, v in b.to_arrays().items() if n != "backend")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model", nargs="?", default=str(ROOT / "examples" / "cart_pendulum.yaml"))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    synthesis = synthesize(load_model(args.model))
    engine = BatchEngine(synthesis)
    _, _, starts = roa_starts(synthesis, False)
    runs = engine.runs(q0=starts)
    bands = settle_bands(synthesis, synthesis.model.scenarios)
    base, ref = float("inf"), None
    for _ in range(args.repeat):
        t = time.perf_counter()
        ref = engine.run(runs, settle_band=bands)
        base = min(base, time.perf_counter() - t)
    assert ref is not None
    times: dict[str, float] = {"cold": float("inf"), "resumed": float("inf"), "warm": float("inf")}
    same, reused_on_resume, size = True, 0, 0
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as folder:
            with sweep_cache(folder):
                t = time.perf_counter()
                same &= _same(run_sweep(engine, runs, bands), ref)
                times["cold"] = min(times["cold"], time.perf_counter() - t)
            size = sum(p.stat().st_size for p in Path(folder).rglob("*.npz"))
        with tempfile.TemporaryDirectory() as folder:
            def half(done: int, total: int) -> None:
                if done >= total // 2:
                    raise KeyboardInterrupt
            with sweep_cache(folder) as cache:
                try:
                    run_sweep(engine, runs, bands, on_chunk=half)
                except KeyboardInterrupt:
                    pass
                assert cache is not None
                before = cache.stats.reused
                t = time.perf_counter()
                same &= _same(run_sweep(engine, runs, bands), ref)
                times["resumed"] = min(times["resumed"], time.perf_counter() - t)
                reused_on_resume = cache.stats.reused - before
                t = time.perf_counter()
                same &= _same(run_sweep(engine, runs, bands), ref)
                times["warm"] = min(times["warm"], time.perf_counter() - t)
    print(f"{synthesis.model.name}: {len(runs)} runs of the region-of-attraction grid, {engine.backend} path, "
          f"{engine.threads} threads")
    print(f"  plain engine.run          {base:8.3f} s   1.00")
    for name, value in times.items():
        print(f"  run_sweep {name:<15} {value:8.3f} s   {value / base:.2f}")
    print(f"  reused on resume: {reused_on_resume} of {len(runs)} runs; stored {size / 1e3:.0f} kB; "
          f"every result equals the plain run's: {same}")


if __name__ == "__main__":
    main()
