"""The closed loop's linearization and its constant-disturbance offsets for one model (a measurement, not a benchmark).

    .venv/bin/python bench/linearize.py examples/cart_pendulum.yaml --disturbance 0.5 --channel actuated

prints the IBISMC's and the LQR's eigenvalues, slowest time constant and smallest damping ratio,
the steady state under the constant disturbance (offsets of p1, p2, e1 and the structural floor),
and e1 = x1 - r and p1 - r of a simulation from rest at the given times.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ibismc_sym.analysis import linearization as L  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402


def _modes(lin: L.Linearization) -> str:
    return ", ".join(f"{lam.real:.3g}" + (f"{lam.imag:+.3g}i" if lam.imag else "") for lam in lin.eigenvalues)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("model")
    ap.add_argument("--disturbance", type=float, default=0.5)
    ap.add_argument("--channel", choices=L.CHANNELS, default="actuated")
    ap.add_argument("--times", type=float, nargs="+", default=[5.0, 10.0, 30.0])
    ap.add_argument("--backend", default="c")
    args = ap.parse_args()
    s = synthesize(load_model(args.model))
    duration = s.model.simulation.duration
    for lin in (L.closed_loop_linearization(s, check=True), L.lqr_linearization(s, check=True)):
        print(f"{lin.controller}: eigenvalues (1/s) {_modes(lin)}")
        print(f"  slowest time constant {lin.slowest_time_constant:.4g} s (mostly {lin.slowest_mode()[1]}), "
              f"smallest damping ratio {lin.smallest_damping_ratio:.3g}, check {lin.check_error:.1e}")
        warning = L.slowest_mode_warning(lin, duration)
        if warning:
            print(f"  warning: {warning}")
    print(f"constant d = {args.disturbance:g} on the {args.channel} channel:")
    for ctrl in L.CONTROLLERS:
        ss = L.disturbance_steady_state(s, args.disturbance, args.channel, ctrl)
        r = L.disturbance_response(s, args.disturbance, args.channel, ctrl, times=args.times, backend=args.backend)
        print(f"  {ss.controller}: steady state p1 - r = {ss.offset_p1:.4g}, p2 = {ss.offset_p2:.4g}, "
              f"e1 = {ss.e1:.3g}, structural floor G(p2*) - G(0) = {ss.structural_floor:.4g} ({ss.regime})")
        for t, e1, p1 in zip(r.times, r.e1, r.offset_p1):
            print(f"    t = {t:g} s: e1 = {e1:.4g}, p1 - r = {p1:.4g}")
        if r.status != "ok":
            print(f"    run: {r.message}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
