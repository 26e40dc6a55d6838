"""The generated C's own atanh (<name>_atanh through log instead of libm's atanh, the default in
double): within a few ulps of the exact value in both precisions, non-finite exactly where atanh
is not finite; and libm's where <NAME>_OWN_ATANH is 0 (the default in single)."""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import mpmath
import numpy as np
import pytest

from ibismc_sym.codegen import write_code

ROOT = Path(__file__).resolve().parents[1]
ULPS = 4  # bound of the error, in units in the last place of the exact value

_rng = np.random.default_rng(5)
FINITE = sorted({0.0, 1e-300, 1e-30, 1e-8, 3e-8, 1e-4, 0.1, 0.3, 0.5, 0.75, 0.9, 0.99, 0.999999, 1.0 - 2.0 ** -24,
                 1.0 - 2.0 ** -52, math.sin(1.2), *_rng.uniform(0.0, 1.0, 200).tolist(),
                 *(10.0 ** _rng.uniform(-12, 0, 100)).tolist()})
SPECIAL = (1.0, 1.5, math.inf, math.nan)  # and their negatives: atanh is +-inf at +-1, NaN beyond


def _ulp(value: float, single: bool) -> float:
    if single:
        return float(np.spacing(np.float32(abs(value)))) if value != 0 else float(np.finfo(np.float32).tiny)
    return math.ulp(value) if value != 0 else math.ulp(0.0)


def _c_literal(x: float) -> str:
    if math.isnan(x):
        return "NAN"
    if math.isinf(x):
        return "INFINITY" if x > 0 else "-INFINITY"
    return x.hex()


@pytest.fixture(scope="module")
def generated(tmp_path_factory, cart_synthesis):
    folder = tmp_path_factory.mktemp("atanh") / "cart_pendulum"
    folder.mkdir()
    write_code(cart_synthesis, folder)
    return folder


@pytest.mark.parametrize("single, own", [(False, None), (True, "1"), (False, "0"), (True, None)],
                         ids=["double", "single-own", "double-libm", "single-libm"])
def test_generated_atanh_is_within_a_few_ulps(generated, single, own, tmp_path):
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        pytest.skip("no C compiler")
    xs = [s * x for x in FINITE for s in (1.0, -1.0)] + [s * x for x in SPECIAL for s in (1.0, -1.0)]
    if single:
        xs = [float(np.float32(x)) for x in xs]
    real = "float" if single else "double"
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include <string.h>\n#include "cart_pendulum.c"\n'
        f"static const double X[] = {{{', '.join(_c_literal(x) for x in xs)}}};\n"
        "int main(void)\n{\n    size_t i;\n    for (i = 0; i < sizeof X / sizeof X[0]; ++i) {\n"
        f"        printf(\"%a\\n\", (double)cart_pendulum_atanh(({real})X[i]));\n    }}\n    return 0;\n}}\n")
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", f"-I{generated}"]
    if single:
        flags.append("-DCART_PENDULUM_SINGLE")
    if own is not None:
        flags.append(f"-DCART_PENDULUM_OWN_ATANH={own}")
    exe = tmp_path / "atanh"
    subprocess.run([cc, *flags, tmp_path / "main.c", "-lm", "-o", exe], check=True)
    got = [float.fromhex(v) for v in subprocess.run([exe], check=True, capture_output=True,
                                                    text=True).stdout.split()]
    assert len(got) == len(xs)
    uses_log = "logf" if single else "log"
    nm = shutil.which("nm")
    if nm:  # which one was compiled in: the own one calls log, libm's calls atanh
        symbols = {line.split()[-1].split("@")[0] for line in
                   subprocess.run([nm, "-u", exe], capture_output=True, text=True).stdout.splitlines() if line.strip()}
        own_expected = (own == "1") if own is not None else not single
        assert (uses_log in symbols) == own_expected, symbols
    mpmath.mp.prec = 200
    worst = 0.0
    for x, y in zip(xs, got):
        if math.isfinite(x) and abs(x) < 1.0:
            exact = float(mpmath.atanh(mpmath.mpf(x)))
            if single:
                exact = float(np.float32(exact))
            assert math.isfinite(y), x
            assert math.copysign(1.0, y) == math.copysign(1.0, x), x  # odd, -0.0 included
            worst = max(worst, abs(y - exact) / _ulp(exact, single))
        else:
            assert not math.isfinite(y), (x, y)  # +-1, beyond 1, +-inf, NaN: never a finite value
    assert worst <= ULPS, worst
