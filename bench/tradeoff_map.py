"""The cart-pendulum's trade-off between robustness, speed and noise, mapped over gain sets.

    .venv/bin/python bench/tradeoff_map.py [--samples 1536] [--seed 0] [-o bench/results]

Gain sets are drawn log-normally (`--spread` decades, 0.2 by default) around the two shipped points
(examples/cart_pendulum.yaml, the paper-speed gains, and examples/cart_pendulum_robust.yaml,
the robust ones) and scored on the robust example's scenario set (starts to 60 deg, +-20 %
parameters, 100 Hz, 0.5 rad/s^2 on theta'' from rest, the noisy sensor) by the batch
engine.  Per gain set: the share of the scenarios other than the noisy one that settle, RMS u
with the noisy sensor, the settling time from the paper's start (x within 2 cm, theta
within 1 deg) and the slowest integral time constant.  Written: `tradeoff.png` (RMS u
against settling time, coloured by the share of the other scenarios that settle) and
`tradeoff.md` with the Pareto front over the three measures and the LQR baseline on the
same scenarios.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ibismc_sym.analysis.tuning import Evaluator, integral_time_constants, scenario_settled  # noqa: E402
from ibismc_sym.core.symbols import GAIN_NAMES  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.simulation.batch import BatchEngine  # noqa: E402
from ibismc_sym.simulation.distributed import run_batch  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402


def pareto(points: np.ndarray) -> np.ndarray:
    """Indices of the rows not dominated in every column (smaller is better)."""
    keep = []
    for i, p in enumerate(points):
        if not np.any(np.all(points <= p, axis=1) & np.any(points < p, axis=1)):
            keep.append(i)
    return np.array(keep, dtype=int)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=1536)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--spread", type=float, default=0.2, help="decades, the log-normal draws' spread")
    ap.add_argument("-o", "--out", default=str(ROOT / "bench" / "results"))
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    robust = synthesize(load_model(str(ROOT / "examples" / "cart_pendulum_robust.yaml")))
    paper = load_model(str(ROOT / "examples" / "cart_pendulum.yaml"))
    ev = Evaluator(robust, robust.model.scenarios)
    kinds = ev.set.kind
    centers = np.log10([[robust.model.gains[n] for n in GAIN_NAMES], [paper.gains[n] for n in GAIN_NAMES]])
    rng = np.random.default_rng(args.seed)
    half = args.samples // 2
    x = np.vstack([centers[0] + rng.normal(0, args.spread, (half, 9)),
                   centers[1] + rng.normal(0, args.spread, (half, 9))])
    gains = np.vstack([10 ** centers, 10 ** x])
    rows = []
    for k in range(0, len(gains), 64):
        g = gains[k:k + 64]
        tau_g = integral_time_constants(robust, g)
        res = run_batch(ev.engine, ev.set.runs.cross(ev.params(g)), ev.bands, None)
        S = len(kinds)
        settled, _ = scenario_settled(res, len(g), S, ev.bands, ev.u_scale, disturbed=kinds == "disturbance")
        other = kinds != "noise"
        rms = res.u_rms.reshape(len(g), S)[:, kinds == "noise"][:, 0]
        ts0 = np.max(np.nan_to_num(res.settling_time.reshape(len(g), S, 4)[:, 0, [0, 2]], nan=np.inf), axis=1)
        ts0 = np.where(settled[:, 0], ts0, np.nan)
        for i in range(len(g)):
            rows.append((settled[i, other].mean(), rms[i], ts0[i], tau_g[i], g[i]))
        print(f"{len(rows)}/{len(gains)} gain sets", flush=True)
    share = np.array([r[0] for r in rows])
    rms = np.array([r[1] for r in rows])
    ts0 = np.array([r[2] for r in rows])
    tau = np.array([r[3] for r in rows])
    full = (share >= 1.0) & np.isfinite(ts0) & np.isfinite(rms)
    lqr = BatchEngine(robust, controller="lqr")
    lq = lqr.run(lqr.own(ev.set.runs), settle_band=ev.bands)
    lq_rms = float(lq.u_rms[kinds == "noise"][0])
    lq_share = float(np.mean(lq.settled[kinds != "noise"]))
    lq_ts0 = float(np.nanmax(lq.settling_time[0, [0, 2]])) if lq.settled[0] else float("nan")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    sc = ax.scatter(ts0, rms, s=np.where(full, 40, 8), c=100 * share, cmap="viridis", vmin=50, vmax=100,
                    edgecolors=np.where(full, "k", "none"), linewidths=0.6)
    fig.colorbar(sc, label="other scenarios settled (%); circled: all of them")
    ax.scatter([ts0[0]], [rms[0]], marker="*", s=160, c="tab:red", label="shipped robust gains")
    ax.scatter([ts0[1]], [rms[1]], marker="P", s=120, c="tab:orange", label="shipped paper-speed gains")
    ax.axhline(lq_rms, color="k", ls="--", lw=1, label=f"LQR, noise: {lq_rms:.1f} N")
    ax.set_xlabel("settling time from the paper's start (s)")
    ax.set_ylabel("RMS u with the noisy sensor (N)")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "tradeoff.png", dpi=120)

    # the front over all three measures: share of the other scenarios settled, settling time
    # from the paper's start, RMS u with the noisy sensor
    cost = np.column_stack([1.0 - share, np.nan_to_num(ts0, nan=np.inf), np.nan_to_num(rms, nan=np.inf)])
    front = pareto(cost)
    front = front[np.lexsort((rms[front], ts0[front], -share[front]))]
    lines = ["# Trade-off map of the cart-pendulum's gains", "",
             f"`.venv/bin/python bench/tradeoff_map.py --samples {args.samples} --seed {args.seed}`: "
             f"{len(rows)} gain sets on the {len(kinds)} scenarios of examples/cart_pendulum_robust.yaml.", "",
             f"- every scenario but the noisy one settles: {int(full.sum())} gain sets "
             f"({100 * full.mean():.1f} %)",
             f"- LQR on the same scenarios: {100 * lq_share:.0f} % of them settle, RMS u with noise {lq_rms:.1f} N, "
             f"settling from the paper's start {lq_ts0:.2f} s",
             f"- shipped robust gains: {100 * share[0]:.0f} %, {rms[0]:.1f} N, {ts0[0]:.2f} s, "
             f"slowest integral mode {tau[0]:.2f} s",
             f"- shipped paper-speed gains: {100 * share[1]:.0f} %, {rms[1]:.1f} N, {ts0[1]:.2f} s", "",
             "Pareto front over the share of the other scenarios that settle, the settling time from the "
             "paper's start and RMS u with the noisy sensor:", "",
             "| other scenarios settled | settling from the paper's start (s) | RMS u, noise (N) "
             "| slowest integral mode (s) | gains |",
             "|---|---|---|---|---|"]
    for i in front:
        g = ", ".join(f"{n} {v:.4g}" for n, v in zip(GAIN_NAMES, rows[i][4]))
        lines.append(f"| {100 * share[i]:.0f} % | {ts0[i]:.2f} | {rms[i]:.1f} | {tau[i]:.2f} | {g} |")
    (out / "tradeoff.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
