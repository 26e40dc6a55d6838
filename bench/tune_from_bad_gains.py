"""`ibismc-synth tune` turns a deliberately bad gain set into one that settles, for each example.

    .venv/bin/python bench/tune_from_bad_gains.py [--budget 240] [--seed 0] [EXAMPLE ...]

For each bundled example: its gains are replaced by a bad set (every kappa divided by 30,
every eta by 100: slow outer loops that do not settle within the run), the model is tuned
with the given budget on its scenarios, and the share of scenarios that settle before and
after, with the wall time, is printed as one table row.  The full 4-minute runs live here,
outside the test suite.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ibismc_sym.analysis.tuning import tune  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.reports.tune_report import write_tuned_yaml  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402

EXAMPLES = ("cart_pendulum", "cart_pendulum_friction", "cart_pendulum_dc_motor", "tora", "tora_friction",
            "ball_and_beam", "ball_and_beam_friction", "inertia_wheel_pendulum", "inertia_wheel_pendulum_friction")


def bad(gains: dict[str, float]) -> dict[str, float]:
    return {k: v / (30.0 if k.startswith("kappa") else 100.0) for k, v in gains.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("examples", nargs="*", default=list(EXAMPLES))
    ap.add_argument("--budget", type=float, default=240.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print("| example | settled before (bad gains) | settled after | worst settling after (s) | wall (s) |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.examples:
            path = ROOT / "examples" / f"{name}.yaml"
            if not path.exists():
                continue
            model = load_model(str(path))
            bad_file = Path(tmp) / f"{name}.yaml"
            write_tuned_yaml(str(path), bad(dict(model.gains)), bad_file)
            synthesis = synthesize(load_model(str(bad_file)))
            r = tune(synthesis, budget_s=args.budget, seed=args.seed)
            print(f"| {name} | {100 * r.before['settled']:.0f} % | {100 * r.after['settled']:.0f} % | "
                  f"{r.after['worst_settle']:.2f} | {r.wall_s:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
