"""The generated C: strict builds (gcc, clang, both precisions), the build files, the behaviour of
init/step, a sanitizer fuzz loop and the Cortex-M4F cross build."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from cflags import STRICT, single
from fuzz_harness import compiler, run_fuzz

NAME = "cart_pendulum"
SINGLE = single(NAME)
ALL_STATUS = 127
# double-precision libm entry points and soft-float double helpers
DOUBLE_FUNCTIONS = {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh",
                    "acosh", "atanh", "exp", "log", "log1p", "expm1", "sqrt", "pow", "fabs", "fmax", "fmin",
                    "floor", "ceil", "hypot", "copysign", "__ieee754_sqrt", "__ieee754_log"}
DOUBLE_HELPER = re.compile(r"^(__aeabi_d\w+|__aeabi_[fil]2d|__aeabi_[ul]?l?2d|__\w+df[23]|__extendsfdf2|__truncdfsf2)$")


def _cc(name: str) -> str | None:
    return shutil.which(name)


def _run(cmd, cwd=None, **kw):
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, **kw)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))}\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.mark.parametrize("compiler", ["gcc", "clang"])
@pytest.mark.parametrize("precision", ["double", "single"])
def test_compiles_clean(cart_generated, tmp_path, compiler, precision):
    if not _cc(compiler):
        pytest.skip(f"{compiler} is not installed (CI installs it: apt-get install {compiler})")
    flags = STRICT + (SINGLE if precision == "single" else [])
    for src in (f"{NAME}.c", "example_main.c"):
        _run([compiler, *flags, "-O2", "-c", cart_generated / src, "-o", tmp_path / (src + ".o")])
    obj = tmp_path / f"{NAME}.c.o"
    if precision == "single" and _cc("nm"):
        undefined = set(_run(["nm", "-u", obj]).stdout.split()) - {"U"}
        assert not undefined & DOUBLE_FUNCTIONS, f"double libm calls in single build: {undefined & DOUBLE_FUNCTIONS}"
        assert all(u.endswith("f") for u in undefined), undefined


def test_no_mutable_globals_malloc_or_recursion(cart_generated):
    text = (cart_generated / f"{NAME}.c").read_text()
    assert "malloc" not in text and "free(" not in text
    # every file-scope definition is a function (static or public) or a macro
    body = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    depth, top = 0, []
    for line in body.splitlines():
        if depth == 0 and line.strip() and not line.startswith(("#", "{", "}")) and not line.startswith(" "):
            top.append(line)
        depth += line.count("{") - line.count("}")
    assert all("(" in t for t in top), [t for t in top if "(" not in t]
    if _cc("gcc") and _cc("nm"):
        pass  # the object's data/bss are checked to be empty below


def test_object_has_no_data_or_bss(cart_generated, tmp_path):
    if not (_cc("gcc") and _cc("size")):
        pytest.skip("gcc/size not installed")
    obj = tmp_path / "o.o"
    _run(["gcc", "-std=c99", "-O2", "-c", cart_generated / f"{NAME}.c", "-o", obj])
    nm = _run(["nm", obj]).stdout
    kinds = {line.split()[-2] for line in nm.splitlines() if len(line.split()) == 3}
    assert not kinds & {"D", "d", "B", "b", "C"}, nm  # no writable globals (several controllers side by side)


def test_makefile_and_example(cart_generated, tmp_path):
    if not (_cc("make") and _cc("cc")):
        pytest.skip("make/cc not installed")
    work = tmp_path / "build"
    shutil.copytree(cart_generated, work)
    _run(["make", "-s"], cwd=work)
    assert (work / f"lib{NAME}.a").exists()
    out = _run([work / "example"]).stdout
    assert out.startswith("init: status 0") and out.count("step") == 5
    _run(["make", "-s", "clean"], cwd=work)
    _run(["make", "-s", "SINGLE=1"], cwd=work)
    assert "status" in _run([work / "example"]).stdout


def test_cmake(cart_generated, tmp_path):
    if not _cc("cmake"):
        pytest.skip("cmake is not installed")
    build = tmp_path / "b"
    _run(["cmake", "-S", cart_generated, "-B", build])
    _run(["cmake", "--build", build])
    assert list(build.glob(f"lib{NAME}.a"))


# --- behaviour through the loaded C ------------------------------------------------------

Q0 = [0.2, 0.0, 0.3, 0.0]


def test_init_zeroes_sigma(cart_c):
    assert cart_c.reset(Q0, [0.1, 0, 0, 0, 0]) == 0
    assert cart_c.chi == [0.0, 0.0, 0.0]
    cart_c.step(Q0, [0.1, 0, 0, 0, 0], dt=0.0)
    assert abs(cart_c.sigma) < 1e-12 and abs(cart_c.z + cart_c.e[3]) < 1e-12


def test_step_advances_by_forward_euler(cart_c):
    c = cart_c
    c.reset(Q0)
    c.set_param("u_limit", 0.0)
    try:
        chi0, z0 = c.chi, c.z
        c.step(Q0, None, dt=0.0)
        assert (c.chi, c.z) == (chi0, z0)  # dt = 0 leaves the state unchanged
        e, dt = c.e, 1e-3
        c.step(Q0, None, dt=dt)
        assert c.e == e  # the output is computed from the state on entry
        eta4 = c.params["eta4"]
        np.testing.assert_allclose(c.chi, [chi0[i] + dt * e[i] for i in range(3)], rtol=1e-15, atol=1e-300)
        assert c.z == pytest.approx(z0 + dt * eta4 * e[3], rel=1e-15)
    finally:
        c.set_defaults()


def test_saturation_freezes_integrators(cart_c):
    c = cart_c
    c.reset([0.5, 0.0, 0.9, 0.5])
    c.set_param("u_limit", 1e-3)
    try:
        chi, z = c.chi, c.z
        u = c.step([0.5, 0.0, 0.9, 0.5], None, dt=0.01)
        assert c.status & 8 and abs(u) == pytest.approx(1e-3)
        assert (c.chi, c.z) == (chi, z)
    finally:
        c.set_defaults()


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_nonfinite_input(cart_c, bad):
    c = cart_c
    c.reset(Q0)
    chi, z = c.chi, c.z
    for q, ref, dt in (([bad, 0, 0, 0], None, 0.01), (Q0, [0, bad, 0, 0, 0], 0.01), (Q0, None, bad)):
        u = c.step(q, ref, dt)
        assert c.status & 1 and u == 0.0
        assert all(math.isfinite(v) for v in (c.u, c.U, c.sigma, *c.e, *c.x))
        assert (c.chi, c.z) == (chi, z)


def test_out_of_domain_and_singular(cart_c):
    c = cart_c
    c.reset(Q0)
    c.step([0.0, 0.0, 1.3, 0.0], None, 0.001)
    assert c.status & 2  # theta = 1.3 is outside [-1.2, 1.2]
    chi, z = c.chi, c.z
    c.step([0.0, 0.0, math.pi / 2, 0.0], None, 0.001)  # cos(theta) ~ 0: the law blows up
    assert c.status & 4 and c.u == 0.0 and (c.chi, c.z) == (chi, z)
    c.set_param("b_min", 1e9)
    try:
        c.step(Q0, None, 0.001)
        # the default design.singular floor: |b| < b_min is floored (128), not singular
        assert c.status & 128 and not c.status & 4 and math.isfinite(c.u) and c.u != 0.0
    finally:
        c.set_defaults()


def test_bad_params(cart_c):
    c = cart_c
    c.set_param("g", math.nan)
    try:
        assert c.step(Q0, None, 0.001) == 0.0 and c.status == 32
    finally:
        c.set_defaults()


def test_huge_dt_keeps_state_finite(cart_c):
    c = cart_c
    c.reset(Q0)
    c.set_param("u_limit", 0.0)
    try:
        c.step(Q0, None, 1e300)
        assert c.status & 16
        assert all(math.isfinite(v) and abs(v) <= 1e6 for v in (*c.chi, c.z))
    finally:
        c.set_defaults()


def test_c_and_python_controllers_agree_in_closed_loop(cart_c, cart_py, cart_synthesis):
    """The same trajectory (a crude Euler plant from the model) through both Controllers."""
    import sympy

    m = cart_synthesis.model
    U = m.symbol(m.transformed_input)
    subs = m.parameter_values()
    acc = sympy.lambdify((m.state_symbols, U), [(m.M11 + m.M12 * U).subs(subs), (m.M21 + m.M22 * U).subs(subs)])
    pc = cart_py.Controller({"u_limit": 0.0})
    c = cart_c
    c.set_param("u_limit", 0.0)
    # small initial error: from theta = 0.5 the closed loop runs into b = 0 (see the report)
    q = [0.05, 0.0, 0.05, 0.0]
    assert c.reset(q) == pc.reset(q)
    for _ in range(2000):
        uc = c.step(q, None, 1e-3)
        up = pc.step(q, None, 1e-3)
        assert c.status == pc.status
        assert uc == pytest.approx(up, rel=1e-12, abs=1e-12)
        a1, a2 = acc(q, c.U)
        q = [q[0] + 1e-3 * q[1], q[1] + 1e-3 * a1, q[2] + 1e-3 * q[3], q[3] + 1e-3 * a2]
    assert c.chi == pytest.approx(pc.chi, rel=1e-9, abs=1e-12) and c.z == pytest.approx(pc.z, rel=1e-9)
    c.set_defaults()
    assert abs(q[2]) < 0.01 and abs(q[0]) < 0.05, q  # the pendulum was caught


# --- fuzzing under sanitizers -----------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("precision", ["double", "single"])
def test_fuzz_under_sanitizers(cart_generated, tmp_path, precision):
    """1e6 calls with a hostile input (tests/fuzz_harness.py): what the header promises holds after
    each, and AddressSanitizer and UndefinedBehaviorSanitizer stay silent (every example: make misra)."""
    if compiler() is None:
        pytest.skip("no C compiler")
    folder = tmp_path / NAME
    shutil.copytree(cart_generated, folder)
    counts = run_fuzz(folder, NAME, precision, 1_000_000)
    assert counts["hostile"] == 1_000_000 and counts["calls"] > counts["hostile"]
    assert all(counts[k] > 0 for k in ("nonfinite", "domain", "singular", "saturated", "badparams", "null",
                                       "floored", "limit")), counts


# --- Cortex-M4F cross build ---------------------------------------------------------------

FIRMWARE_MAIN = r"""
#include "cart_pendulum.h"
volatile cart_pendulum_real sink;
volatile cart_pendulum_real input[4];
int main(void)
{
    cart_pendulum_params p;
    cart_pendulum_state s;
    cart_pendulum_output out;
    cart_pendulum_real q[4];
    int k;
    cart_pendulum_default_params(&p);
    for (k = 0; k < 4; ++k) q[k] = input[k];
    cart_pendulum_init(&s, &p, q, 0);
    for (k = 0; k < 10; ++k) {
        cart_pendulum_step(&s, &p, q, 0, 0.001f, &out);
        sink = out.u;
    }
    return out.status;
}
"""


def test_cortex_m4f_single_precision(cart_generated, tmp_path):
    arm = _cc("arm-none-eabi-gcc")
    if not arm:
        pytest.skip("arm-none-eabi-gcc is not installed (Debian: apt-get install gcc-arm-none-eabi)")
    cpu = ["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"]
    flags = [*STRICT, *SINGLE, "-Os", "-ffunction-sections", "-fdata-sections", *cpu]
    obj = tmp_path / f"{NAME}.o"
    _run([arm, *flags, "-c", cart_generated / f"{NAME}.c", "-o", obj])
    undefined = set(_run(["arm-none-eabi-nm", "-u", obj]).stdout.split()) - {"U"}
    assert not {u for u in undefined if u in DOUBLE_FUNCTIONS or DOUBLE_HELPER.match(u)}, undefined
    # link a firmware image: no double libm function or soft-float double helper may come in
    (tmp_path / "main.c").write_text(FIRMWARE_MAIN)
    elf = tmp_path / "fw.elf"
    _run([arm, *flags, f"-I{cart_generated}", tmp_path / "main.c", obj, "--specs=nosys.specs",
          "-Wl,--gc-sections", "-lm", "-o", elf])
    symbols = {line.split()[-1] for line in _run(["arm-none-eabi-nm", elf]).stdout.splitlines() if line.split()}
    bad = {s for s in symbols if s in DOUBLE_FUNCTIONS or DOUBLE_HELPER.match(s)}
    assert not bad, f"double-precision code linked into the single-precision firmware: {sorted(bad)}"
    size = _run(["arm-none-eabi-size", obj]).stdout
    text, data, bss = (int(v) for v in size.splitlines()[1].split()[:3])
    assert data == 0 and bss == 0
    out_dir = Path(__file__).resolve().parents[1] / "build" / "codegen-arm"
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "size.txt").write_text(f"# arm-none-eabi-gcc -Os {' '.join(cpu)} -D{NAME.upper()}_SINGLE\n{size}")
    (tmp_path / "size.txt").write_text(size)
