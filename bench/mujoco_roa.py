"""The imported cart-pole's IBISMC beside LQR in MuJoCo, at 1 kHz and at 100 Hz: docs/comparisons.md's
"In MuJoCo's own integration" and docs/workflows.md's region-of-attraction figure.

    .venv/bin/python bench/mujoco_roa.py [MODEL.yaml] [MODEL.xml] [--grid 9x11] [--rates 1000 100]
        [--p1 P1 --p2 P2] [--duration S] [--json FILE] [-o PNG]

MODEL.yaml (default examples/mujoco/cart_pole_tuned.yaml, `ibismc-synth tune`'s output for the
file `ibismc-synth import examples/mujoco/cart_pole.xml` writes) is synthesized, and its
generated controller runs against MuJoCo's own RK4 integration of MODEL.xml from every start of
an N1 x N2 grid of (p1_0, p2_0) at rest (ibismc_sym.analysis.mujoco_roa); so does the LQR
baseline's generated code (the file's design.lqr weights), under the same ctrlrange.  The grid
spans the model file's domain (98 % of it: for the cart-pole x within the rail's +-2 m joint
range, theta short of horizontal) unless --p1 and --p2 give a box of +-P1, +-P2.  Each rate in
--rates is the controllers' sample rate (u held between samples) while MuJoCo integrates at the
model's 1 ms throughout.  A start is settled when the state stays in the scenarios' default
bands at every sample of the last second; each run also records whether MuJoCo's end stops
acted (a joint beyond its range: the cart striking the end of its rail), which the model file
does not have, and the share settled without that.  Prints the shares, writes --json
(default bench/mujoco_roa_results.json) and the maps (default docs/figures/mujoco_cart_pole_roa.png).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ibismc_sym.analysis.mujoco_roa import domain_grid, region_runs  # noqa: E402
from ibismc_sym.core.outputs import write_json  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402

TITLES = {"ibismc": "IBISMC", "lqr": "LQR"}


def _relative(path: str) -> str:
    p = Path(path).resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(path)


def _figure(path: str, name: str, p1: np.ndarray, p2: np.ndarray, by_rate: dict, labels: tuple[str, str],
            duration: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    rows = len(by_rate)
    fig, axes = plt.subplots(rows, 2, figsize=(9, 3.6 * rows), sharex=True, sharey=True, squeeze=False)
    step1, step2 = (p1[1] - p1[0]) / 2, (p2[1] - p2[0]) / 2
    for row, (rate, maps) in zip(axes, by_rate.items()):
        for ax, (kind, grid) in zip(row, maps.items()):
            ax.imshow(grid, origin="lower", cmap=ListedColormap(["#d9534f", "#5cb85c"]), vmin=0, vmax=1,
                      extent=(p1[0] - step1, p1[-1] + step1, p2[0] - step2, p2[-1] + step2), aspect="auto")
            ax.set_title(f"{TITLES[kind]} at {rate:g} Hz: {100 * grid.mean():.0f} % settle", fontsize=10)
        row[0].set_ylabel(f"{labels[1]}(0)")
    for ax in axes[-1]:
        ax.set_xlabel(f"{labels[0]}(0)")
    fig.suptitle(f"{name}: starts at rest that settle in MuJoCo (RK4, 1 ms), {duration:g} s runs", fontsize=10)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", nargs="?", default=str(ROOT / "examples" / "mujoco" / "cart_pole_tuned.yaml"))
    parser.add_argument("mjcf", nargs="?", default=str(ROOT / "examples" / "mujoco" / "cart_pole.xml"))
    parser.add_argument("--grid", default="9x11", help="points in p1 and p2, N1xN2 (default 9x11)")
    parser.add_argument("--p1", type=float, help="p1_0 in [-P1, P1] (default: the model's domain)")
    parser.add_argument("--p2", type=float, help="p2_0 in [-P2, P2] (default: the model's domain)")
    parser.add_argument("--rates", type=float, nargs="+", default=[1000.0, 100.0],
                        help="the controllers' sample rates, Hz (default 1000 100); MuJoCo's step stays the model's")
    parser.add_argument("--duration", type=float, default=8.0, help="seconds per run (default 8)")
    parser.add_argument("--backend", default="auto")
    parser.add_argument("--json", default=str(ROOT / "bench" / "mujoco_roa_results.json"))
    parser.add_argument("-o", "--output", default=str(ROOT / "docs" / "figures" / "mujoco_cart_pole_roa.png"))
    args = parser.parse_args(argv)
    n1, n2 = (int(v) for v in args.grid.lower().split("x"))
    start = time.perf_counter()
    synthesis = synthesize(load_model(args.model))
    m = synthesis.model
    p1, p2 = domain_grid(synthesis, n1, n2)
    if args.p1 is not None:
        p1 = np.linspace(-args.p1, args.p1, n1)
    if args.p2 is not None:
        p2 = np.linspace(-args.p2, args.p2, n2)
    names = (m.state_names[0], m.state_names[2])
    by_rate: dict[float, dict[str, np.ndarray]] = {}
    record = []
    for rate in args.rates:
        t0 = time.perf_counter()
        runs = region_runs(synthesis, args.mjcf, p1, p2, duration=args.duration, backend=args.backend,
                           period=1.0 / rate)
        maps = {kind: np.vectorize(lambda r: r.settled, otypes=[bool])(grid) for kind, grid in runs.items()}
        stops = {kind: np.vectorize(lambda r: r.beyond_range, otypes=[bool])(grid) for kind, grid in runs.items()}
        by_rate[rate] = maps
        for kind, grid in maps.items():
            clean = grid & ~stops[kind]
            print(f"{TITLES[kind]} at {rate:g} Hz: {100 * grid.mean():.1f} % of {grid.size} starts settle in MuJoCo "
                  f"({100 * clean.mean():.1f} % without striking an end stop)")
        record.append({"rate_hz": rate, "period_s": 1.0 / rate, "seconds": time.perf_counter() - t0,
                       **{kind: {"settled_share": float(grid.mean()), "settled": int(grid.sum()),
                                 "settled_within_ranges_share": float((grid & ~stops[kind]).mean()),
                                 "map": grid.astype(int).tolist(), "end_stop_map": stops[kind].astype(int).tolist()}
                          for kind, grid in maps.items()}})
    write_json(args.json, {
        "command": " ".join(["bench/mujoco_roa.py", *map(shlex.quote, sys.argv[1:] if argv is None else argv)]),
        "model": _relative(args.model), "mjcf": _relative(args.mjcf), "gains": dict(m.gains),
        "grid": {"shape": [n1, n2], names[0]: [float(p1[0]), float(p1[-1])],
                 names[1]: [float(p2[0]), float(p2[-1])],
                 "map_rows": names[1], "map_columns": names[0]},
        "duration_s": args.duration, "mujoco_timestep_s": float(m.simulation.controller_period),
        "input_limit": m.input_limit, "rates": record})
    _figure(args.output, m.name, p1, p2, by_rate, names, args.duration)
    print(f"wrote {args.json} and {args.output} ({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
