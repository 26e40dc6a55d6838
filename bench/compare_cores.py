"""The new symbolic core's C against another checkout's (the old core), plant by plant.

For every plant of the suite (bench/plant_suite.py) both checkouts write the controller's code (each
in a fresh interpreter, under the default symbolic budget); where both finish, both C controllers are
compiled and their raw law (x, e, sigma, b, U, u, the integrator rates) is evaluated at the same random
points of the domain (integrators and reference in +-0.3).  The old core gets a larger budget
(--baseline-budget) so that it finishes on more plants.  Reported: the largest relative difference
|new - old| / (1 + |old|) over the outputs and points, which must stay within 1e-12, and the law's
operation count after CSE of each (the new one must not be larger).

    .venv/bin/python bench/compare_cores.py --baseline DIR [--only NAME,...] [--points N]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
from plant_suite import REFERENCE, imported, plants  # noqa: E402

from ibismc_sym.codegen.cloader import load_c_controller  # noqa: E402

TOLERANCE = 1e-12
OPS = re.compile(r"integrator rates: (\d+) operations after CSE")


def writer(model: str, outdir: str) -> None:
    """In a child interpreter: synthesize and write the code; print the model's name and domain box."""
    from ibismc_sym.codegen import write_code
    from ibismc_sym.core.errors import IbismcError
    from ibismc_sym.synthesis.stages import synthesize_file
    try:
        s = synthesize_file(model)
    except IbismcError as err:
        print(json.dumps({"error": str(err).splitlines()[0][:200]}))
        return
    folder = Path(outdir) / s.model.name
    folder.mkdir(parents=True, exist_ok=True)
    write_code(s, folder)
    box = {n: list(s.domain.box[n]) for n in s.model.state_names}
    print(json.dumps({"name": s.model.name, "folder": str(folder), "box": box, "names": s.model.state_names}))


def _write(tree: Path, model: Path, out: Path, budget: float | None = None) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    if budget:
        env["IBISMC_SYMBOLIC_BUDGET_S"] = str(budget)
    done = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--writer", str(model), str(out)],
                          capture_output=True, text=True, env=env, cwd=tree)
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    return json.loads(lines[-1]) if lines else {"error": (done.stderr.strip().splitlines() or ["?"])[-1][:200]}


def _ops(folder: str, name: str) -> int | None:
    found = OPS.search((Path(folder) / f"{name}.c").read_text())
    return int(found.group(1)) if found else None


def compare(new: dict, old: dict, points: int, seed: int = 0) -> tuple[float, int]:
    """The largest relative difference of the two raw laws, and the points where both are finite."""
    name = new["name"]
    c_new = load_c_controller(new["folder"], name)
    c_old = load_c_controller(old["folder"], name)
    rng = np.random.default_rng(seed)
    worst, used = 0.0, 0
    for _ in range(points):
        q = [rng.uniform(*new["box"][n]) for n in new["names"]]
        chi = list(rng.uniform(-0.3, 0.3, 3))
        z = float(rng.uniform(-0.3, 0.3))
        ref = [float(rng.uniform(-0.3, 0.3))] + [0.0] * 4
        a = np.array(c_new.law_raw(q, chi, z, ref), dtype=float)
        b = np.array(c_old.law_raw(q, chi, z, ref), dtype=float)
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            if not np.array_equal(np.isfinite(a), np.isfinite(b)):
                return float("inf"), used
            continue
        used += 1
        worst = max(worst, float(np.max(np.abs(a - b) / (1.0 + np.abs(b)))))
    return worst, used


def _baseline_model(path: Path, model: Path, baseline: Path, work: Path) -> Path:
    """The model file the old core reads: its own checkout's copy of an example, where it has one
    (the model-file form moved on: the old core cannot read the new one), its own import of an MJCF;
    else the same file."""
    try:
        rel = path.resolve().relative_to(ROOT)
    except ValueError:
        return model
    own = baseline / rel
    if not own.exists():
        return model
    if own.suffix != ".xml":
        return own
    target = work / "old_imports" / f"{own.stem}.yaml"
    target.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "ibismc_sym.cli", "import", str(own), "-o", str(target), "-q"],
                   check=True, cwd=baseline, env={**os.environ, "PYTHONPATH": str(baseline)})
    return target


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, help="the old core's checkout")
    ap.add_argument("--only", help="comma-separated plant names")
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--baseline-budget", type=float, default=240.0,
                    help="the old core's symbolic budget (s): where it finishes within this, it is compared")
    ap.add_argument("--writer", nargs=2, metavar=("MODEL", "OUTDIR"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.writer:
        writer(*args.writer)
        return
    if args.baseline is None:
        ap.error("--baseline is required")
    chosen = plants()
    if args.only:
        chosen = {k: v for k, v in chosen.items() if k in args.only.split(",") or k == REFERENCE}
    failures = 0
    print(f"{'plant':36s} {'max rel. difference':>20s} {'points':>6s} {'ops new':>8s} {'ops old':>8s}")
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        for name, path in chosen.items():
            model = (imported(path, work) if path.suffix == ".xml" else path).resolve()
            new = _write(ROOT, model, work / "new" / name)
            old_model = _baseline_model(path, model, args.baseline.resolve(), work)
            old = _write(args.baseline.resolve(), old_model, work / "old" / name, args.baseline_budget)
            if "error" in new or "error" in old:
                print(f"{name:36s} new: {new.get('error', 'ok')[:60]} | old: {old.get('error', 'ok')[:60]}")
                continue
            worst, used = compare(new, old, args.points)
            ops_new, ops_old = _ops(new["folder"], new["name"]), _ops(old["folder"], old["name"])
            bad = worst > TOLERANCE or (ops_new or 0) > (ops_old or 0)
            failures += bad
            print(f"{name:36s} {worst:20.3g} {used:6d} {ops_new!s:>8s} {ops_old!s:>8s}{'  FAIL' if bad else ''}",
                  flush=True)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
