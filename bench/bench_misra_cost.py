"""What MISRA C:2012 cost the generated C: operations, time and M4F instructions against the code before.

    .venv/bin/python bench/bench_misra_cost.py [--baseline REF] [--examples a,b,...] [--rounds N] [--no-m4f]

The same model's C generated twice in the same run, by this checkout and by the checkout REF
(default `main`: the code before this branch's change; a git worktree of it is made in a temporary
folder), then:

1. operations: the law's operation count after CSE that each .c states, and the arithmetic operators
   (+ - * /) of each <name>.c outside comments;
2. time: both steps in one process (the old one's names renamed), in double and in single precision
   at -O2, over the same 1024 states near the operating point, each round timing new then old (then
   old then new), the thread's CPU clock, the best round of each kept; the ratio new/old is the
   median over 5 processes;
3. M4F instructions: both through the firmware pipeline of this checkout (arm-none-eabi-gcc -O2,
   QEMU -icount): the median instructions of `<name>_step` over the model's closed loop.

Prints one row per example and precision and the largest ratio; --json writes them.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TIMING = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "NEW.h"
#include "OLD.h"
#define NPTS 1024
typedef NEW_real real;
static real Q[NPTS][4], CHI[NPTS][3], Z[NPTS], REF[NPTS][5];
static volatile double sink;
static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}
#define RUN(P, PARAMS) do { P##_state s; P##_output out; long i, r; \
    for (r = 0; r < 4; ++r) for (i = 0; i < NPTS; ++i) { \
        s.chi[0] = CHI[i][0]; s.chi[1] = CHI[i][1]; s.chi[2] = CHI[i][2]; s.z = Z[i]; \
        P##_step(&s, &PARAMS, Q[i], REF[i], (real)1e-3, &out); sink += (double)out.u; } } while (0)
int main(int argc, char **argv)
{
    int rounds = argc > 1 ? atoi(argv[1]) : 200, k, i;
    double best_new = 1e30, best_old = 1e30, t;
    NEW_params pn;
    OLD_params po;
    srand(1);
    NEW_default_params(&pn);
    OLD_default_params(&po);
    for (i = 0; i < NPTS; ++i) {
        for (k = 0; k < 4; ++k) Q[i][k] = (real)(0.05 * (rand() / (double)RAND_MAX - 0.5));
        for (k = 0; k < 3; ++k) CHI[i][k] = (real)(0.01 * (rand() / (double)RAND_MAX - 0.5));
        Z[i] = (real)(0.01 * (rand() / (double)RAND_MAX - 0.5));
        for (k = 0; k < 5; ++k) REF[i][k] = (real)(0.01 * (rand() / (double)RAND_MAX - 0.5));
    }
    for (k = 0; k < rounds; ++k) {
        if (k % 2 == 0) {
            t = now(); RUN(NEW, pn); t = now() - t; if (t < best_new) best_new = t;
            t = now(); RUN(OLD, po); t = now() - t; if (t < best_old) best_old = t;
        } else {
            t = now(); RUN(OLD, po); t = now() - t; if (t < best_old) best_old = t;
            t = now(); RUN(NEW, pn); t = now() - t; if (t < best_new) best_new = t;
        }
    }
    printf("%.6g %.6g\n", best_new * 1e9 / (4 * NPTS), best_old * 1e9 / (4 * NPTS));
    return 0;
}
"""

GENERATE = """
import sys
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from ibismc_sym.codegen import render_all
from ibismc_sym.model.loading import load_model
from ibismc_sym.synthesis.stages import synthesize
out = Path(sys.argv[2])
for model in sys.argv[3:]:
    files = render_all(synthesize(load_model(model)), casadi=False)
    folder = out / Path(model).stem
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        (folder / name).write_bytes(data)
"""


def _generate(checkout: Path, out: Path, models: list[Path]) -> None:
    subprocess.run([sys.executable, "-c", GENERATE, str(checkout), str(out), *map(str, models)], check=True,
                   cwd=checkout)


def _baseline(ref: str, where: Path) -> Path:
    """A worktree of `ref` whose package finds its own templates."""
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(where), ref], check=True)
    link = where / "ibismc_sym" / "templates"
    if not link.exists():  # the package maps templates/ to ibismc_sym.templates; an editable install would
        link.symlink_to(where / "templates")  # otherwise find this checkout's
    return where


def _renamed(src: Path, dst: Path, name: str) -> None:
    """The old C with every name of the controller suffixed _old, so both link into one program."""
    dst.mkdir(parents=True, exist_ok=True)
    for f in (f"{name}.c", f"{name}.h"):
        text = (src / f).read_text().replace(name.upper(), f"{name.upper()}_OLD").replace(name, f"{name}_old")
        (dst / f.replace(name, f"{name}_old")).write_text(text)


def _ops(c_file: Path) -> tuple[int, int]:
    text = c_file.read_text()
    stated = int(re.search(r"(\d+) operations after CSE", text).group(1))
    code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    code = code.replace("->", "")
    return stated, len(re.findall(r"(?<![+\-*/=<>!&|])[+\-*/](?![+\-*/=>])", code))


def _time(new: Path, old: Path, name: str, single: bool, cc: str, rounds: int, work: Path) -> tuple[float, float]:
    main = TIMING.replace("NEW", name).replace("OLD", f"{name}_old")
    (work / "timing.c").write_text(main.replace(f"{name}_old_real", f"{name}_old_real"))
    exe = work / f"timing_{name}_{'single' if single else 'double'}"
    flags = ["-O2", "-std=c99", f"-I{new}", f"-I{old}"]
    if single:
        flags += [f"-D{name.upper()}_SINGLE", f"-D{name.upper()}_OLD_SINGLE"]
    subprocess.run([cc, *flags, str(work / "timing.c"), str(new / f"{name}.c"), str(old / f"{name}_old.c"), "-lm",
                    "-o", str(exe)], check=True)
    ratios, pairs = [], []
    for _ in range(5):
        a, b = map(float, subprocess.run([str(exe), str(rounds)], capture_output=True, text=True,
                                         check=True).stdout.split())
        ratios.append(a / b)
        pairs.append((a, b))
    best = min(pairs)
    return statistics.median(ratios), best[1]


def _m4f(models: list[Path], folders: dict[str, Path]) -> dict[str, float]:
    """Median instructions of the step over each model's closed loop on QEMU, for the C in each folder."""
    from ibismc_sym.model.loading import load_model
    from ibismc_sym.synthesis.stages import synthesize
    from ibismc_sym.targets.firmware.building import build
    from ibismc_sym.targets.firmware.measurements import _instructions
    from ibismc_sym.targets.firmware.project import write_project
    from ibismc_sym.targets.firmware.runs import ICOUNT_SHIFT, run_qemu
    out = {}
    for model in models:
        synthesis = synthesize(load_model(str(model)))
        for tag, base in folders.items():
            folder = base / model.stem
            write_project(synthesis, folder)
            run = run_qemu(build(folder, synthesis.model.name).image)
            n = len(run.ticks) - (1 if run.code == 2 else 0)
            out[f"{model.stem} {tag}"] = float(statistics.median(_instructions(run.ticks[:n].astype(float),
                                                                               ICOUNT_SHIFT)))
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", default="main", help="the git ref of the code before (default main)")
    ap.add_argument("--examples", default="cart_pendulum,cart_pendulum_friction,tora,ball_and_beam,"
                                          "inertia_wheel_pendulum,cart_pendulum_dc_motor")
    ap.add_argument("--rounds", type=int, default=200)
    ap.add_argument("--no-m4f", action="store_true", help="skip the Cortex-M4F instruction counts")
    ap.add_argument("--cc", default=os.environ.get("CC", "cc"))
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    models = [ROOT / "examples" / f"{e}.yaml" for e in args.examples.split(",")]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        base = _baseline(args.baseline, tmp_path / "baseline")
        try:
            _generate(ROOT, tmp_path / "new", models)
            _generate(base, tmp_path / "old", models)
            for model in models:
                new, old = tmp_path / "new" / model.stem, tmp_path / "old" / model.stem
                name = next(p.stem for p in new.glob("*.h") if not p.stem.endswith("_estimator"))
                _renamed(old, tmp_path / "renamed" / model.stem, name)
                (ops_new, tok_new), (ops_old, tok_old) = _ops(new / f"{name}.c"), _ops(old / f"{name}.c")
                for single in (False, True):
                    ratio, ns_old = _time(new, tmp_path / "renamed" / model.stem, name, single, args.cc,
                                          args.rounds, tmp_path)
                    rows.append({"example": model.stem, "precision": "single" if single else "double",
                                 "cse_ops_new": ops_new, "cse_ops_old": ops_old, "operators_new": tok_new,
                                 "operators_old": tok_old, "time_ratio": ratio, "old_ns": ns_old})
            m4f = {} if args.no_m4f or shutil.which("arm-none-eabi-gcc") is None else _m4f(
                models, {"new": tmp_path / "new", "old": tmp_path / "old"})
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)], check=False)
    print(f"{'example':28} {'prec':6} {'CSE ops new/old':>16} {'C operators new/old':>20} {'time new/old':>13} "
          f"{'M4F instr new/old':>18}")
    for r in rows:
        m_new, m_old = m4f.get(f"{r['example']} new"), m4f.get(f"{r['example']} old")
        r["m4f_new"], r["m4f_old"] = m_new, m_old
        m4 = f"{m_new:.0f}/{m_old:.0f}" if m_new and m_old and r["precision"] == "single" else ""
        print(f"{r['example']:28} {r['precision']:6} {r['cse_ops_new']:>7}/{r['cse_ops_old']:<8} "
              f"{r['operators_new']:>9}/{r['operators_old']:<10} {r['time_ratio']:>13.3f} {m4:>18}")
    worst = max(r["time_ratio"] for r in rows)
    ops = max(r["cse_ops_new"] / r["cse_ops_old"] for r in rows)
    m4_ratio = max((r["m4f_new"] / r["m4f_old"] for r in rows if r["m4f_new"] and r["m4f_old"]), default=float("nan"))
    print(f"largest ratios new/old: CSE operations {ops:.3f}, time {worst:.3f}, M4F instructions {m4_ratio:.3f}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
