"""`ibismc-synth identify` measured: interval coverage over seeds, held-out fit, the Furuta's
combination named, and the time of a 10 s, 1 kHz fit of 4 parameters.

    .venv/bin/python bench/bench_identify.py [--seeds 100] [--jobs 2] [--json FILE] [--least-squares] [--no-encoders]

Coverage: a QUBE-class Furuta (examples/identify/qube_furuta.yaml; Dr, Dp, km, Jr free, the true
plant 15 % off the datasheet in each) and an IP02-class cart (examples/identify/ip02_cart.yaml;
Mc, Beq, km, Bp, Jp free, likewise), each logged in two 5 s runs at 1 kHz from the pendulum
hanging, chirped on the voltage, read through the rigs' encoders (2048 and 4096 counts per turn,
2.275e-5 m per count) with white noise; the first run is fitted, the second held out.  Every seed
draws new noise on the same true plant (tests/identify_data.py integrates it by RK4 of the
loader's sympy expressions, four steps a sample, apart from the fit's CasADi graph).  For every
identifiable parameter and every named combination, the share of seeds whose 95 % interval holds
the true value; pooled over all of them; the held-out NRMSE fit; how often the Furuta's
Dr + kt km/Rm (and the cart's Beq + Kg^2 kt km/(Rm r^2)) is named; each parameter's mean error in
its standard deviations (a bias shows as a mean away from 0).  `--least-squares` fits every signal
by least squares (the encoders' quantization taken as white noise), `--no-encoders` logs the same
noise without the quantization: the two halves of the check that the quantization was a bias.

Timing: one 10 s run at 1 kHz of the Furuta, fitted whole (no held-out run), 4 free parameters
that the run determines (Dr, Dp, Jr, Rm), and again with Dr, Dp, km, Jr (an undetermined pair:
a second, pinned solve); the wall time of `identify`, beside a baseline measured in the same run:
the model's free-run simulation of the same 10 s (Plant.simulate).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import sympy

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from identify_data import noisy_log, simulate_truth, synthetic_run, write_log  # noqa: E402

from ibismc_sym.analysis.identification import excitation, identify, make_plant  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402

HANGING = (0.0, 0.0, math.pi, 0.0)
PLANTS = {
    "furuta": {"model": ROOT / "examples" / "identify" / "qube_furuta.yaml", "free": ("Dr", "Dp", "km", "Jr"),
               "noise": {"theta": 5e-4, "alpha": 5e-4},
               "step": {"theta": 2 * math.pi / 2048, "alpha": 2 * math.pi / 2048}, "amplitude": 3.0,
               "combination": "Dr + km*kt/Rm"},
    "ip02": {"model": ROOT / "examples" / "identify" / "ip02_cart.yaml", "free": ("Mc", "Beq", "km", "Bp", "Jp"),
             "noise": {"x": 2e-5, "theta": 5e-4}, "step": {"x": 2.275e-5, "theta": 2 * math.pi / 4096},
             "amplitude": 2.0, "combination": "Beq + Kg**2*eta_g*eta_m*km*kt/(Rm*r**2)"},
}


_TRUTH: dict = {}


def _truth(plant: str, model, true, run: int, amplitude: float):
    """(t, u, states) of a run of the true plant: the same every seed, computed once per process."""
    key = (plant, run)
    if key not in _TRUTH:
        t, u = excitation("chirp", 5.0, 1000.0, amplitude, f0=0.3, f1=5.0)
        _TRUTH[key] = (t, u, simulate_truth(model, true, HANGING, t, u))
    return _TRUTH[key]


def one_seed(plant: str, seed: int, noise_scale: float = 1.0, quantized: bool = True, encoders: bool = True) -> dict:
    spec = dict(PLANTS[plant])
    spec["noise"] = {k: v * noise_scale for k, v in spec["noise"].items()}
    if not encoders:
        spec["step"] = {}  # the same noise, read without the encoders' quantization
    model = load_model(spec["model"])
    true = dict(model.parameters)
    for n in spec["free"]:
        true[n] *= 1.15
    rng = np.random.default_rng(seed)
    with tempfile.TemporaryDirectory() as tmp:
        paths = []
        for i, amp in enumerate((spec["amplitude"], 0.7 * spec["amplitude"])):
            t, u, states = _truth(plant, model, true, i, amp)
            sig = noisy_log(states, model, spec["noise"], spec["step"], rng)
            paths.append(write_log(Path(tmp) / f"run{i}.csv", t, u, sig, "V"))
        result = identify(model, paths[:1], spec["free"], validate=paths[1:], quantized=quantized)
    symbols = {n: model.symbol(n) for n in model.parameters}
    covered, z = {}, {}
    for p in result.parameters:
        if p.identifiable:
            covered[p.name] = bool(p.low <= true[p.name] <= p.high)
            z[p.name] = math.log(p.value / true[p.name]) / p.relative_sd  # the error in standard deviations
    named = False
    for c in result.combinations:
        value = float(c.combination.expr.xreplace({symbols[n]: v for n, v in true.items()}))
        covered[c.combination.text] = bool(c.low <= value <= c.high)
        named |= sympy.simplify(c.combination.expr - sympy.sympify(spec["combination"], locals=symbols)) == 0
    return {"plant": plant, "seed": seed, "covered": covered, "z": z, "named": bool(named),
            "undetermined": [sorted(d.involved) for d in result.statistics.undetermined],
            "fit": min(f.worst for f in result.validation), "wall_s": result.wall_s}


def timing() -> dict:
    model = load_model(PLANTS["furuta"]["model"])
    true = dict(model.parameters)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, free in (("4 determined (Dr, Dp, Jr, Rm)", ("Dr", "Dp", "Jr", "Rm")),
                            ("Dr, Dp, km, Jr (an undetermined pair)", ("Dr", "Dp", "km", "Jr"))):
            run_true = dict(true)
            for n in free:
                run_true[n] *= 1.15
            t, u, sig, _ = synthetic_run(model, run_true, HANGING, 10.0, 1000.0, 3.0, 7, PLANTS["furuta"]["noise"],
                                         PLANTS["furuta"]["step"], f0=0.3, f1=5.0)
            path = write_log(Path(tmp) / "ten.csv", t, u, sig, "V")
            plant = make_plant(model, ())
            tic = time.perf_counter()
            plant.simulate(HANGING, t, u)
            base = time.perf_counter() - tic
            tic = time.perf_counter()
            result = identify(model, [path], free, holdout=0.0)
            wall = time.perf_counter() - tic
            out[label] = {"samples": len(t), "wall_s": wall, "solve_s": result.solver["solve_wall_s"],
                          "iterations": result.solver["iterations"], "solves": result.solver["solves"],
                          "baseline_simulation_s": base, "ratio": wall / base}
    return out


def figure(path: Path) -> None:
    """docs/identify.md's figure: the Furuta's held-out run beside the model fitted to the other."""
    import shutil

    from ibismc_sym.reports.identify_report import write_identification

    spec = PLANTS["furuta"]
    model = load_model(spec["model"])
    true = dict(model.parameters)
    for n in spec["free"]:
        true[n] *= 1.15
    with tempfile.TemporaryDirectory() as tmp:
        paths = []
        for i, amp in enumerate((3.0, 2.0)):
            t, u, sig, _ = synthetic_run(model, true, HANGING, 10.0, 1000.0, amp, 1 + i, spec["noise"], spec["step"],
                                         f0=0.3, f1=5.0)
            paths.append(write_log(Path(tmp) / f"furuta_run{i + 1}.csv", t, u, sig, "V"))
        result = identify(model, paths[:1], spec["free"], validate=paths[1:])
        written = write_identification(result, Path(tmp))
        held = [p for p in written if p.name.startswith("identify_1_")]
        shutil.copyfile(held[0], path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--json", default=str(ROOT / "bench" / "identify_results.json"))
    parser.add_argument("--no-timing", action="store_true")
    parser.add_argument("--plants", default=",".join(PLANTS), help="comma separated, from furuta,ip02")
    parser.add_argument("--noise-scale", type=float, default=1.0, help="the encoders' added noise times this")
    parser.add_argument("--no-figure", action="store_true")
    parser.add_argument("--least-squares", action="store_true",
                        help="fit every signal by least squares (identify(..., quantized=False)), as before")
    parser.add_argument("--no-encoders", action="store_true", help="log the same noise without the quantization")
    parser.add_argument("--figure", default=str(ROOT / "docs" / "figures" / "identify_furuta_held_out.png"))
    args = parser.parse_args(argv)
    report: dict = {}
    if not args.no_figure:
        figure(Path(args.figure))
        print(f"wrote {args.figure}")
    if not args.no_timing:
        report["timing"] = timing()
        for label, row in report["timing"].items():
            print(f"timing, {label}: {row['samples']} samples, identify {row['wall_s']:.2f} s "
                  f"(IPOPT {row['solve_s']:.2f} s, {row['iterations']} iterations in {row['solves']} solves), "
                  f"{row['ratio']:.0f} x the model's free-run simulation of the run "
                  f"({row['baseline_simulation_s']:.3f} s)")
    tic = time.perf_counter()
    plants = [p for p in args.plants.split(",") if p] if args.seeds > 0 else []
    jobs = [(plant, seed, args.noise_scale, not args.least_squares, not args.no_encoders) for plant in plants
            for seed in range(args.seeds)]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(one_seed, *zip(*jobs)))
    report["noise_scale"] = args.noise_scale
    report["quantized_likelihood"] = not args.least_squares
    report["encoders"] = not args.no_encoders
    report["seeds"] = args.seeds
    report["runs"] = rows
    pooled = []
    for plant in plants:
        mine = [r for r in rows if r["plant"] == plant]
        names = sorted({k for r in mine for k in r["covered"]})
        coverage = {}
        for n in names:
            hits = [r["covered"][n] for r in mine if n in r["covered"]]
            coverage[n] = {"share": float(np.mean(hits)), "of": len(hits)}
            pooled += hits
        fits = [r["fit"] for r in mine]
        bias = {n: float(np.mean([r["z"][n] for r in mine if n in r.get("z", {})]))
                for n in sorted({k for r in mine for k in r.get("z", {})})}
        report[plant] = {"coverage": coverage, "mean_error_sd": bias, "named": sum(r["named"] for r in mine),
                         "of": len(mine),
                         "fit_min": min(fits), "fit_median": float(np.median(fits)),
                         "wall_median_s": float(np.median([r["wall_s"] for r in mine]))}
        print(f"{plant}: 95 % interval coverage " + ", ".join(f"{n} {100 * c['share']:.0f} % (of {c['of']})"
                                                              for n, c in coverage.items()))
        print(f"{plant}: mean error in standard deviations " + ", ".join(f"{n} {v:+.2f}" for n, v in bias.items()))
        print(f"{plant}: combination named in {report[plant]['named']} of {len(mine)}; held-out fit min "
              f"{min(fits):.2f} %, median {np.median(fits):.2f} %")
    report["pooled_coverage"] = float(np.mean(pooled)) if pooled else None
    if pooled:
        print(f"pooled coverage {100 * report['pooled_coverage']:.1f} % of {len(pooled)} intervals "
              f"({time.perf_counter() - tic:.0f} s)")
    Path(args.json).write_text(json.dumps(report, indent=1) + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
