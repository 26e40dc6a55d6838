"""The plant suite: every bundled example and the plants of bench/plants/, timed stage by stage.

Each plant runs in a fresh interpreter (so its peak memory is its own): import, load, regular form,
assumptions, design, certificate, code (`write_code`), writing (`write_synthesis`), under the default
symbolic budget, as `ibismc-synth` runs them; then the basic command `ibismc-synth FILE --no-simulate`
is timed from the interpreter's start.  An MJCF plant (bench/plants/*.xml) is first imported with
`ibismc-synth import`.  Figures are reported as ratios to the cart-pendulum's in the same run, and,
with --baseline, beside the same plant on another checkout (e.g. an older commit in a temporary
worktree), run interleaved with this one so that both meet the same load on a shared machine.

    .venv/bin/python bench/plant_suite.py [--baseline DIR] [--only NAME,...] [--json FILE] [--markdown]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STAGES = ("import", "load", "regular form", "assumptions", "design", "certificate", "code", "writing")
REFERENCE = "cart_pendulum"


def plants() -> dict[str, Path]:
    """name -> model file (YAML) or MJCF (XML), the bundled examples first."""
    found = {p.stem: p for p in sorted((ROOT / "examples").glob("*.yaml"))}
    found.update({p.stem: p for p in sorted((ROOT / "bench" / "plants").glob("*.yaml"))})
    found.update({p.stem: p for p in sorted((ROOT / "bench" / "plants").glob("*.xml"))})
    return found


def driver(model: str, outdir: str) -> None:
    """Run in a child interpreter: time each stage of one plant (wall and CPU), print one JSON line.

    The stages are called one by one, as `ibismc_sym.synthesis.stages` chains them, with functions
    every checkout since the suite began has, so that an older one is timed the same way."""
    wall0, cpu0 = time.perf_counter(), time.process_time()
    result: dict = {"stages": {}, "cpu": {}, "exit": 0}

    class Stage:
        def __init__(self, name: str):
            self.name = name

        def __enter__(self) -> None:
            self.wall, self.cpu = time.perf_counter(), time.process_time()

        def __exit__(self, *exc: object) -> None:
            result["stages"][self.name] = time.perf_counter() - self.wall
            result["cpu"][self.name] = time.process_time() - self.cpu

    try:
        from ibismc_sym.codegen import write_code
        from ibismc_sym.core.budget import symbolic_budget, time_budget
        from ibismc_sym.core.errors import IbismcError
        from ibismc_sym.model.loading import load_model
        from ibismc_sym.reports.synthesis_report import write_synthesis
        from ibismc_sym.synthesis import assumptions as a
        from ibismc_sym.synthesis.certificate import certify
        from ibismc_sym.synthesis.design import derive_design
        from ibismc_sym.synthesis.regular_form import derive_regular_form
        from ibismc_sym.synthesis.stages import Synthesis
        result["stages"]["import"] = time.perf_counter() - wall0
        result["cpu"]["import"] = time.process_time() - cpu0
        try:
            with symbolic_budget():
                with Stage("load"), time_budget("reading model"):
                    m = load_model(model)
                with Stage("regular form"), time_budget("regular form"):
                    rf = derive_regular_form(m)
                with Stage("assumptions"), time_budget("assumptions"):
                    eq = a.check_equilibrium(m, rf)
                    if eq.status == "fail":
                        raise a_error(eq)
                    fact = a.factorize(rf)
                    domain = a.working_domain(m, rf, fact)
                    results = [eq, a.check_velocity_free(rf), a.check_factorization(m, rf, fact, domain),
                               a.check_input_channel(m, rf, domain)]
                    for r in results:
                        if r.status == "fail":
                            raise a_error(r)
                with Stage("design"), time_budget("design"):
                    d = derive_design(m, rf, fact, domain=domain)
                    results[3] = a.check_design_gain(m, rf, d.b, domain, results[3])
                with Stage("certificate"), time_budget("certificate"):
                    cert = certify(m, rf, d, domain)
            s = Synthesis(m, rf, fact, domain, results, d, cert, dict(result["stages"]))
            folder = Path(outdir) / m.name
            folder.mkdir(parents=True, exist_ok=True)
            with Stage("code"):
                write_code(s, folder)
            with Stage("writing"):
                write_synthesis(s, outdir)
            result["U_ops"] = s.operation_count_U()
            result["certificate"] = [c.method[:40] for c in cert]
        except IbismcError as err:
            result["exit"] = int(err.exit_status)
            result["error"] = str(err).splitlines()[0][:300]
    except Exception as err:  # noqa: BLE001 -- reported as the tool would: an internal error
        result["exit"] = 1
        result["error"] = f"internal error: {type(err).__name__}: {err}"[:300]
    result["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps(result))


def a_error(r: object) -> Exception:
    """An assumption's failure, as the tool raises it (exit 3)."""
    from ibismc_sym.core.errors import AssumptionError
    return AssumptionError(f"assumption {r.id} fails: {r.detail}")  # type: ignore[attr-defined]


def _child(tree: Path, argv: list[str], timeout: float) -> tuple[tuple[float, float], float, int | None, str, str]:
    """((wall s, CPU s), peak MB, exit status or None on timeout, stdout, stderr) of `python argv` with
    `tree` first on the path; CPU time and peak are the child's own (wait4's rusage)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, *argv], stdout=out, stderr=err, text=True, env=env, cwd=tree)
        timer = threading.Timer(timeout, proc.kill)
        timer.start()
        _, status, usage = os.wait4(proc.pid, 0)
        timer.cancel()
        proc.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - start
        out.seek(0)
        err.seek(0)
        code = None if proc.returncode == -9 else proc.returncode
        return (wall, usage.ru_utime + usage.ru_stime), usage.ru_maxrss / 1024.0, code, out.read(), err.read()


def measure(tree: Path, model: Path, work: Path, timeout: float) -> dict:
    """Stage timings and peak memory of one plant on one checkout, then the basic command's wall time."""
    out = work / "stages"
    _, _, code, stdout, stderr = _child(tree, [str(Path(__file__).resolve()), "--driver", str(model), str(out)],
                                        timeout)
    lines = [line for line in stdout.splitlines() if line.startswith("{")]
    row: dict = json.loads(lines[-1]) if lines else {"exit": "timeout" if code is None else code, "stages": {},
                                                     "error": stderr.strip()[-300:]}
    wall, peak, code, _, stderr = _child(tree, ["-m", "ibismc_sym.cli", str(model), "-o", str(work / "cli"),
                                                "--no-simulate", "-q"], timeout)
    row["command_s"], row["command_cpu_s"] = wall
    row["command_peak_mb"] = peak
    row["command_exit"] = "timeout" if code is None else code
    if code and not row.get("error"):
        row["error"] = stderr.strip()[:300]
    return row


def imported(xml: Path, work: Path) -> Path:
    """The MJCF imported by this checkout's `ibismc-synth import` into a model file in `work`."""
    target = work / f"{xml.stem}.yaml"
    subprocess.run([sys.executable, "-m", "ibismc_sym.cli", "import", str(xml), "-o", str(target), "-q"],
                   check=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    return target


def ratio(value: float | None, reference: float | None) -> str:
    if value is None or not reference:
        return "-"
    return f"{value / reference:.2f}"


def table(results: dict[str, dict[str, dict]], trees: list[str], key: str = "cpu") -> str:
    """Markdown: per plant and checkout, the seconds of each stage (CPU time by default: on a shared
    machine it varies far less than wall time), the command's wall time and peak memory, with the
    ratio to the cart-pendulum's in the same run in brackets."""
    lines = ["| plant | code | " + " | ".join(STAGES) + " | command s | peak MB | exit |",
             "|---|---|" + "---|" * (len(STAGES) + 3)]
    for name, per_tree in results.items():
        for tree in trees:
            row = per_tree.get(tree)
            if row is None:
                continue
            ref = results.get(REFERENCE, {}).get(tree, {})
            cells = []
            for stage in STAGES:
                v = row.get(key, {}).get(stage)
                r = ref.get(key, {}).get(stage)
                cells.append("-" if v is None else f"{v:.2f} ({ratio(v, r)})")
            status = row.get("exit")
            if row.get("error"):
                status = f"{status}: {row['error'][:90]}"
            command = "command_cpu_s" if key == "cpu" else "command_s"
            cells += [f"{row[command]:.2f} ({ratio(row[command], ref.get(command))})",
                      f"{row.get('command_peak_mb', float('nan')):.0f}", str(status).replace("|", "/")]
            lines.append(f"| {name} | {tree} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, help="another checkout, run interleaved with this one")
    ap.add_argument("--only", help="comma-separated plant names")
    ap.add_argument("--baseline-only", help="comma-separated plant names the baseline is measured on (default all)")
    ap.add_argument("--json", type=Path, help="write the figures here")
    ap.add_argument("--timeout", type=float, default=900.0, help="per child (s)")
    ap.add_argument("--driver", nargs=2, metavar=("MODEL", "OUTDIR"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.driver:
        driver(*args.driver)
        return
    trees = {"new": ROOT}
    if args.baseline:
        trees["baseline"] = args.baseline.resolve()
    chosen = plants()
    if args.only:
        names = args.only.split(",")
        chosen = {k: v for k, v in chosen.items() if k in names or k == REFERENCE}
    results: dict[str, dict[str, dict]] = {}
    start = time.perf_counter()
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        for name, path in chosen.items():
            model = imported(path, work) if path.suffix == ".xml" else path
            results[name] = {}
            for label, tree in trees.items():
                if label == "baseline" and args.baseline_only and name not in args.baseline_only.split(","):
                    continue
                results[name][label] = measure(tree, model.resolve(), work / label / name, args.timeout)
                row = results[name][label]
                stages = " ".join(f"{k} {v:.2f}" for k, v in row.get("cpu", {}).items())
                peak = row.get("command_peak_mb", float("nan"))
                print(f"{name:36s} {label:8s} exit {row.get('exit')} command {row['command_s']:6.2f} s "
                      f"(CPU {row['command_cpu_s']:5.2f} s) "
                      f"peak {peak:5.0f} MB  CPU: {stages}  {row.get('error', '')[:120]}", flush=True)
    total = time.perf_counter() - start
    load_after = os.getloadavg()
    print("\nCPU seconds per stage (ratio to the cart-pendulum's):\n")
    print(table(results, list(trees)))
    print("\nwall seconds per stage (ratio to the cart-pendulum's):\n")
    print(table(results, list(trees), key="stages"))
    print(f"\nwhole suite {total:.1f} s on {os.cpu_count()} cores; load average (1, 5, 15 min) "
          f"{load_before[0]:.2f} {load_before[1]:.2f} {load_before[2]:.2f} before, "
          f"{load_after[0]:.2f} {load_after[1]:.2f} {load_after[2]:.2f} after")
    if args.json:
        args.json.write_text(json.dumps({"results": results, "total_s": total, "load": [load_before, load_after]},
                                        indent=1))


if __name__ == "__main__":
    main()
