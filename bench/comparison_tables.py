"""IBISMC, LQR and NMPC side by side on every bundled balance example: docs/comparisons.md's tables.

    nice -n 19 .venv/bin/python bench/comparison_tables.py [EXAMPLE ...] [--nmpc EXAMPLE ...]
        [--nmpc-variants nmpc-rti nmpc] [--draws 200] [--nmpc-draws 10] [--md docs/comparisons.md]

Per example (default `EXAMPLES`: examples/*.yaml that balance a 2-DOF plant; the swing-up
example is a hybrid swing-up and hand-over, judged from the hanging start, not from a grid
about the upright, and examples/identify/ holds identification fixtures), every controller
through the one batch engine, the one settling rule (the scenarios' bands, held to the end for
the dwell) and under the file's input limit:

- region of attraction: the settled share of the robustness map's 9 x 11 grid of starts at
  rest (ibismc_sym.analysis.robustness.roa_starts with quick: 98 % of p2's domain, p1 over
  five times the model's start within p1's domain), the nominal plant;
- the share of +-20 % parameter draws (every parameter but g, uniform; the report's draws) that
  settle from the model's start; the NMPC on the first `--nmpc-draws` of them;
- the settling time of p1 and p2 from the model's start;
- RMS u over the run's second half read through the sensor: the model's `sensors` (encoders,
  delay) and its estimator where it declares them, else the report's noisy positions and a
  filtered difference (ibismc_sym.analysis.robustness.noise_sensor);
- compute per step: the IBISMC's generated C step (-O2, timed along its own run, the code of
  bench/bench_nmpc.py), the NMPC's solve wall time over every solve of its runs.

The IBISMC runs with the file's gains, and with examples/<name>_roa.yaml's and
<name>_roa_quiet.yaml's where those files exist (a column each); the LQR with the file's
`design.lqr` weights, the same limit, rate, sensor and estimator; the NMPC
(ibismc_sym.controllers.nmpc: IPOPT to convergence, "nmpc", or one SQP step a sample,
"nmpc-rti") at its own 50 Hz, horizon 40 (0.8 s), on the
examples given to --nmpc.  Every sweep goes through ibismc_sym.simulation.sweep_cache (one run
a chunk for the NMPC): an interrupted run, started again with the same arguments, resumes from
the runs already finished.  The NMPC does not depend on the IBISMC's gains: an example whose
plant, starts, draws and sensor equal an earlier one's takes that one's NMPC rows.

Writes --json (default bench/comparison_results.json) and --md (default docs/comparisons.md's
tables, between its markers) after each example.

    nice -n 19 .venv/bin/python bench/comparison_tables.py [EXAMPLE ...] --region-rates 1000 100

measures only the region of attraction with every controller sampled at each rate
(bench/region_rates.py) and writes --rates-json (default bench/comparison_rates.json) and its own
table in --md ("Region of attraction at other controller rates"), leaving the others as they are.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_nmpc import ibismc_c_step, nmpc_inputs  # noqa: E402
from region_rates import rates_table, region_at_rates, write_rates_markdown  # noqa: E402

from ibismc_sym.analysis.robustness import noise_sensor, parameter_draws, roa_starts  # noqa: E402
from ibismc_sym.controllers.nmpc_problem import NmpcOptions  # noqa: E402
from ibismc_sym.core.outputs import write_atomic, write_json  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.simulation.batch import BatchEngine  # noqa: E402
from ibismc_sym.simulation.nmpc_engine import NmpcEngine, SolveStats  # noqa: E402
from ibismc_sym.simulation.scenario_runs import settle_bands  # noqa: E402
from ibismc_sym.simulation.sweep_cache import run_sweep, sweep_cache  # noqa: E402
from ibismc_sym.synthesis import conditions  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402

EXAMPLES = ("cart_pendulum", "cart_pendulum_robust", "cart_pendulum_quiet", "cart_pendulum_friction",
            "cart_pendulum_encoders", "cart_pendulum_dc_motor", "cart_pendulum_dc_motor_encoders",
            "ball_and_beam", "ball_and_beam_friction", "inertia_wheel_pendulum", "inertia_wheel_pendulum_friction",
            "tora", "tora_friction")
SKIPPED = {"cart_pendulum_swing_up": "a hybrid swing-up and hand-over from the hanging start, not a balance "
                                     "from a grid of starts about the upright",
           "identify/*": "identification fixtures for `ibismc-synth identify`, not controller examples"}
BEGIN, END = "<!-- comparison tables: begin -->", "<!-- comparison tables: end -->"
# the tuned gain sets beside an example's own: examples/<name><suffix>.yaml where it exists
TUNED = {"ibismc_roa": "_roa", "ibismc_roa_quiet": "_roa_quiet"}
TITLES = {"ibismc": "IBISMC (file's gains)", "ibismc_roa": "IBISMC (roa-tuned)",
          "ibismc_roa_quiet": "IBISMC (roa-tuned, low noise)", "lqr": "LQR (file's weights)",
          "nmpc-rti": "NMPC (RTI)", "nmpc": "NMPC (IPOPT)"}


def measure(engine: BatchEngine, sets: dict, bands: np.ndarray, label: str, chunk: int | None = None) -> dict:
    """One controller's row: each set of runs through the sweep cache, the figures of the table.

    Parameters
    ----------
    engine : BatchEngine
        The controller's engine (a `BatchEngine` or an `NmpcEngine`).
    sets : dict
        "roa", "draws", "start", "sensor": keyword arguments of `engine.runs`.
    bands : numpy.ndarray
        The settling bands.
    label : str
        The sweeps' name in the cache's report lines.
    chunk : int, optional
        Runs a chunk (the NMPC: 1).

    Returns
    -------
    dict
        Shares, settling times, RMS u, the run outcomes' descriptions and, for an NMPC, its solves.
    """
    kw = {} if chunk is None else {"chunk_runs": chunk}
    res = {k: run_sweep(engine, engine.own(engine.runs(**v)), bands, label=f"{label}: {k}", **kw)
           for k, v in sets.items()}
    st, sn = res["start"], res["sensor"]
    row = {"roa_settled_share": float(np.mean(res["roa"].settled)), "roa_starts": len(res["roa"].settled),
           "roa_settled": [bool(v) for v in res["roa"].settled],
           "draws_settled_share": float(np.mean(res["draws"].settled)), "draws": len(res["draws"].settled),
           "start_settled": bool(st.settled[0]), "start": st.describe(0),
           "settling_s": [float(st.settling_time[0, 0]), float(st.settling_time[0, 2])],
           "sensor_u_rms": float(sn.u_rms[0]), "sensor_settled": bool(sn.settled[0])}
    if "roa_sensor" in res:
        row["roa_sensor_settled_share"] = float(np.mean(res["roa_sensor"].settled))
    if hasattr(res["roa"], "solves"):
        stats = SolveStats.concat([r.solves for r in res.values()])  # type: ignore[attr-defined]  # NmpcResult
        row["solves"] = stats.summary()
        row["options"] = engine.options.describe()  # type: ignore[attr-defined]  # an NmpcEngine
    return row


def example_rows(name: str, args, nmpc_done: dict) -> dict:
    """Every controller's row on one example (`measure`), and the IBISMC's C step."""
    path = ROOT / "examples" / f"{name}.yaml"
    s = synthesize(load_model(str(path)))
    m = s.model
    bands = settle_bands(s, m.scenarios)
    q0 = np.array(conditions.initial_state(s), dtype=float)
    g1, g2, starts = roa_starts(s, quick=True)
    ib = BatchEngine(s)
    draws, _ = parameter_draws(ib, args.draws)
    std = ib.sensing.noise_for(noise_sensor(s))
    sets = {"roa": {"q0": starts}, "draws": {"q0": q0, "plant_params": draws}, "start": {"q0": q0},
            "sensor": {"q0": q0, "noise_std": std, "seed": 1, "sensed": True}}
    if ib.sensing.declared:  # the rig's own sensor: the grid read through it too (the NMPC keeps the exact state)
        sets["roa_sensor"] = {"q0": starts, "noise_std": std, "seed": 1, "sensed": True}
    out: dict = {"example": name, "state_names": list(m.state_names), "input_limit": m.input_limit,
                 "rate_hz": 1.0 / float(m.simulation.controller_period),
                 "grid": {m.state_names[0]: [float(g1[0]), float(g1[-1]), len(g1)],
                          m.state_names[2]: [float(g2[0]), float(g2[-1]), len(g2)]},
                 "sensor": ("the file's sensors: " + "; ".join(ib.sensing.design.notes) if ib.sensing.declared
                            else "noisy positions (" + ", ".join(f"{k} {v:.3g}" for k, v in noise_sensor(s).items())
                            + "), " + "; ".join(ib.sensing.design.notes)),
                 "controllers": {}}
    rows = out["controllers"]
    rows["ibismc"] = measure(ib, sets, bands, f"{name}, IBISMC")
    for key, suffix in TUNED.items():
        tuned = ROOT / "examples" / f"{name}{suffix}.yaml"
        if tuned.exists():
            st = synthesize(load_model(str(tuned)))
            rows[key] = measure(BatchEngine(st), sets, bands, f"{name}{suffix}, IBISMC")
            rows[key]["file"] = f"examples/{tuned.name}"
    rows["lqr"] = measure(BatchEngine(s, controller="lqr"), sets, bands, f"{name}, LQR")
    with tempfile.TemporaryDirectory() as tmp:
        out["ibismc_c_step"] = ibismc_c_step(s, Path(tmp))
    if name in args.nmpc:
        digest = out["nmpc_inputs"] = nmpc_inputs(s, bands, starts, draws[:args.nmpc_draws], std)
        for v in args.nmpc_variants:
            if (digest, v) in nmpc_done:
                src = nmpc_done[(digest, v)]
                rows[v] = src if src["example"] == name else {**src, "reused_from": src["example"]}
                continue
            t0 = time.perf_counter()
            eng = NmpcEngine(s, NmpcOptions(variant=v))
            nsets = {k: v for k, v in sets.items() if k != "roa_sensor"}
            nsets["draws"] = {"q0": q0, "plant_params": draws[:args.nmpc_draws]}
            rows[v] = {**measure(eng, nsets, bands, f"{name}, {v}", chunk=1), "example": name,
                       "wall_s": time.perf_counter() - t0}
            nmpc_done[(digest, v)] = rows[v]
    return out


def _pct(v: float) -> str:
    return f"{100 * v:.1f} %"


def _settle(r: dict) -> str:
    if not r["start_settled"]:
        return "not settled" if r["start"].startswith("ok") else r["start"]
    return f"{r['settling_s'][0]:.2f} s / {r['settling_s'][1]:.2f} s"


def _rms(r: dict) -> str:
    v = r["sensor_u_rms"]
    text = "does not complete" if v is None or not np.isfinite(v) else f"{v:.3g}"
    return text + ("" if r["sensor_settled"] else " (not settled)")


def _compute(key: str, r: dict, ex: dict) -> str:
    if key.startswith("ibismc"):
        c = ex["ibismc_c_step"]
        # the worst single step on a shared machine is a preemption, not the code: the best pass's mean instead
        return f"C step median {c['median_ns']:.0f} ns (mean of the best pass {c['mean_ns_best_pass']:.0f} ns)"
    if key == "lqr":
        return "4 multiply-adds and a clamp"
    s = r["solves"]
    return (f"solve wall median {1e3 * s['median_s']:.1f} ms, p99 {1e3 * s['p99_s']:.0f} ms "
            f"({s['failed']} of {s['solves']} failed)")


def table(ex: dict) -> str:
    """The markdown table of one example.

    Parameters
    ----------
    ex : dict
        `example_rows`'s output.

    Returns
    -------
    str
    """
    rows = ex["controllers"]
    keys = [k for k in TITLES if k in rows]
    n1, n2 = ex["state_names"][0], ex["state_names"][2]
    g = ex["grid"]
    limit = "no input limit" if ex["input_limit"] is None else f"|u| <= {ex['input_limit']:g}"
    head = [f"### {ex['example']}", "",
            f"Grid {g[n1][2]} x {g[n2][2]}: {n1}(0) in [{g[n1][0]:.3g}, {g[n1][1]:.3g}], {n2}(0) in "
            f"[{g[n2][0]:.3g}, {g[n2][1]:.3g}], at rest; {limit}; IBISMC and LQR at "
            f"{ex['rate_hz']:g} Hz; sensor: {ex['sensor']}.", "",
            "| | " + " | ".join(TITLES[k] for k in keys) + " |", "|---" * (len(keys) + 1) + "|"]

    def line(label: str, f) -> str:
        return f"| {label} | " + " | ".join(f(k, rows[k]) for k in keys) + " |"
    body = [line("region of attraction (settled share of the grid)",
                 lambda k, r: f"{_pct(r['roa_settled_share'])} ({sum(r['roa_settled'])} of {r['roa_starts']})"),
            *([line("region of attraction read through the sensor", lambda k, r: _pct(r["roa_sensor_settled_share"])
                    if "roa_sensor_settled_share" in r else "—")] if any("roa_sensor_settled_share" in r
                                                                        for r in rows.values()) else []),
            line("+-20 % parameter draws settled", lambda k, r: f"{_pct(r['draws_settled_share'])} of {r['draws']}"),
            line("settling from the model's start (p1 / p2)", lambda k, r: _settle(r)),
            line("RMS u with the sensor (second half)", lambda k, r: _rms(r)),
            line("compute per step", lambda k, r: _compute(k, r, ex))]
    notes = [f"- {TITLES[k]}: {rows[k]['options']}" + (f" (runs of {rows[k]['reused_from']}: same plant, starts, "
                                                       "draws and sensor)" if rows[k].get("reused_from") else "")
             for k in keys if "options" in rows[k]]
    return "\n".join(head + body + ([""] + notes if notes else []) + [""])


def summary(results: list[dict]) -> str:
    """One line per example: each controller's region of attraction and the issue's two region aims.

    Parameters
    ----------
    results : list of dict
        `example_rows`'s outputs.

    Returns
    -------
    str
        A markdown table.
    """
    lines = ["| example | " + " | ".join(TITLES[k] for k in TITLES) + " | best IBISMC >= LQR | best IBISMC within 10 "
             "points of the NMPC |", "|---" * (len(TITLES) + 3) + "|"]
    for ex in results:
        rows = ex["controllers"]
        roa = {k: rows[k]["roa_settled_share"] for k in TITLES if k in rows}
        best = max(v for k, v in roa.items() if k.startswith("ibismc"))
        nmpc = max((v for k, v in roa.items() if k.startswith("nmpc")), default=None)
        gap = "not measured" if nmpc is None else (
            f"{'yes' if nmpc - best <= 0.1 + 1e-12 else 'no'} ({100 * (nmpc - best):.1f} points below it)")
        vs_lqr = f"{'yes' if best >= roa['lqr'] else 'no'} ({100 * (best - roa['lqr']):+.1f} points)"
        lines.append(f"| {ex['example']} | " + " | ".join(_pct(roa[k]) if k in roa else "—" for k in TITLES)
                     + f" | {vs_lqr} | {gap} |")
    return "\n".join(lines) + "\n"


def write_markdown(path: Path, results: list[dict]) -> None:
    """The tables between the markers of `path` (the whole text after a header where it has none)."""
    tables = "### Region of attraction, every example\n\n" + summary(results) + "\n" + "\n".join(
        table(r) for r in results)
    text = path.read_text(encoding="utf-8") if path.exists() else "# Comparisons\n\n"
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN)] + BEGIN + "\n\n" + tables + "\n" + text[text.index(END):]
    else:
        text = text.rstrip("\n") + "\n\n" + BEGIN + "\n\n" + tables + "\n" + END + "\n"
    write_atomic(path, text)


def region_rates_main(args) -> int:
    """``--region-rates``: each example's region at each rate, kept beside an earlier run's other examples."""
    earlier = json.loads(Path(args.rates_json).read_text())["examples"] if Path(args.rates_json).exists() else []
    results = {r["example"]: r for r in earlier}
    order = {n: i for i, n in enumerate(EXAMPLES)}
    with sweep_cache(report=lambda line: print(line, file=sys.stderr, flush=True)):
        for name in args.examples:
            results[name] = region_at_rates(ROOT, name, args.region_rates)
            done = sorted(results.values(), key=lambda r: order.get(r["example"], len(order)))
            print(rates_table(done[-1:], args.region_rates), flush=True)
            write_json(args.rates_json, {"rates_hz": args.region_rates, "examples": done})
            write_rates_markdown(Path(args.md), done, args.region_rates)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("examples", nargs="*", default=list(EXAMPLES))
    ap.add_argument("--nmpc", nargs="*", default=["cart_pendulum", "cart_pendulum_robust", "cart_pendulum_quiet"],
                    help="examples the NMPC runs on (the three carts share one plant: the runs are the first's)")
    ap.add_argument("--nmpc-variants", nargs="*", default=["nmpc-rti", "nmpc"], choices=("nmpc-rti", "nmpc"))
    ap.add_argument("--draws", type=int, default=200, help="+-20 %% parameter draws (the report's)")
    ap.add_argument("--nmpc-draws", type=int, default=10, help="the first of them the NMPC runs")
    ap.add_argument("--json", default=str(ROOT / "bench" / "comparison_results.json"))
    ap.add_argument("--md", default=str(ROOT / "docs" / "comparisons.md"))
    ap.add_argument("--tables-only", action="store_true", help="rewrite --md from --json, run nothing")
    ap.add_argument("--region-rates", type=float, nargs="+", metavar="HZ",
                    help="measure only the region of attraction with the controllers sampled at these rates "
                         "(bench/region_rates.py): --rates-json and its own table in --md, the others untouched")
    ap.add_argument("--rates-json", default=str(ROOT / "bench" / "comparison_rates.json"))
    args = ap.parse_args(argv)
    if args.region_rates:
        return region_rates_main(args)
    # an earlier run's examples are kept (a run on some examples replaces only theirs), in EXAMPLES' order
    earlier = json.loads(Path(args.json).read_text())["examples"] if Path(args.json).exists() else []
    results = {r["example"]: r for r in earlier}
    nmpc_done = {(r["nmpc_inputs"], k): v for r in earlier for k, v in r["controllers"].items()
                 if "options" in v and "reused_from" not in v and "nmpc_inputs" in r}
    order = {n: i for i, n in enumerate(EXAMPLES)}
    if args.tables_only:
        write_markdown(Path(args.md), sorted(results.values(), key=lambda r: order.get(r["example"], len(order))))
        return 0
    with sweep_cache(report=lambda line: print(line, file=sys.stderr, flush=True)):
        for name in args.examples:
            t0 = time.perf_counter()
            results[name] = example_rows(name, args, nmpc_done)
            print(table(results[name]), flush=True)
            print(f"({name}: {time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
            done = sorted(results.values(), key=lambda r: order.get(r["example"], len(order)))
            write_json(args.json, {"skipped": SKIPPED, "examples": done})
            write_markdown(Path(args.md), done)
    return 0


if __name__ == "__main__":
    sys.exit(main())
