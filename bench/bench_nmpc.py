"""The IBISMC beside a nonlinear MPC (converged IPOPT and real-time iteration) and the LQR: docs/results.md's table.

    .venv/bin/python bench/bench_nmpc.py [EXAMPLE ...] [--jobs 2] [--roa-stride 10 7] [--draws 10]

Per example, every controller through the one batch engine and settling rule, on the
robustness report's scenarios (ibismc_sym.analysis.robustness): the region of attraction on the
report's grid (the IBISMC and the LQR on the whole grid and on the subgrid the NMPC runs: every
`--roa-stride` point of it), the share of the first `--draws` of the report's +-20 % parameter
draws that settle (the NMPC keeps its nominal model), the settling time from the model's start
(the scenarios' bands), RMS u under the report's noisy sensor; and the compute per step,
measured in this run: the NMPC's solve wall time (median, 99th percentile, worst over every
solve of every run above) against the IBISMC's generated C step (-O2, timed in C along its own
closed-loop trajectory), and the IBISMC's Cortex-M4F instructions per step (the `firmware`
command's measurement on qemu) against the arithmetic of the NMPC's solve (CasADi's count of
the operations of the NLP functions it evaluated, a lower bound: IPOPT's and MUMPS's linear
algebra is not counted).  The NMPC runs at its own rate (default 50 Hz, horizon 40 = 0.8 s), the
IBISMC and the LQR at the model's.  Two examples with the same plant (the robust and the quiet
cart) share the NMPC's runs: the NMPC does not depend on the IBISMC's gains.

Prints a markdown table per example and writes --json (default bench/nmpc_results.json).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ibismc_sym.analysis.robustness import noise_sensor, parameter_draws, roa_starts  # noqa: E402
from ibismc_sym.codegen import write_code  # noqa: E402
from ibismc_sym.controllers.ibismc import make_controller  # noqa: E402
from ibismc_sym.controllers.nmpc import NmpcController  # noqa: E402
from ibismc_sym.controllers.nmpc_problem import NmpcOptions, NmpcProblem  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.model.scenarios import Scenarios  # noqa: E402
from ibismc_sym.simulation import closed_loop  # noqa: E402
from ibismc_sym.simulation.batch import BatchEngine, Runs  # noqa: E402
from ibismc_sym.simulation.nmpc_engine import NmpcEngine, SolveStats  # noqa: E402
from ibismc_sym.simulation.scenario_runs import settle_bands  # noqa: E402
from ibismc_sym.synthesis import conditions  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402

EXAMPLES = ("cart_pendulum_robust", "cart_pendulum_quiet", "inertia_wheel_pendulum")
_WORKER: dict = {}

TIMING_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "NAME.h"
static double now(void) {
    struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e9 + t.tv_nsec;
}
static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y);
}
int main(int argc, char **argv) {
    FILE *f = fopen(argv[1], "r"); int n, rep = atoi(argv[2]); double dt = atof(argv[3]);
    if (!f || fscanf(f, "%d", &n) != 1) return 1;
    double *q = malloc(sizeof(double) * 4 * n), *ns = malloc(sizeof(double) * n), ref[5] = {0};
    for (int i = 0; i < 4 * n; i++) if (fscanf(f, "%lf", &q[i]) != 1) return 1;
    NAME_params p; NAME_state s; NAME_output out; NAME_default_params(&p);
    double best_total = 1e300, sink = 0;
    for (int r = 0; r < rep; r++) {
        NAME_init(&s, &p, q, ref);
        double t0 = now();
        for (int i = 0; i < n; i++) {
            double a = now(); NAME_step(&s, &p, q + 4 * i, ref, dt, &out); ns[i] = now() - a; sink += out.u;
        }
        double total = now() - t0;
        if (total < best_total) best_total = total;
    }
    qsort(ns, n, sizeof(double), cmp);
    printf("{\"n\": %d, \"median_ns\": %.1f, \"max_ns\": %.1f, \"mean_ns_best_pass\": %.1f, \"sink\": %g}\n",
           n, ns[n / 2], ns[n - 1], best_total / n, sink);
    return 0;
}
"""


def ibismc_c_step(synthesis, tmp: Path) -> dict:
    """The IBISMC's generated C step at -O2, timed in C along its own closed-loop trajectory (ns)."""
    name = synthesis.model.name
    gen = tmp / name
    gen.mkdir(parents=True, exist_ok=True)
    write_code(synthesis, gen)
    res = closed_loop.simulate(synthesis, make_controller(synthesis, "python", gen))
    q = res.q[np.all(np.isfinite(res.q), axis=1)]
    traj = tmp / "traj.txt"
    traj.write_text(f"{len(q)}\n" + "\n".join(" ".join(repr(float(v)) for v in row) for row in q) + "\n")
    main = tmp / "timing_main.c"
    main.write_text(TIMING_MAIN.replace("NAME", name))
    exe = tmp / "timing"
    subprocess.run([os.environ.get("CC", "cc"), "-O2", "-std=c99", "-D_POSIX_C_SOURCE=199309L", f"-I{gen}",
                    str(main), str(gen / f"{name}.c"), "-lm", "-o", str(exe)], check=True)
    out = subprocess.run([str(exe), str(traj), "5", repr(float(synthesis.model.simulation.controller_period))],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def firmware_instructions(synthesis, tmp: Path) -> dict | None:
    """The `firmware` command's instructions per step on the emulated Cortex-M4F, None without the tools."""
    from ibismc_sym.targets.firmware import run_firmware
    from ibismc_sym.targets.firmware.toolchain import ToolMissingError
    folder = tmp / "fw" / synthesis.model.name
    folder.mkdir(parents=True, exist_ok=True)
    write_code(synthesis, folder)
    try:
        fig = run_firmware(synthesis, folder).figures
    except ToolMissingError as err:
        print(f"  firmware: {err}", file=sys.stderr)
        return None
    return {k: fig[k] for k in ("instr_mean", "instr_median", "instr_max", "steps_timed")}


def _worker_init(path: str, options: NmpcOptions) -> None:
    s = synthesize(load_model(path))
    _WORKER["engine"] = NmpcEngine(s, options)


def _worker_run(job: tuple[Runs, np.ndarray]):
    runs, bands = job
    res = _WORKER["engine"].run(runs, settle_band=bands)
    return res


def nmpc_runs(path: str, options: NmpcOptions, runs: Runs, bands: np.ndarray, jobs: int):
    """The NMPC's runs, split over `jobs` processes (each builds its own solver); the results in row order."""
    parts = np.array_split(np.arange(len(runs)), max(1, min(jobs, len(runs))))
    with ProcessPoolExecutor(len(parts), initializer=_worker_init, initargs=(path, options)) as pool:
        got = list(pool.map(_worker_run, [(runs.take(p), bands) for p in parts]))
    from ibismc_sym.simulation.batch_runs import EngineResult
    res = EngineResult.concat(got)
    return res, SolveStats.concat([g.solves for g in got])


def settle_text(res, i: int, names) -> str:
    """p1 / p2 settling times of run i, or what the run did instead."""
    if not res.ok[i]:
        return res.describe(i)
    if not res.settled[i]:
        return "not settled"
    return f"{res.settling_time[i, 0]:.2f} s / {res.settling_time[i, 2]:.2f} s"


def nmpc_timing(synthesis, options: NmpcOptions) -> dict:
    """The NMPC's solves along the run from the model's start, in this process alone (no worker
    beside it): wall time per solve and operations per solve (`NmpcProblem._ops`)."""
    ctrl = NmpcController(NmpcProblem(synthesis, options))
    closed_loop.simulate(synthesis, ctrl, period=options.period)
    t, c = np.asarray(ctrl.run.times), np.asarray(ctrl.run.cpu_times)
    return {"solves": int(t.size), "median_s": float(np.median(t)), "p99_s": float(np.percentile(t, 99)),
            "max_s": float(t.max()), "cpu_median_s": float(np.median(c)), "cpu_max_s": float(np.max(c)),
            "failed": ctrl.run.failed, "ops_per_solve": ctrl.run.ops / max(1, t.size)}


def timing_only(name: str, args) -> dict:
    """The compute per step alone: the IBISMC's C step and the NMPC's solves along the run from the start."""
    s = synthesize(load_model(str(ROOT / "examples" / f"{name}.yaml")))
    out: dict = {"example": name, "load_average": os.getloadavg()}
    with tempfile.TemporaryDirectory() as tmp:
        out["ibismc_c_step"] = ibismc_c_step(s, Path(tmp))
    for variant in ("nmpc", "nmpc-rti"):
        out[variant] = nmpc_timing(s, NmpcOptions(horizon=args.horizon, period=args.period, variant=variant))
    out["load_average_after"] = os.getloadavg()
    return out


def one_example(name: str, args, cache: dict) -> dict:
    path = str(ROOT / "examples" / f"{name}.yaml")
    s = synthesize(load_model(path))
    m = s.model
    scen = getattr(m, "scenarios", None) or Scenarios()
    bands = settle_bands(s, scen)
    ib = BatchEngine(s)
    lq = BatchEngine(s, controller="lqr")
    q0 = np.array(conditions.initial_state(s), dtype=float)
    g1, g2, starts = roa_starts(s)
    sub = np.zeros((len(g1), len(g2)), bool)
    sub[::args.roa_stride[0], ::args.roa_stride[1]] = True
    sub = sub.ravel()
    draws, _ = parameter_draws(ib, args.draws)
    std = ib.sensing.noise_for(noise_sensor(s))
    sets = {"roa": dict(q0=starts[sub]), "draws": dict(q0=q0, plant_params=draws), "start": dict(q0=q0),
            "noise": dict(q0=q0, noise_std=std, seed=1, sensed=True)}
    out: dict = {"example": name, "bands": bands.tolist(), "roa_grid": [len(g1), len(g2)],
                 "roa_subgrid": int(sub.sum()), "draws": args.draws}
    with tempfile.TemporaryDirectory() as tmp:
        out["ibismc_c_step"] = ibismc_c_step(s, Path(tmp))
        out["ibismc_m4f"] = None if args.skip_firmware else firmware_instructions(s, Path(tmp))
    print(f"  {name}: C step {out['ibismc_c_step']}, M4F {out['ibismc_m4f']}", file=sys.stderr, flush=True)
    # the IBISMC and the LQR: the whole grid and the NMPC's sets
    for label, eng in (("ibismc", ib), ("lqr", lq)):
        full = eng.run(eng.own(ib.runs(q0=starts)) if label == "lqr" else ib.runs(q0=starts), settle_band=bands)
        row = {"roa_full": float(np.mean(full.settled)), "roa_sub": float(np.mean(full.settled[sub]))}
        for key in ("draws", "start", "noise"):
            r = ib.runs(**sets[key])
            res = eng.run(eng.own(r) if label == "lqr" else r, settle_band=bands)
            if key == "draws":
                row["draws_settled"] = float(np.mean(res.settled))
            elif key == "start":
                row["start"] = settle_text(res, 0, m.state_names)
            else:
                row["noise_u_rms"] = float(res.u_rms[0])
                row["noise_settled"] = bool(res.settled[0])
        out[label] = row
    out["nmpc_inputs"] = nmpc_inputs(s, bands, starts[sub], draws, std)
    reused = _reusable(args, out["nmpc_inputs"])
    if reused is not None:  # the same plant, starts, draws and sensor: the same NMPC runs
        out.update({v: reused[v] for v in ("nmpc", "nmpc-rti")}, nmpc_reused_from=reused["example"])
        return out
    # the NMPC: converged and real-time iteration, at its own rate
    for variant in ("nmpc", "nmpc-rti"):
        opts = NmpcOptions(horizon=args.horizon, period=args.period, variant=variant)
        ne = NmpcEngine(s, opts)  # the runs' layout; the solves run in the workers
        key = (out["nmpc_inputs"], variant, args.horizon, args.period)  # not the IBISMC's gains, not the name
        if key not in cache:
            t0 = time.perf_counter()
            allruns = Runs.concat([ne.own(ne.runs(**sets[k])) for k in ("roa", "draws", "start", "noise")])
            res, st = nmpc_runs(path, opts, allruns, bands, args.jobs)
            n_roa, n_dr = int(sub.sum()), args.draws
            cut = {"roa": slice(0, n_roa), "draws": slice(n_roa, n_roa + n_dr),
                   "start": n_roa + n_dr, "noise": n_roa + n_dr + 1}
            row = {"options": opts.describe(), "roa_sub": float(np.mean(res.settled[cut["roa"]])),
                   "draws_settled": float(np.mean(res.settled[cut["draws"]])),
                   "start": settle_text(res, cut["start"], m.state_names),
                   "noise_u_rms": float(res.u_rms[cut["noise"]]), "noise_settled": bool(res.settled[cut["noise"]]),
                   "solves": st.summary(), "wall_s": time.perf_counter() - t0,
                   "timing": nmpc_timing(s, opts)}
            cache[key] = row
        out[variant] = cache[key]
    return out


def nmpc_inputs(s, bands, starts, draws, std) -> str:
    """A digest of everything the NMPC's runs depend on (not the IBISMC's gains, not the model's name)."""
    import hashlib
    eng = BatchEngine(s, "numpy", controller="lqr")
    m = s.model
    text = repr(([str(e) for e in eng.spec.plant.exprs], sorted(m.parameters.items()), eng.spec.limits,
                 eng.spec.q0, eng.spec.period, eng.spec.duration, m.input_limit, np.round(bands, 15).tolist(),
                 np.round(starts, 15).tolist(), np.round(draws, 15).tolist(), np.round(std, 15).tolist(),
                 repr(eng.spec.sensing.sensors), [str(r) for r in eng.spec.reference]))
    return hashlib.sha256(text.encode()).hexdigest()


def _reusable(args, digest: str) -> dict | None:
    """An earlier example's NMPC rows (--reuse-nmpc JSON) whose inputs have this digest."""
    if not args.reuse_nmpc:
        return None
    for row in json.loads(Path(args.reuse_nmpc).read_text()):
        if row.get("nmpc_inputs") == digest:
            return row
    return None


def pct(v: float) -> str:
    return f"{100 * v:.1f} %"


def table(r: dict) -> str:
    """The markdown rows of one example."""
    c = r["ibismc_c_step"]
    fw = r["ibismc_m4f"]
    n, rti = r["nmpc"], r["nmpc-rti"]
    ib, lq = r["ibismc"], r["lqr"]

    def noise(row):
        return f"{row['noise_u_rms']:.3g}" + ("" if row["noise_settled"] else " (not settled)")

    def solve(row):
        s, b = row["timing"], row["solves"]
        return (f"median {1e3 * s['median_s']:.2f} ms, p99 {1e3 * s['p99_s']:.2f} ms, worst {1e3 * s['max_s']:.1f} ms"
                f" (all runs: {b['failed']} of {b['solves']} solves failed)")
    lines = [f"#### {r['example']}", "",
             "| | IBISMC | NMPC (IPOPT) | NMPC (RTI) | LQR |", "|---|---|---|---|---|",
             f"| region of attraction, the NMPC's {r['roa_subgrid']} starts of the {r['roa_grid'][0]}x"
             f"{r['roa_grid'][1]} grid | {pct(ib['roa_sub'])} | {pct(n['roa_sub'])} | {pct(rti['roa_sub'])} | "
             f"{pct(lq['roa_sub'])} |",
             f"| region of attraction, the whole grid | {pct(ib['roa_full'])} | — | — | {pct(lq['roa_full'])} |",
             f"| +-20 % parameters, {r['draws']} draws | {pct(ib['draws_settled'])} | {pct(n['draws_settled'])} | "
             f"{pct(rti['draws_settled'])} | {pct(lq['draws_settled'])} |",
             f"| settling from the model's start (p1 / p2) | {ib['start']} | {n['start']} | {rti['start']} | "
             f"{lq['start']} |",
             f"| noisy sensor: RMS u | {noise(ib)} | {noise(n)} | {noise(rti)} | {noise(lq)} |",
             f"| compute per step, host | C step: median {c['median_ns']:.0f} ns, worst {c['max_ns']:.0f} ns | "
             f"{solve(n)} | {solve(rti)} | — |",
             f"| median ratio to the IBISMC's C step | 1 | {n['timing']['median_s'] * 1e9 / c['median_ns']:.3g} | "
             f"{rti['timing']['median_s'] * 1e9 / c['median_ns']:.3g} | — |",
             "| arithmetic per step | " + (f"{fw['instr_mean']:.0f} Cortex-M4F instructions (max {fw['instr_max']:.0f})"
                                           if fw else "firmware not measured")
             + f" | >= {n['timing']['ops_per_solve']:.3g} operations"
             f" | >= {rti['timing']['ops_per_solve']:.3g} operations | — |", ""]
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("examples", nargs="*", default=list(EXAMPLES))
    ap.add_argument("--jobs", type=int, default=2, help="processes for the NMPC's runs")
    ap.add_argument("--roa-stride", type=int, nargs=2, default=(10, 7),
                    help="the NMPC's subgrid: every n1-th p1, n2-th p2")
    ap.add_argument("--draws", type=int, default=10, help="the first DRAWS of the report's parameter draws")
    ap.add_argument("--horizon", type=int, default=NmpcOptions.horizon)
    ap.add_argument("--period", type=float, default=NmpcOptions.period)
    ap.add_argument("--skip-firmware", action="store_true")
    ap.add_argument("--json", default=str(ROOT / "bench" / "nmpc_results.json"))
    ap.add_argument("--reuse-nmpc", metavar="JSON", help="take the NMPC's rows from this earlier output where an "
                    "example's NMPC inputs are the same (the robust and the quiet cart)")
    ap.add_argument("--timing-only", action="store_true", help="only the compute per step (C step, NMPC solves)")
    args = ap.parse_args()
    if args.timing_only:
        rows = [timing_only(name, args) for name in args.examples]
        print(json.dumps(rows, indent=2))
        return 0
    cache: dict = {}
    results = []
    for name in args.examples:
        t0 = time.perf_counter()
        r = one_example(name, args, cache)
        results.append(r)
        print(table(r), flush=True)
        print(f"({name}: {time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
        Path(args.json).write_text(json.dumps(results, indent=2, default=lambda v: None if v is None else str(v))
                                   + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
