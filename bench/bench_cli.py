"""The basic command's speed: `ibismc-synth MODEL --no-simulate`, against the synthesis alone.

Both are whole processes, run in turn (A B A B ...) so that a change in the machine's speed
hits both: A is the command a user runs on every edit of a model file; B is a process that
imports what the synthesis needs, reads the model and runs the synthesis stages (regular
form, assumptions, design, certificate), nothing else.  The ratio A/B is what the rest of
the command costs: code generation, the reports, the linearization, the writes.

    .venv/bin/python bench/bench_cli.py [--runs N] [--model FILE]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SYNTHESIS_ONLY = ("import sys\nfrom ibismc_sym.model import load_model\nfrom ibismc_sym.synthesis import synthesize\n"
                  "synthesize(load_model(sys.argv[1]))\n")


def _wall(cmd: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--model", default="examples/cart_pendulum.yaml")
    args = ap.parse_args()
    synth = str(Path(sys.executable).parent / "ibismc-synth")
    with tempfile.TemporaryDirectory() as out:
        command = [synth, args.model, "--no-simulate", "-o", out, "-q"]
        alone = [sys.executable, "-c", SYNTHESIS_ONLY, args.model]
        _wall(command), _wall(alone)  # warm the file cache and the compiled-code cache
        pairs = [(_wall(command), _wall(alone)) for _ in range(args.runs)]
    a = [p[0] for p in pairs]
    b = [p[1] for p in pairs]
    ratios = [x / y for x, y in pairs]
    print(f"ibismc-synth {args.model} --no-simulate: median {statistics.median(a):.2f} s wall "
          f"(min {min(a):.2f}, max {max(a):.2f}) over {args.runs} runs")
    print(f"the synthesis alone, in a process of its own: median {statistics.median(b):.2f} s "
          f"(min {min(b):.2f}, max {max(b):.2f})")
    print(f"command / synthesis alone: median {statistics.median(ratios):.3f} "
          f"(min {min(ratios):.3f}, max {max(ratios):.3f}); the aim is at most 1.5")
    return 0


if __name__ == "__main__":
    sys.exit(main())
