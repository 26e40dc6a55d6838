"""The committed example output is what every machine writes: byte for byte, whatever its BLAS.

`make demo` is run twice as a user would run it, each time with the numerical libraries of
another machine imitated in this one: OpenBLAS's kernels for another CPU and another thread
count (OPENBLAS_CORETYPE, OPENBLAS_NUM_THREADS: numpy's and scipy's bundled OpenBLAS read
both), numpy's SIMD loops without AVX-512 (NPY_DISABLE_CPU_FEATURES, where this CPU has it),
and glibc's libm without its AVX2/FMA variants (GLIBC_TUNABLES).  Each output must equal the
committed generated/ folder, timings.json aside, and the run must leave its temporary folder
empty (compiled code is kept in the content-addressed cache, nowhere else).
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ROOT / "generated" / "cart_pendulum"
pytestmark = pytest.mark.slow


def _simd_features() -> set[str]:
    try:
        from numpy._core._multiarray_umath import __cpu_features__
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_features__
    return {name for name, on in __cpu_features__.items() if on}


def _machines() -> list[dict[str, str]]:
    x86 = platform.machine() in ("x86_64", "AMD64")
    one = {"OPENBLAS_NUM_THREADS": "1", "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F"}
    two = {"OPENBLAS_NUM_THREADS": "2"}
    if x86:
        one["OPENBLAS_CORETYPE"], two["OPENBLAS_CORETYPE"] = "Prescott", "Haswell"
        if "X86_V4" in _simd_features():
            one["NPY_DISABLE_CPU_FEATURES"] = "X86_V4"
    return [one, two]


@pytest.mark.parametrize("machine", _machines(), ids=["kernels-a", "kernels-b"])
def test_the_demo_output_is_the_committed_one_on_other_kernels(tmp_path, machine):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    env = {**os.environ, **machine, "TMPDIR": str(scratch)}
    cmd = [str(Path(sys.executable).parent / "ibismc-synth"), "examples/cart_pendulum.yaml", "-o",
           str(tmp_path / "out"), "-q"]
    run = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert not list(scratch.iterdir()), "temporary files left behind"
    out = tmp_path / "out" / "cart_pendulum"
    written = {p.name for p in out.iterdir()} - {"timings.json"}
    committed = {p.name for p in GENERATED.iterdir()} - {"timings.json"}
    assert written == committed
    differ = [name for name in sorted(written) if (out / name).read_bytes() != (GENERATED / name).read_bytes()]
    assert not differ, f"under {machine}: {differ} differ from generated/ (run `make demo` and commit)"
