"""The sample rate down to which the certificate carries, for every bundled example (docs/results.md).

    .venv/bin/python bench/sample_rate.py [MODEL.yaml ...] [--no-nonlinear]

For each model (default: examples/*.yaml and the MuJoCo imports, examples/mujoco/*.yaml): the longest
controller period for which the sampled loop at rest is stable, the IBISMC's and the LQR's with the
model file's weights (ibismc_sym.analysis.linearization.sampled_dict); 1 - the spectral radius at
1 kHz and at 100 Hz; the share of the grid near rest where the certificate's V, decreasing in
continuous time, also decreases over one sampled step at 1 kHz and at 100 Hz; and, unless
--no-nonlinear, the nonlinear sampled loop (the batch engine, C where a compiler works; nominal plant, full
state) from a small tilt at 0.9 and 1.1 times each controller's longest period: "decays / grows"
where it behaves as the bisection says;
"bounded (chatter)" where the coordinates come back within the start and the velocities stay in a
band (sign switching's chattering, which the linearization leaves out).
Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ibismc_sym.analysis.linearization.sampled_decrease import sampled_decrease  # noqa: E402
from ibismc_sym.analysis.linearization.summary import sampled_dict  # noqa: E402
from ibismc_sym.controllers import make_controller  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.simulation.batch import BatchEngine  # noqa: E402
from ibismc_sym.simulation.mujoco import MujocoPlant, run_in_mujoco  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402

START = 1e-3  # the tilt of p2 (in its unit) the nonlinear check starts from
MAX_STEPS = 1_000_000  # longer nonlinear checks are left out


def _nonlinear(s, T: float, controller: str) -> str:
    """'decays / grows' of the nonlinear sampled loop at 0.9 T and 1.1 T from a small tilt (nominal plant,
    full state: no disturbance, no sensor)."""
    duration = float(s.model.simulation.duration)
    if duration / T > MAX_STEPS:
        return f"— (over {MAX_STEPS} steps)"
    engine = BatchEngine(s, "auto", controller=controller, with_disturbance=False)
    q0 = np.zeros((2, 4))
    q0[:, 2] = START
    got = engine.run(engine.runs(q0=q0, period=[0.9 * T, 1.1 * T], duration=duration, sensed=False),
                     settle_band=np.ones(4), rms_after=0.5 * duration)
    end = np.abs(got.q_final[0])
    if got.outcome[0] != 0 or np.max(end) > 10 * START:
        below = "grows"
    elif np.max(end) < 0.1 * START:
        below = "decays"
    else:  # the coordinates back within their start, the velocities in a band: sign switching's chatter
        below = "bounded (chatter)" if max(end[0], end[2]) < START else "does not decay"
    above = "grows" if got.outcome[1] != 0 or np.max(np.abs(got.q_final[1])) > 10 * START else "does not grow"
    return f"{below} / {above}"


def _mujoco(s, mjcf: Path, T: float, controller: str) -> str:
    """The same check in MuJoCo's own integration of the MJCF (its timestep the period, RK4)."""
    m = s.model
    words = []
    for factor in (0.9, 1.1):
        plant = MujocoPlant(mjcf, m.unactuated.name, m.actuated.name, None, factor * T)
        ctrl = make_controller(s, "python", kind=controller) if controller != "ibismc" else make_controller(s, "python")
        run = run_in_mujoco(plant, ctrl, (0.0, 0.0, START, 0.0), float(m.simulation.duration))
        end = max(abs(v) for v in run.final)
        stopped = run.steps < int(round(float(m.simulation.duration) / (factor * T)))  # left: |p2| > 10, not finite
        words.append("grows" if stopped or end > 10 * START
                     else "decays" if end < 0.1 * START else "bounded (chatter)")
    return " / ".join(words)


def _row(path: Path, nonlinear: bool) -> str:
    s = synthesize(load_model(str(path)))
    d = sampled_dict(s)
    if "error" in d:
        return f"| {path.relative_to(ROOT)} | {d['error']} |"
    ib, lq = d["ibismc"], d["lqr"]
    share = [sampled_decrease(s, T)["sampled_share"] for T in (1e-3, 1e-2)]
    checks = [_nonlinear(s, x["largest_stable_period_s"], c) if nonlinear and x.get("largest_stable_period_s") else ""
              for x, c in ((ib, "ibismc"), (lq, "lqr"))]
    mjcf = path.with_suffix(".xml")
    if nonlinear and mjcf.exists():  # an import: the check in MuJoCo's own integration as well
        checks = [f"{c}; in MuJoCo: {_mujoco(s, mjcf, x['largest_stable_period_s'], k)}" if c else c
                  for c, x, k in zip(checks, (ib, lq), ("ibismc", "lqr"))]

    def period(x):
        return "—" if not x.get("largest_stable_period_s") else \
            f"{x['largest_stable_period_s']:.4g} s ({x['rate_hz']:.3g} Hz)"
    margins = " | ".join(f"{ib['margin'].get(k, float('nan')):.2g} / {lq.get('margin', {}).get(k, float('nan')):.2g}"
                         for k in ("1000 Hz", "100 Hz"))
    shares = " | ".join("—" if v is None else f"{100 * v:.0f} %" for v in share)
    return (f"| {path.relative_to(ROOT)} | {d['model_period_s']:g} s | {period(ib)} | {period(lq)} | {margins} | "
            f"{shares} | {' | '.join(checks)} |")


def main(argv: list[str] | None = None) -> int:
    """Print the table.

    Parameters
    ----------
    argv : list of str, optional
        The command line (sys.argv[1:] when None).

    Returns
    -------
    int
        0.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="*", type=Path)
    ap.add_argument("--no-nonlinear", action="store_true")
    args = ap.parse_args(argv)
    models = args.models or [*sorted((ROOT / "examples").glob("*.yaml")),
                             *sorted((ROOT / "examples" / "mujoco").glob("*.yaml"))]
    print("| model | model's period | IBISMC: longest stable period | LQR: longest stable period "
          "| 1 - radius at 1 kHz (IBISMC / LQR) | at 100 Hz | V decreases at 1 kHz | at 100 Hz "
          "| IBISMC nonlinear at 0.9 / 1.1 x | LQR nonlinear at 0.9 / 1.1 x |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for path in models:
        print(_row(path.resolve(), not args.no_nonlinear), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
