"""Cart-pendulum points read by encoders one sample late, each estimator beside LQR: docs/results.md's table.

    .venv/bin/python bench/sensor_table.py [--quick] [EXAMPLE ...]

Each example (default: the robust and quiet cart-pendulum points and the two encoder examples)
is read through the sensor of examples/cart_pendulum_encoders.yaml (4096-count encoders, one
sample of delay) unless it declares its own `sensors` section.  For every estimator it prints one
markdown row: the share of the model's own scenarios that settle, every one of them read through
the sensor (`ibismc-synth tune`'s rule), then from `ibismc-synth robustness` the region of
attraction and the parameter draws that settle, and RMS u from the model's start, IBISMC / LQR
on the same readings.  The first row of each example reads the exact state, for comparison.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ibismc_sym.analysis.robustness import parameter_draws, roa_starts  # noqa: E402
from ibismc_sym.analysis.robustness_tests import estimator_rows  # noqa: E402
from ibismc_sym.analysis.tuning import Evaluator  # noqa: E402
from ibismc_sym.core.symbols import GAIN_NAMES  # noqa: E402
from ibismc_sym.model.loading import load_model_text  # noqa: E402
from ibismc_sym.model.scenarios import Scenarios  # noqa: E402
from ibismc_sym.simulation.batch import BatchEngine  # noqa: E402
from ibismc_sym.simulation.scenario_runs import settle_bands  # noqa: E402
from ibismc_sym.synthesis import conditions  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402

EXAMPLES = ("cart_pendulum_robust", "cart_pendulum_quiet", "cart_pendulum_encoders", "cart_pendulum_dc_motor_encoders")
SENSOR_SOURCE = ROOT / "examples" / "cart_pendulum_encoders.yaml"


def sensors_section(text: str) -> str:
    """The `sensors` section of a model file's text (to the end of the file)."""
    return text[text.index("\nsensors:") + 1:]


def with_sensor(text: str) -> str:
    """The model text read by the encoders: its own section, else the encoder example's (its
    scenario noise dropped: the sensor states its own)."""
    if "\nsensors:" in text:
        return text
    text = re.sub(r"\n  noise:[^\n]*", "", text)
    return text.rstrip("\n") + "\n" + sensors_section(SENSOR_SOURCE.read_text(encoding="utf-8"))


def with_estimator(text: str, kind: str) -> str:
    """The text with the sensors' estimator replaced by `kind` with its defaults (the declared
    one kept as it is)."""
    section = sensors_section(text)
    declared = re.search(r"\n  estimator:.*", section, flags=re.S)
    if declared and f"kind: {kind}" in declared.group(0):
        return text
    head = text[: text.index("\nsensors:") + 1]
    body = section[: declared.start()] if declared else section.rstrip("\n")
    return head + body.rstrip("\n") + f"\n  estimator: {{kind: {kind}}}\n"


def scenario_share(text: str, path: str) -> tuple[float, int]:
    """The share of the model's scenarios its gains settle, and their number."""
    s = synthesize(load_model_text(text, path))
    ev = Evaluator(s, s.model.scenarios or Scenarios())
    return float(ev(np.array([[s.model.gains[n] for n in GAIN_NAMES]])).settled[0]), len(ev.set.runs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("examples", nargs="*", default=list(EXAMPLES))
    ap.add_argument("--quick", action="store_true", help="smaller grids")
    args = ap.parse_args()
    print("| example | estimator | its scenarios settled | region of attraction, IBISMC / LQR "
          "| +-20 % parameters, IBISMC / LQR | RMS u from the start, IBISMC / LQR |")
    print("|---|---|---|---|---|---|")
    for name in args.examples:
        path = ROOT / "examples" / f"{name}.yaml"
        plain = path.read_text(encoding="utf-8")
        text = with_sensor(plain)
        s = synthesize(load_model_text(text, str(path)))
        m = s.model
        _, _, starts = roa_starts(s, args.quick)
        draws, _ = parameter_draws(BatchEngine(s), 40 if args.quick else 200)
        q0 = np.array(conditions.initial_state(s), dtype=float)
        bands = settle_bands(s, m.scenarios or Scenarios())
        rows = estimator_rows(s, starts, draws, q0, bands, None)["rows"]
        for row in rows:
            kind = row["kind"]
            if kind == "exact state":
                exact = re.sub(r"\nsensors:.*", "\n", text, flags=re.S)
                share, n = scenario_share(exact, str(path))
            else:
                share, n = scenario_share(with_estimator(text, kind), str(path))
            if not row["designed"]:
                print(f"| {name} | {kind} | — | not designed: {row['note']} | | |", flush=True)
                continue
            ib, lq = row["ibismc"], row["lqr"]

            def rms(r: dict) -> str:
                v = r["u_rms"]
                text_ = "does not complete" if v is None or not np.isfinite(v) else f"{v:.3g}"
                return text_ + ("" if r["settled"] else " (not settled)")
            print(f"| {name} | {kind} | {100 * share:.0f} % of {n} "
                  f"| {100 * ib['roa_settled_share']:.1f} % / {100 * lq['roa_settled_share']:.1f} % "
                  f"| {100 * ib['mc_settled_share']:.1f} % / {100 * lq['mc_settled_share']:.1f} % "
                  f"| {rms(ib)} / {rms(lq)} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
