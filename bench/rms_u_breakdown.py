"""Where the cart-pendulum's RMS u with the sensor comes from: docs/comparisons.md, "RMS u, taken apart".

    nice -n 10 .venv/bin/python bench/rms_u_breakdown.py [MODEL.yaml ...] [--phi 0.01 0.001] [--json PATH]

For each gain set (default: examples/cart_pendulum_roa.yaml, examples/cart_pendulum.yaml's own,
examples/cart_pendulum_roa_quiet.yaml,
and LQR with the file's weights), from the model's start and through the batch engine of
bench/comparison_tables.py (the same plant, limit, settling rule and sensor: the report's noisy
positions and the filtered difference, comparison_tables' seed 1):

- the full state against the sensor, and the sensor without its noise (the filtered
  difference's lag alone);
- the windows: the whole run, the second half (the table's figure), and the last half of a
  run twice as long (after settling); with the start at rest at the origin, the noise alone;
- with the model's disturbance and without it (the `simulation.disturbance` line removed);
- sign switching against tanh with the boundary layers given by --phi (the IBISMC only);
- the law's linearized gain from the position noise to u at rest (the `--low-noise`
  measure, ibismc_sym.analysis.tuning.noise) beside LQR's;
- u's spectrum through the sensor over the second half (scipy's Welch estimate from
  `simulate`'s trace): the share of its power above 10 Hz and above 100 Hz, its peak frequency,
  and the peak |u| of that window.

Writes --json (default bench/rms_u_breakdown.json) and prints a markdown table.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.signal import welch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ibismc_sym import controllers  # noqa: E402
from ibismc_sym.analysis.robustness import noise_sensor, position_noise  # noqa: E402
from ibismc_sym.analysis.tuning.noise import lqr_noise_gain, noise_gains  # noqa: E402
from ibismc_sym.core.outputs import write_json  # noqa: E402
from ibismc_sym.core.symbols import GAIN_NAMES  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.simulation.batch import BatchEngine  # noqa: E402
from ibismc_sym.simulation.closed_loop import simulate  # noqa: E402
from ibismc_sym.simulation.scenario_runs import settle_bands  # noqa: E402
from ibismc_sym.synthesis import conditions  # noqa: E402
from ibismc_sym.synthesis.stages import Synthesis, synthesize  # noqa: E402

MODELS = ("examples/cart_pendulum_roa.yaml", "examples/cart_pendulum.yaml", "examples/cart_pendulum_roa_quiet.yaml")
SEED = 1  # comparison_tables' sensor seed


def variant_text(text: str, disturbance: bool = True, switching: str | None = None, phi: float | None = None) -> str:
    """The model file's text without its `simulation.disturbance` line, or with another switching.

    Parameters
    ----------
    text : str
        The model file.
    disturbance : bool, optional
        Keep the model's disturbance.
    switching : str, optional
        "tanh" or "sat" with `phi` in place of the file's `switching: sign`.
    phi : float, optional
        The boundary layer.

    Returns
    -------
    str
    """
    out = text
    if not disturbance:
        out, n = re.subn(r"(?m)^  disturbance:.*\n", "", out)
        assert n == 1, "the file has no simulation.disturbance line"
    if switching is not None:
        out, n = re.subn(r"(?m)^  switching: sign\b.*$", f"  switching: {switching}\n  boundary_layer: {phi!r}", out)
        assert n == 1, "the file has no `switching: sign` line"
    return out


def synth(path: Path, **kw) -> Synthesis:
    """The synthesis of a variant of the model file (`variant_text`)."""
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / path.name
        p.write_text(variant_text(path.read_text(encoding="utf-8"), **kw), encoding="utf-8")
        return synthesize(load_model(str(p)))


def rms_rows(s: Synthesis, controller: str = "ibismc") -> dict:
    """RMS u of one controller on one synthesis: full state, sensor, sensor without noise; windows."""
    eng = BatchEngine(s, controller=controller) if controller != "ibismc" else BatchEngine(s)
    bands = settle_bands(s, s.model.scenarios)
    q0 = np.array(conditions.initial_state(s), dtype=float)
    std = eng.sensing.noise_for(noise_sensor(s))
    T = float(s.model.simulation.duration)
    reads = {"full state": {"sensed": False}, "sensor": {"sensed": True, "noise_std": std, "seed": SEED},
             "sensor without noise": {"sensed": True, "noise_std": np.zeros_like(std), "seed": SEED}}
    out: dict = {}
    for label, kw in reads.items():
        row: dict = {}
        for window, (dur, after, start) in {"whole run": (T, 0.0, q0), "second half": (T, T / 2, q0),
                                            "settled (last half of 2T)": (2 * T, T, q0),
                                            "at rest from the origin": (T, T / 2, np.zeros(4))}.items():
            res = eng.run(eng.runs(q0=start, duration=dur, **kw), settle_band=bands, rms_after=after)
            row[window] = {"u_rms": float(res.u_rms[0]), "settled": bool(res.settled[0]),
                           "u_peak": float(res.u_peak[0])}
        out[label] = row
    return out


def spectrum(s: Synthesis, controller: str = "ibismc") -> dict:
    """u's spectrum through the sensor over the run's second half: power shares, peak frequency and |u|."""
    ctrl = (controllers.make_controller(s, "c") if controller == "ibismc"
            else controllers.make_controller(s, "c", kind=controller))
    res = simulate(s, ctrl, sensed=True, noise=noise_sensor(s), seed=SEED)
    h = float(s.model.simulation.controller_period)
    t, u = np.asarray(res.t), np.asarray(res.u, dtype=float).ravel()
    w = u[t >= t[-1] / 2]
    f, p = welch(w - w.mean(), fs=1.0 / h, nperseg=min(len(w), 1024))
    total = float(np.trapezoid(p, f)) or 1.0
    return {"u_rms": float(np.sqrt(np.mean(w ** 2))), "u_mean": float(w.mean()), "u_std": float(w.std()),
            "peak_abs_u": float(np.max(np.abs(w))),
            "share_above_10_hz": float(np.trapezoid(p[f >= 10], f[f >= 10]) / total),
            "share_above_100_hz": float(np.trapezoid(p[f >= 100], f[f >= 100]) / total),
            "peak_hz": float(f[np.argmax(p)])}


def gains_of(s: Synthesis) -> np.ndarray:
    """The model file's gains, (1, 9) in GAIN_NAMES order."""
    return np.array([[float(s.model.gains.get(n, 0.0)) for n in GAIN_NAMES]])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="*", default=list(MODELS))
    ap.add_argument("--phi", nargs="*", type=float, default=[0.01, 0.001], help="tanh boundary layers to try")
    ap.add_argument("--json", default=str(ROOT / "bench" / "rms_u_breakdown.json"))
    args = ap.parse_args(argv)
    results: dict = {"seed": SEED, "controllers": {}}
    lqr_done = False
    for name in args.models:
        path = ROOT / name
        for dist in (True, False):
            tag = "" if dist else ", no disturbance"
            s = synth(path, disturbance=dist)
            std = position_noise(s)
            entry = {"model": name, "disturbance": dist, "switching": "sign", "rms": rms_rows(s),
                     "noise_gain": float(noise_gains(s, gains_of(s), std)[0])}
            if dist:
                entry["spectrum"] = spectrum(s)
            results["controllers"][f"{path.stem}{tag}"] = entry
            print(f"{path.stem}{tag}: {entry['rms']['sensor']['second half']}", flush=True)
            if not lqr_done or not dist:
                lqr = {"model": name, "disturbance": dist, "rms": rms_rows(s, "lqr"),
                       "noise_gain": lqr_noise_gain(s, std)}
                if dist:
                    lqr["spectrum"] = spectrum(s, "lqr")
                results["controllers"][f"LQR{tag}"] = lqr
            for phi in args.phi if dist else ():
                st = synth(path, switching="tanh", phi=phi)
                results["controllers"][f"{path.stem}, tanh phi {phi:g}"] = {
                    "model": name, "disturbance": True, "switching": f"tanh {phi:g}", "rms": rms_rows(st),
                    "spectrum": spectrum(st)}
                print(f"{path.stem}, tanh {phi:g}: {results['controllers'][f'{path.stem}, tanh phi {phi:g}']['rms']['sensor']['second half']}", flush=True)  # noqa: E501
        lqr_done = True
    write_json(args.json, results)
    print(markdown(results))
    return 0


def markdown(results: dict) -> str:
    """The table of docs/comparisons.md from `main`'s results.

    Parameters
    ----------
    results : dict

    Returns
    -------
    str
    """
    cols = [("full state", "second half"), ("sensor", "whole run"), ("sensor", "second half"),
            ("sensor", "settled (last half of 2T)"), ("sensor", "at rest from the origin"),
            ("sensor without noise", "second half")]
    head = ("| gains | " + " | ".join(f"{r}, {w}" for r, w in cols) + " | noise gain at rest | "
            "u through the sensor, second half: power above 10 Hz / 100 Hz, peak |u| |")
    lines = [head, "|---" * (len(cols) + 3) + "|"]
    for key, e in results["controllers"].items():
        cells = []
        for r, w in cols:
            c = e["rms"][r][w]
            cells.append(f"{c['u_rms']:.3g}" + ("" if c["settled"] else " (n.s.)"))
        ng = f"{e['noise_gain']:.3g}" if "noise_gain" in e else "—"
        sp = e.get("spectrum")
        spec = (f"{100 * sp['share_above_10_hz']:.0f} % / {100 * sp['share_above_100_hz']:.0f} %, "
                f"{sp['peak_abs_u']:.3g}") if sp else "—"
        lines.append(f"| {key} | " + " | ".join(cells) + f" | {ng} | {spec} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
