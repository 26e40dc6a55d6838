"""The figures behind the symbolic budget's default (ibismc_sym.core.budget, docs/cli.md).

For every bundled example, the symbolic time of one run: reading the model and the four stages,
under one budget, as `ibismc-synth` runs them.  With --hostile, also the wall time of the command
on hostile mutations of the cart-pendulum, from the interpreter's start, with the default budget:
each must end within a minute.

    .venv/bin/python bench/symbolic_budget.py [--hostile]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ibismc_sym.core.budget import BUDGET_VARIABLE, OLD_BUDGET_VARIABLE, symbolic_budget_s
from ibismc_sym.synthesis.stages import synthesize_file

ROOT = Path(__file__).resolve().parent.parent
BASE = (ROOT / "examples" / "cart_pendulum.yaml").read_text()
M21 = "(M + m)*g*sin(theta)/(l*Xi)"
HOSTILE = {  # name -> (key, new value), a mutation of examples/cart_pendulum.yaml
    "sqrt(theta) in M21": ("M21:", f"{M21}*sqrt(theta)"),
    "log(theta) in M11": ("M11:", "-m*g*cos(theta)*sin(theta)/Xi + 0.01*log(theta)"),
    "acos(2*theta) in M21": ("M21:", f"{M21}*acos(2*theta)"),
    "theta**(3/2) in M21": ("M21:", f"{M21}*(1 + theta**(3/2))"),
    "dx**0.5 in M11": ("M11:", "-m*g*cos(theta)*sin(theta)/Xi - 0.1*dx**0.5"),
    "sin chain 55 deep in M11": ("M11:", "-m*g*cos(theta)*" + "sin(" * 55 + "theta" + ")" * 55 + "/Xi"),
    "sin chain 8 deep in M21 (within the bound)": ("M21:", f"{M21}*" + "sin(" * 8 + "theta" + ")" * 8),
    "sin(sin(theta)) in M11 (slow in sympy)": ("M11:", "-m*g*cos(theta)*sin(sin(theta))/Xi"),
}


def line(key: str, value: str) -> str:
    return re.sub(rf"^(\s*){re.escape(key)}.*$", lambda m: f"{m.group(1)}{key} {value}", BASE, count=1, flags=re.M)


def examples() -> None:
    print(f"symbolic time of each example (budget {symbolic_budget_s():g} s): reading the model and the stages")
    for path in sorted((ROOT / "examples").glob("*.yaml")):
        started: dict[str, float] = {}
        start = time.perf_counter()
        s = synthesize_file(str(path), progress=lambda stage: started.setdefault(stage, time.perf_counter()))
        total = time.perf_counter() - start
        reading = started["regular form"] - started["reading model"]
        stages = "  ".join(f"{k} {v:5.2f}" for k, v in s.timings_s.items())
        print(f"  {path.stem:34s} {total:6.2f} s  (reading {reading:4.2f}  {stages})", flush=True)


def hostile() -> None:
    env = {k: v for k, v in os.environ.items() if k not in (BUDGET_VARIABLE, OLD_BUDGET_VARIABLE)}
    print("wall time of `ibismc-synth FILE --no-simulate -q` with the default budget, from the interpreter's start")
    with tempfile.TemporaryDirectory() as folder:
        for name, (key, value) in HOSTILE.items():
            path = Path(folder) / "model.yaml"
            path.write_text(line(key, value))
            start = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "ibismc_sym.cli", str(path), "-o", str(Path(folder) / "out"),
                                   "--no-simulate", "-q"], capture_output=True, text=True, env=env)
            took = time.perf_counter() - start
            first = (done.stderr.strip().splitlines() or [""])[0].replace(str(path), "model.yaml")
            print(f"  {name:44s} exit {done.returncode}  {took:5.1f} s  {first[:150]}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hostile", action="store_true", help="also time the command on hostile files")
    args = ap.parse_args()
    examples()
    if args.hostile:
        hostile()


if __name__ == "__main__":
    main()
