"""From MuJoCo's logs back to a controller that runs in MuJoCo: identify, tune, run, beside the truth.

    .venv/bin/python bench/identify_mujoco_loop.py [--evaluations 320 | --budget 60] [--n1 9] [--n2 11] [--json FILE]

The plant is examples/mujoco/cart_pole.xml, integrated by MuJoCo.  Three model files of it:

- "true": the file `ibismc-synth import` writes from the MJCF (examples/mujoco/cart_pole.yaml),
  every figure MuJoCo's own;
- "datasheet": the same with m_cart +30 %, m_pole -20 %, J_pole +25 %, b_x doubled and b_theta
  halved, as a user's first guess might be;
- "identified": the datasheet file after `ibismc-synth identify` on two 10 s MuJoCo logs of the
  pendulum hanging under a chirp of the cart's force (2 N, 0.5 to 5 Hz), read through encoders
  (4096 counts per turn, 2.275e-5 m per count, white noise), the second log held out.

Each is tuned by `ibismc-synth tune --evaluations N --seed 0` on its own scenarios (a budget in gain
sets, so that the same file gives the same gains however loaded the machine is; `--budget B`
tunes within B s of wall time instead, as before), and the tuned
controller (the generated C) runs against MuJoCo's RK4 at 1 kHz from every start at rest of an
n1 x n2 grid of (x0, theta0) in [-1, 1] m x [-1.2, 1.2] rad for 8 s (bench/mujoco_roa.py's
grid, ibismc_sym.analysis.mujoco_roa).  The aim: the identified model's share of settled starts
within 2 points of the true model's, or above it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from identify_data import mujoco_run, write_log  # noqa: E402

from ibismc_sym.analysis.identification import identify  # noqa: E402
from ibismc_sym.analysis.identification.model_text import identified_text  # noqa: E402
from ibismc_sym.analysis.mujoco_roa import region_of_attraction  # noqa: E402
from ibismc_sym.cli import main as cli  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402

XML = ROOT / "examples" / "mujoco" / "cart_pole.xml"
TRUE = ROOT / "examples" / "mujoco" / "cart_pole.yaml"
WRONG = {"m_cart": 1.3, "m_pole": 0.8, "J_pole": 1.25, "b_x": 2.0, "b_theta": 0.5}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=320, help="tune's budget per model, gain sets (default 320)")
    parser.add_argument("--budget", type=float, help="tune's budget per model in wall time, s, instead")
    parser.add_argument("--n1", type=int, default=9)
    parser.add_argument("--n2", type=int, default=11)
    parser.add_argument("--json", default=str(ROOT / "bench" / "identify_mujoco_loop.json"))
    parser.add_argument("-o", "--output", default=str(ROOT / "docs" / "figures" / "identify_mujoco_loop.png"))
    args = parser.parse_args(argv)
    start = time.perf_counter()
    truth = load_model(TRUE)
    limit = ["--budget", f"{args.budget:g}"] if args.budget else ["--evaluations", str(args.evaluations)]
    out: dict = {"budget_s": args.budget, "evaluations": None if args.budget else args.evaluations,
                 "grid": [args.n1, args.n2], "models": {}}
    grids = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        sheet = folder / "datasheet" / "cart_pole.yaml"
        sheet.parent.mkdir()
        sheet.write_text(identified_text(TRUE.read_text(), str(sheet),
                                         {n: truth.parameters[n] * f for n, f in WRONG.items()}, [], {}))
        logs = []
        for i, (amp, seed) in enumerate([(2.0, 1), (1.4, 2)]):
            t, u, sig, _ = mujoco_run(XML, truth, (0.0, 0.0, math.pi, 0.0), 10.0, 1000.0, amp, seed,
                                      {"x": 2e-5, "theta": 5e-4}, {"x": 2.275e-5, "theta": 2 * math.pi / 4096},
                                      f0=0.5, f1=5.0)
            logs.append(write_log(folder / f"log{i}.csv", t, u, sig, "u"))
        result = identify(sheet, logs[:1], list(WRONG), validate=logs[1:])
        ident = folder / "identified" / "cart_pole.yaml"
        ident.parent.mkdir()
        ident.write_text(result.model_text)
        out["identified"] = {p.name: {"value": p.value, "low": p.low, "high": p.high, "true": truth.parameters[p.name],
                                      "datasheet": p.datasheet} for p in result.parameters}
        out["held_out_fit"] = min(f.worst for f in result.validation)
        out["uncertainty"] = dict(result.uncertainty)
        print(f"identified in {result.wall_s:.1f} s, held-out fit {out['held_out_fit']:.2f} %: " + ", ".join(
            f"{p.name} {p.value:.5g} (true {truth.parameters[p.name]:.5g}, datasheet {p.datasheet:.5g})"
            for p in result.parameters))
        # the identified values with the true file's scenarios: what the model changes, apart from the spread
        same = folder / "identified_true_spread" / "cart_pole.yaml"
        same.parent.mkdir()
        same.write_text(identified_text(TRUE.read_text(), str(same), result.values, [], {}))
        p1 = np.linspace(-1.0, 1.0, args.n1)
        p2 = np.linspace(-1.2, 1.2, args.n2)
        for label, path, seed in (("true", TRUE, 0), ("identified", ident, 0), ("datasheet", sheet, 0),
                                  ("true, seed 1", TRUE, 1), ("identified values, true spread", same, 0)):
            tuned = folder / f"tuned_{label.replace(' ', '_').replace(',', '')}"
            status = cli(["tune", str(path), *limit, "--seed", str(seed), "-o", str(tuned), "-q"])
            assert status == 0, f"tune failed for {label}"
            synthesis = synthesize(load_model(tuned / "cart_pole" / "tuned.yaml"))
            maps = region_of_attraction(synthesis, XML, p1, p2, duration=8.0)
            share = float(maps["ibismc"].mean())
            grids[label] = maps["ibismc"]
            record = json.loads((tuned / "cart_pole" / "tune.json").read_text())
            out["models"][label] = {"settled": share, "lqr_settled": float(maps["lqr"].mean()),
                                    "gains": dict(synthesis.model.gains), "tune_evaluations": record["evaluations"],
                                    "tune_wall_s": record["wall_s"]}
            print(f"{label}: tuned, {100 * share:.1f} % of the {maps['ibismc'].size} starts settle in MuJoCo "
                  f"(LQR of the same file {100 * maps['lqr'].mean():.1f} %)")
    gap = 100 * (out["models"]["identified"]["settled"] - out["models"]["true"]["settled"])
    out["identified_minus_true_points"] = gap
    print(f"identified - true: {gap:+.1f} points (aim: at least -2); {time.perf_counter() - start:.0f} s")
    Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    _figure(grids, p1, p2, out, Path(args.output))
    print(f"wrote {args.output}")
    print(f"wrote {args.json}")
    return 0


def _figure(grids: dict, p1: np.ndarray, p2: np.ndarray, out: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    s1, s2 = (p1[1] - p1[0]) / 2, (p2[1] - p2[0]) / 2
    titles = {"true": "the MJCF's figures", "identified": "identified from logs", "datasheet": "the datasheet's"}
    grids = {k: v for k, v in grids.items() if k in titles}
    fig, axes = plt.subplots(1, len(grids), figsize=(3.6 * len(grids), 3.6), sharey=True)
    for ax, (label, grid) in zip(axes, grids.items()):
        ax.imshow(grid, origin="lower", cmap=ListedColormap(["#d9534f", "#5cb85c"]), vmin=0, vmax=1,
                  extent=(p1[0] - s1, p1[-1] + s1, p2[0] - s2, p2[-1] + s2), aspect="auto")
        ax.set_title(f"{titles[label]}: {100 * grid.mean():.0f} % settle", fontsize=10)
        ax.set_xlabel("x(0) [m]")
    axes[0].set_ylabel("theta(0) [rad]")
    fig.suptitle("cart-pole tuned on each model file, run in MuJoCo (RK4, 1 kHz, 8 s)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)


if __name__ == "__main__":
    sys.exit(main())
