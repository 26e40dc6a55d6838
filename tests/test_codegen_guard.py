"""The step's one finiteness test (codegen/finite_guard.py): what propagates a NaN or an Inf, and
proof on the compiled C that every input, state member, dt and parameter is still refused alone."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest
import sympy

from ibismc_sym.codegen.finite_guard import finite_guard, propagating_atoms
from ibismc_sym.codegen.law_symbols import FloorB
from ibismc_sym.core.interface import Status

ROOT = Path(__file__).resolve().parents[1]
a, b, c = sympy.symbols("a b c", real=True)


@pytest.mark.parametrize("expr, atoms", [
    (a + b, {a, b}), (a * b, {a, b}), (a - 3 * b, {a, b}), (a / b, {a}), (a * b ** -2, {a}),
    (a ** 2, {a}), (sympy.sqrt(a), {a}), (a ** sympy.Rational(3, 2), {a}), (a ** sympy.Rational(-3, 2), set()),
    (sympy.sin(a) * sympy.atanh(b) + sympy.Abs(c), {a, b, c}), (sympy.log(a + b), {a, b}),
    (sympy.exp(a), set()), (sympy.tanh(a), set()), (sympy.atan(a), set()), (sympy.atan2(a, b), set()),
    (sympy.sign(a) + b, {b}), (sympy.Max(a, b), set()), (c / FloorB(b, a), {c}), (2 ** a, set()),
    (sympy.Integer(3), set()),
])
def test_propagating_atoms(expr, atoms):
    assert propagating_atoms(expr) == atoms


def test_cart_pendulum_guard_is_b_and_u_and_covers_every_input(cart_expressions):
    from ibismc_sym.core.symbols import CHI, ETA, KAPPA, R, Z
    guard = finite_guard(cart_expressions)
    assert guard.outputs == ("b", "u")
    assert {*cart_expressions.q_symbols, *CHI, Z, *R[:5], *cart_expressions.param_symbols, *KAPPA,
            *ETA} <= guard.covered


HARNESS = r"""
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "NAME.h"

typedef NAME_real real;

static void report(const char *slot, int index, int bad, int status, const NAME_output *out,
                   const NAME_state *before, const NAME_state *after)
{
    int i, zero = out->u == 0 && out->U == 0 && out->sigma == 0 && out->b == 0 && out->status == status;
    for (i = 0; i < 4; ++i) zero = zero && out->x[i] == 0 && out->e[i] == 0;
    printf("%s %d %d %d %d %d\n", slot, index, bad, status, zero, memcmp(before, after, sizeof *before) == 0);
}

int main(void)
{
    const real bad[3] = {(real)NAN, (real)INFINITY, -(real)INFINITY};
    NAME_params p0, p;
    NAME_state s0, s;
    NAME_output out;
    real q0[4] = {EXAMPLE_Q}, ref0[5] = {0, 0, 0, 0, 0}, q[4], ref[5], dt;
    int i, k, st;
    NAME_default_params(&p0);
    p0.u_limit = 0; /* no saturation: the unperturbed step advances the integrators */
    NAME_init(&s0, &p0, q0, ref0);
    s0.chi[0] = (real)0.01; s0.chi[1] = (real)-0.02; s0.chi[2] = (real)0.03; s0.z = (real)0.04;
    s = s0;
    st = NAME_step(&s, &p0, q0, ref0, (real)1e-3, &out);
    printf("base %d %d\n", st, memcmp(&s, &s0, sizeof s) != 0);
    for (k = 0; k < 3; ++k) {
        for (i = 0; i < 4 + 5 + 4 + 1; ++i) {
            NAME_state before;
            p = p0; s = s0; dt = (real)1e-3;
            memcpy(q, q0, sizeof q); memcpy(ref, ref0, sizeof ref);
            if (i < 4) q[i] = bad[k];
            else if (i < 9) ref[i - 4] = bad[k];
            else if (i < 12) s.chi[i - 9] = bad[k];
            else if (i == 12) s.z = bad[k];
            else dt = bad[k];
            before = s;
            st = NAME_step(&s, &p, q, ref, dt, &out);
            report(i < 4 ? "q" : i < 9 ? "ref" : i < 13 ? "state" : "dt", i, k, st, &out, &before, &s);
        }
        for (i = 0; i < (int)(sizeof p / sizeof(real)); ++i) {
            NAME_state before;
            p = p0; s = s0; before = s;
            ((real *)&p)[i] = bad[k];
            st = NAME_step(&s, &p, q0, ref0, (real)1e-3, &out);
            report("param", i, k, st, &out, &before, &s);
        }
    }
    return 0;
}
"""

# (example, design.singular override or None): each sink set and each uncovered-input case once
CASES = [("cart_pendulum", None), ("cart_pendulum", "zero"), ("cart_pendulum", "lqr"), ("ball_and_beam", None),
         ("tora", None), ("inertia_wheel_pendulum_friction", None)]


def _synthesis(example: str, singular: str | None):
    from ibismc_sym.model.loading import load_model_text
    from ibismc_sym.synthesis.stages import synthesize
    text = (ROOT / "examples" / f"{example}.yaml").read_text()
    if singular:
        text = re.sub(r"^design:\n", f"design:\n  singular: {singular}\n", text, count=1, flags=re.M)
    return synthesize(load_model_text(text, f"{example}.yaml"))


@pytest.mark.slow
@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("example, singular", CASES)
def test_every_nonfinite_argument_is_refused_alone(example, singular, precision, tmp_path):
    """NaN, +Inf and -Inf in each q, ref, state member, dt and parameter in turn: the step returns
    NONFINITE_INPUT (BAD_PARAMS for a parameter), zeroes its output and leaves the state alone,
    whether the fast test covers the value itself or through the law values it reaches."""
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        pytest.skip("no C compiler")
    from ibismc_sym.codegen import write_code
    from ibismc_sym.codegen.law import law_expressions
    s = _synthesis(example, singular)
    le = law_expressions(s)
    folder = tmp_path / le.name
    folder.mkdir()
    write_code(s, folder)
    start = ", ".join(f"(real){v!r}" for v in le.example_q)
    source = HARNESS.replace("NAME_", f"{le.name}_").replace("NAME.h", f"{le.name}.h").replace("EXAMPLE_Q", start)
    (tmp_path / "main.c").write_text(source)
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{folder}"]
    if precision == "single":
        flags.append(f"-D{le.upper}_SINGLE")
    exe = tmp_path / "guard"
    subprocess.run([cc, *flags, tmp_path / "main.c", folder / f"{le.name}.c", "-lm", "-o", exe], check=True)
    lines = subprocess.run([exe], check=True, capture_output=True, text=True).stdout.split("\n")
    _, base, moved = lines[0].split()
    assert int(base) & ~int(Status.B_FLOORED) == 0 and moved == "1", f"the unperturbed step is not a clean one: {base}"
    rows = [line.split() for line in lines[1:] if line]
    n_params = len(le.flat_param_names)
    assert len(rows) == 3 * (14 + n_params)
    for slot, index, bad, status, zeroed, kept in rows:
        expected = Status.BAD_PARAMS if slot == "param" else Status.NONFINITE_INPUT
        where = f"{slot}[{index}] = {('NaN', '+Inf', '-Inf')[int(bad)]}"
        assert int(status) == int(expected), f"{where}: status {status}, expected {int(expected)}"
        assert zeroed == "1" and kept == "1", f"{where}: output not zeroed or state changed"
