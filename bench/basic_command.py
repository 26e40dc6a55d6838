"""The basic command against another checkout's, run in turn, and their outputs compared file by file.

For each model, `ibismc-synth MODEL --no-simulate -q -o DIR` of this checkout (A) and of the
baseline checkout (B) run one after the other, A B A B ..., so that a change of the machine's
load hits both; each run is a whole process timed from outside (wall) and by the operating
system's own accounting of the child (CPU: user + system, wait4's rusage).  The ratio A/B is
taken pair by pair and its median printed with the smallest and largest.  Both run on this
interpreter, the baseline's tree first on the path, so only the package's code differs.

Every file the two commands wrote is then compared byte by byte, but `timings.json` (the
stages' own clock): a speed-up must leave the outputs as they were.

    .venv/bin/python bench/basic_command.py --baseline /path/to/old/checkout [--runs 5] [MODEL ...]
"""

from __future__ import annotations

import argparse
import filecmp
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_MODELS = ("examples/cart_pendulum.yaml", "bench/plants/furuta_qube.yaml", "examples/tora.yaml",
                  "examples/ball_and_beam.yaml", "examples/inertia_wheel_pendulum.yaml")
IGNORED = {"timings.json"}  # the stages' own timings differ from run to run


def run_once(tree: Path, model: str, out: Path) -> tuple[float, float]:
    """(wall s, CPU s) of the basic command of the checkout `tree` on `model`, writing into `out`.

    Run from `out`'s parent, not from either tree: `python -m` puts its working folder first on the
    path, and the model's path as synthesis.json shows it must be the same for both."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    start = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "ibismc_sym.cli", str(ROOT / model), "--no-simulate", "-q",
                             "-o", str(out)], cwd=out.parent, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{tree}: {model}: exit {os.waitstatus_to_exitcode(status)}: "
                         f"{proc.stderr.read().decode()[-300:] if proc.stderr else ''}")
    return wall, usage.ru_utime + usage.ru_stime


def differing(a: Path, b: Path) -> list[str]:
    """The files (relative paths) that differ between two output trees, or that only one has."""
    found: list[str] = []

    def walk(cmp: filecmp.dircmp, prefix: str) -> None:
        found.extend(prefix + n for n in cmp.left_only + cmp.right_only if n not in IGNORED)
        _, mismatch, errors = filecmp.cmpfiles(cmp.left, cmp.right, cmp.common_files, shallow=False)
        found.extend(prefix + n for n in mismatch + errors if n not in IGNORED)
        for name, sub in cmp.subdirs.items():
            walk(sub, f"{prefix}{name}/")
    walk(filecmp.dircmp(a, b), "")
    return found


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, type=Path, help="the other checkout (its tree, not its venv)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("models", nargs="*", default=DEFAULT_MODELS)
    args = ap.parse_args()
    print("| plant | CPU s, baseline | CPU s, this checkout | CPU ratio (min-max) | wall s, baseline | "
          "wall s, this checkout | wall ratio | outputs |")
    print("|---|---:|---:|---:|---:|---:|---:|---|")
    with tempfile.TemporaryDirectory() as work:
        for model in args.models:
            out_a, out_b = Path(work) / "a", Path(work) / "b"
            runs = [(run_once(ROOT, model, out_a), run_once(args.baseline, model, out_b)) for _ in range(args.runs)]
            cpu = [a[1] / b[1] for a, b in runs]
            wall = [a[0] / b[0] for a, b in runs]
            diff = differing(out_a, out_b)
            print(f"| {Path(model).stem} | {statistics.median(b[1] for _, b in runs):.2f} | "
                  f"{statistics.median(a[1] for a, _ in runs):.2f} | {statistics.median(cpu):.2f} "
                  f"({min(cpu):.2f}-{max(cpu):.2f}) | {statistics.median(b[0] for _, b in runs):.1f} | "
                  f"{statistics.median(a[0] for a, _ in runs):.1f} | {statistics.median(wall):.2f} | "
                  f"{'identical' if not diff else 'differ: ' + ', '.join(diff)} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
