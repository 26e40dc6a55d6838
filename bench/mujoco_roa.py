"""The imported cart-pole's IBISMC beside LQR in MuJoCo: docs/workflows.md's region-of-attraction figure.

    .venv/bin/python bench/mujoco_roa.py [MODEL.yaml] [MODEL.xml] [--n N] [--duration S] [-o PNG]

MODEL.yaml (default examples/mujoco/cart_pole_tuned.yaml, `ibismc-synth tune`'s output for the
file `ibismc-synth import examples/mujoco/cart_pole.xml` writes) is synthesized, and its
generated controller runs against MuJoCo's own RK4 integration of MODEL.xml at 1 kHz from every
start of an N x N grid of (p1_0, p2_0) at rest (ibismc_sym.simulation.mujoco); so does the LQR
baseline's generated code.  A start is settled when the state stays in the scenarios' default
bands for the last second.  Prints the share each settles and writes the two maps side by side
(default docs/figures/mujoco_cart_pole_roa.png).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from ibismc_sym.analysis.mujoco_roa import region_of_attraction  # noqa: E402
from ibismc_sym.model.loading import load_model  # noqa: E402
from ibismc_sym.synthesis.stages import synthesize  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", nargs="?", default=str(ROOT / "examples" / "mujoco" / "cart_pole_tuned.yaml"))
    parser.add_argument("mjcf", nargs="?", default=str(ROOT / "examples" / "mujoco" / "cart_pole.xml"))
    parser.add_argument("--n", type=int, default=7, help="grid points per axis (default 7)")
    parser.add_argument("--p1", type=float, default=1.0, help="p1_0 in [-P1, P1] (default 1 m)")
    parser.add_argument("--p2", type=float, default=1.2, help="p2_0 in [-P2, P2] (default 1.2 rad)")
    parser.add_argument("--duration", type=float, default=8.0, help="seconds per run (default 8)")
    parser.add_argument("--backend", default="auto")
    parser.add_argument("-o", "--output", default=str(ROOT / "docs" / "figures" / "mujoco_cart_pole_roa.png"))
    args = parser.parse_args(argv)
    start = time.perf_counter()
    synthesis = synthesize(load_model(args.model))
    p1 = np.linspace(-args.p1, args.p1, args.n)
    p2 = np.linspace(-args.p2, args.p2, args.n)
    maps = region_of_attraction(synthesis, args.mjcf, p1, p2, duration=args.duration, backend=args.backend)
    m = synthesis.model
    for name, grid in maps.items():
        print(f"{name}: {100 * grid.mean():.1f} % of {grid.size} starts settle in MuJoCo")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    fig, axes = plt.subplots(1, 2, figsize=(9, 4), sharey=True)
    step1, step2 = (p1[1] - p1[0]) / 2, (p2[1] - p2[0]) / 2
    for ax, (name, grid) in zip(axes, maps.items()):
        ax.imshow(grid, origin="lower", cmap=ListedColormap(["#d9534f", "#5cb85c"]), vmin=0, vmax=1,
                  extent=(p1[0] - step1, p1[-1] + step1, p2[0] - step2, p2[-1] + step2), aspect="auto")
        title = "IBISMC" if name == "ibismc" else "LQR"
        ax.set_title(f"{title} in MuJoCo: {100 * grid.mean():.0f} % settle")
        ax.set_xlabel(f"{m.unactuated.name}(0)")
    axes[0].set_ylabel(f"{m.actuated.name}(0) (rad)")
    fig.suptitle(f"{m.name}: starts at rest that settle, MuJoCo RK4 at 1 kHz, {args.duration:g} s runs", fontsize=10)
    fig.tight_layout()
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.output, dpi=100)
    print(f"wrote {args.output} ({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
