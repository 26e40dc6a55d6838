"""Synthesis speed: the whole cart-pendulum synthesis, parse to certificate.

Prints the median wall time over several runs, the stage timings, the
operation count of U after CSE, and, as the same-run baseline, what
sympy.simplify() takes to prove the same sigma' identity that the
certificate proves by trigonometric-polynomial reduction.

    .venv/bin/python bench/bench_synthesis.py [--runs N]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import sympy

from ibismc_sym.model.loading import load_model
from ibismc_sym.synthesis.certificate import _trig_polynomial_is_zero, identities
from ibismc_sym.synthesis.stages import synthesize

MODEL = Path(__file__).resolve().parent.parent / "examples" / "cart_pendulum.yaml"


def one_run() -> tuple[float, dict[str, float], object]:
    start = time.perf_counter()
    s = synthesize(load_model(MODEL))
    return time.perf_counter() - start, s.timings_s, s


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    one_run()  # warm caches (imports, sympy's caches are per process)
    runs = [one_run() for _ in range(args.runs)]
    total = statistics.median(r[0] for r in runs)
    s = runs[-1][2]
    print(f"cart-pendulum synthesis, parse to certificate: median {total:.3f} s over {args.runs} runs "
          f"(min {min(r[0] for r in runs):.3f} s)")
    for stage in runs[0][1]:
        print(f"  {stage:14s} {statistics.median(r[1][stage] for r in runs):.3f} s")
    print(f"  U: {s.operation_count_U()} operations after CSE, {sympy.count_ops(s.design.U)} before")

    sigma = next(i for i in identities(s.regular_form, s.design) if i.name.startswith("sigma'"))
    residual = sigma.lhs - sigma.rhs
    start = time.perf_counter()
    assert _trig_polynomial_is_zero(residual)
    ours = time.perf_counter() - start
    start = time.perf_counter()
    baseline_zero = sympy.simplify(residual) == 0
    baseline = time.perf_counter() - start
    print(f"sigma' identity: trig-polynomial reduction {ours:.3f} s, sympy.simplify {baseline:.3f} s "
          f"(proved: {baseline_zero}); ratio {baseline / ours:.1f}x")


if __name__ == "__main__":
    main()
