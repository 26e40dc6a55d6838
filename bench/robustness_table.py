"""Robustness of every bundled example's shipped gains beside LQR: docs/results.md's table.

    .venv/bin/python bench/robustness_table.py [--quick] [EXAMPLE ...]

For each example, `ibismc-synth robustness` (ibismc_sym.analysis.robustness_tests, then
ibismc_sym.reports.robustness_report) is run into a temporary folder, and one markdown row is
printed from its robustness.json: the share of the region-of-attraction grid that settles,
the share of the parameter draws that settle, the slowest controller rate that settles, and
RMS u with the noisy sensor, each for the IBISMC and for the LQR baseline, with the share of
the model's own tuning scenarios that settle with the shipped gains.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ibismc_sym.analysis.robustness import slowest_settling_rate  # noqa: E402
from ibismc_sym.analysis.robustness_tests import robustness_tests  # noqa: E402
from ibismc_sym.analysis.tuning import Evaluator  # noqa: E402
from ibismc_sym.core.symbols import GAIN_NAMES  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.model.scenarios import Scenarios  # noqa: E402
from ibismc_sym.reports.robustness_report import write_robustness_report  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402

EXAMPLES = ("cart_pendulum", "cart_pendulum_robust", "cart_pendulum_quiet", "cart_pendulum_friction",
            "cart_pendulum_dc_motor", "tora", "tora_friction", "ball_and_beam", "ball_and_beam_friction",
            "inertia_wheel_pendulum", "inertia_wheel_pendulum_friction")


def slowest(rates: list[float], settled: list[bool]) -> str:
    """`slowest_settling_rate` as the table prints it."""
    rate = slowest_settling_rate(rates, settled)
    return "none" if rate is None else f"{rate:g} Hz"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("examples", nargs="*", default=list(EXAMPLES))
    ap.add_argument("--quick", action="store_true", help="smaller grids")
    args = ap.parse_args()
    print("| example | its scenarios settled | region of attraction, IBISMC / LQR | +-20 % parameters, IBISMC / LQR "
          "| slowest rate, IBISMC / LQR | noise: RMS u, IBISMC / LQR |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.examples:
            path = ROOT / "examples" / f"{name}.yaml"
            if not path.exists():
                continue
            s = synthesize(load_model(str(path)))
            write_robustness_report(s, robustness_tests(s, quick=args.quick), Path(tmp) / name)
            d = json.loads((Path(tmp) / name / "robustness.json").read_text())["tests"]
            ev = Evaluator(s, getattr(s.model, "scenarios", None) or Scenarios())
            share = float(ev(np.array([[s.model.gains[n] for n in GAIN_NAMES]])).settled[0])
            roa, mc, rates, noise = d["region_of_attraction"], d["parameter_error"], d["rates"], d.get("noise")
            def rms(c: str) -> str:
                v = noise[c]["u_rms"]
                if v is None or not np.isfinite(v):
                    return "does not complete"
                return f"{v:.3g}" + ("" if noise[c]["settled"] else " (not settled)")
            noise_text = f"{rms('ibismc')} / {rms('lqr')}" if noise else "—"
            print(f"| {name} | {100 * share:.0f} % of {len(ev.set.runs)} "
                  f"| {100 * roa['ibismc_settled_share']:.1f} % / {100 * roa['lqr_settled_share']:.1f} % "
                  f"| {100 * mc['ibismc_settled_share']:.1f} % / {100 * mc['lqr_settled_share']:.1f} % "
                  f"| {slowest(rates['rates_hz'], rates['ibismc_settled'])} / "
                  f"{slowest(rates['rates_hz'], rates['lqr_settled'])} | {noise_text} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
