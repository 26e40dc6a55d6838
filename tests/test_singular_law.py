"""design.singular zero | floor | lqr: what a step does where |b| < b_min, the same in the C, the
Python module and (floor) the CasADi Function; strict builds and a sanitizer fuzz loop for each."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from ibismc_sym.core.errors import ModelError
from ibismc_sym.core.interface import Status

ROOT = Path(__file__).resolve().parents[1]
NAME = "cart_pendulum"
OPTIONS = ("zero", "floor", "lqr")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
DT = 1e-3
# the A5 warning of make demo: b changes sign near this state of the cart-pendulum
NEAR_SIGN_CHANGE = (0.2, 1.41, -0.579, 5.17)


def _model_text(option: str) -> str:
    text = (ROOT / "examples" / f"{NAME}.yaml").read_text()
    out = re.sub(r"^design:\n", f"design:\n  singular: {option}\n", text, count=1, flags=re.M)
    assert out != text
    return out


@pytest.fixture(scope="module", params=OPTIONS)
def generated(request, tmp_path_factory):
    """(option, synthesis, folder of the generated code, C controller, Python module) of one option."""
    from ibismc_sym.codegen import write_code
    from ibismc_sym.codegen.cloader import load_c_controller
    from ibismc_sym.codegen.pyloader import import_module_from_path
    from ibismc_sym.model.loading import load_model_text
    from ibismc_sym.synthesis.stages import synthesize
    option = request.param
    synthesis = synthesize(load_model_text(_model_text(option), f"{NAME}.yaml"))
    folder = tmp_path_factory.mktemp(f"singular_{option}") / NAME
    folder.mkdir()
    write_code(synthesis, folder)
    return option, synthesis, folder, load_c_controller(folder, NAME), import_module_from_path(folder / f"{NAME}.py")


def _b(py, q) -> float:
    return float(py.law_scalar(py.param_vector(), q, (0.0, 0.0, 0.0), 0.0, (0.0,) * 5)[py.Y_B])


def _small_b_points(py, count: int = 6) -> list[list[float]]:
    """States with 0 < |b| < b_min/10, found by bisection on the sign of b along the pendulum speed."""
    b_min = py.DEFAULTS["b_min"]
    x, dx, th, _ = NEAR_SIGN_CHANGE
    points = []
    for k in range(count):
        base = [x + 0.01 * k, dx, th + 0.005 * k]
        lo, hi = 0.0, 20.0
        f_lo, f_hi = _b(py, base + [lo]), _b(py, base + [hi])
        assert f_lo * f_hi < 0, (f_lo, f_hi)  # b changes sign along dtheta
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            f_mid = _b(py, base + [mid])
            if abs(f_mid) < b_min / 10 and f_mid != 0.0:
                break
            lo, hi = (mid, hi) if f_mid * f_lo > 0 else (lo, mid)
        assert 0 < abs(f_mid) < b_min / 10, f_mid
        points.append(base + [mid])
    return points


def _inputs(py, rng) -> list[list[float]]:
    """Random, hostile and near-singular states (chi, z 0 by reset: the law is then a function of q)."""
    qs = [list(rng.uniform([-1, -2, -1.1, -3], [1, 2, 1.1, 3])) for _ in range(60)]
    qs += [[0.0, 0.0, math.pi / 2, 0.0], [0.0, 0.0, -math.pi / 2, 0.0], [1e30, 0.0, 0.1, 0.0],
           [0.0, 1e300, 0.1, 1e300], [math.nan, 0, 0, 0], [0, math.inf, 0, 0], [0, 0, 0, -math.inf],
           [0.0, 0.0, 1.3, 0.0], [5e-324, -5e-324, 0.0, 0.0]]
    return qs + _small_b_points(py)


def test_bogus_singular_is_refused_with_line_and_column():
    from ibismc_sym.model.loading import load_model_text
    text = _model_text("bogus")
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "singular: bogus" in t)
    with pytest.raises(ModelError) as err:
        load_model_text(text, "m.yaml")
    assert f"m.yaml:{line}:13: design.singular" in str(err.value)
    assert "zero, floor or lqr" in str(err.value)


def test_default_is_recorded_on_the_model():
    from ibismc_sym.model.loading import load_model_text
    text = (ROOT / "examples" / f"{NAME}.yaml").read_text()
    assert load_model_text(text, "m.yaml").singular in OPTIONS
    assert load_model_text(_model_text("lqr"), "m.yaml").singular == "lqr"


@pytest.mark.slow
def test_c_and_python_agree_step_by_step(generated):
    option, _, _, c, py = generated
    rng = np.random.default_rng(7)
    pc = py.Controller()
    seen = 0
    for q in _inputs(py, rng):
        for ref in (None, [0.1, -0.2, 0.0, 0.3, 0.0]):
            c.reset([0.0, 0.0, 0.0, 0.0], ref)
            pc.reset([0.0, 0.0, 0.0, 0.0], ref)
            for _ in range(3):  # a few steps from the same state: the integrators move or not alike
                uc, up = c.step(q, ref, DT), pc.step(q, ref, DT)
                assert c.status == pc.status, (q, ref, c.status, pc.status)
                assert uc == pytest.approx(up, rel=1e-12, abs=1e-12)
                assert c.U == pytest.approx(pc.U, rel=1e-12, abs=1e-12)
                assert c.chi == pytest.approx(pc.chi, rel=1e-12, abs=1e-15)
                assert c.z == pytest.approx(pc.z, rel=1e-12, abs=1e-15)
                assert all(math.isfinite(v) for v in (uc, c.U, c.sigma, c.b, *c.e, *c.x))
            seen |= c.status
    expected = {"zero": Status.SINGULAR, "floor": Status.B_FLOORED, "lqr": Status.FALLBACK}[option]
    assert seen & expected


def test_status_and_output_where_b_is_small(generated):
    option, synthesis, _, c, py = generated
    from ibismc_sym.synthesis.lqr import lqr_design
    k = lqr_design(synthesis).K
    b_min, u_limit = py.DEFAULTS["b_min"], py.DEFAULTS["u_limit"]
    zero_law = _zero_module(synthesis)
    for q in _small_b_points(py):
        ref = [0.05, 0.01, 0.0, 0.0, 0.0]
        c.reset(q, ref)
        chi, z = list(c.chi), c.z
        u = c.step(q, ref, DT)
        assert 0 < abs(c.b) < b_min
        if option == "zero":
            assert c.status & ~Status.OUT_OF_DOMAIN == Status.SINGULAR and u == 0.0 and c.U == 0.0
            assert (c.chi, c.z) == (chi, z)
        elif option == "floor":
            assert c.status & ~(Status.OUT_OF_DOMAIN | Status.SATURATED) == Status.B_FLOORED
            # U b_eff = U_plain b: the law with b, evaluated by the zero option's module
            # after reset sigma = e4 + z = 0 exactly in each backend; the other backend's own e4
            # (a few ulps from the C's) gives it the same sigma, so that sign(sigma) agrees
            e4 = zero_law.law_scalar(zero_law.param_vector(), q, chi, 0.0, ref)[zero_law.Y_E4]
            assert z == pytest.approx(-e4, rel=1e-12)
            y = zero_law.law_scalar(zero_law.param_vector(), q, chi, -e4, ref)
            b_eff = math.copysign(b_min, c.b)
            assert c.U * b_eff == pytest.approx(y[zero_law.Y_U_TRANSFORMED] * y[zero_law.Y_B], rel=1e-9)
            assert (c.chi, c.z) == (chi, z) if c.status & Status.SATURATED else c.chi != chi
            c.set_param("u_limit", 0.0)  # unsaturated: the integrators advance as usual
            try:
                c.reset(q, ref)
                c.step(q, ref, DT)
                assert c.status & ~Status.OUT_OF_DOMAIN == Status.B_FLOORED
                assert c.chi[0] == pytest.approx(chi[0] + DT * c.e[0], rel=1e-12, abs=1e-15) and c.chi[0] != 0.0
            finally:
                c.set_defaults()
        else:
            assert c.status & ~(Status.OUT_OF_DOMAIN | Status.SATURATED) == Status.FALLBACK
            want = -(k[0] * (q[0] - ref[0]) + k[1] * (q[1] - ref[1]) + k[2] * q[2] + k[3] * q[3])
            if u_limit > 0 and abs(want) > u_limit:
                assert c.status & Status.SATURATED
                want = math.copysign(u_limit, want)
            assert u == pytest.approx(want, rel=1e-12) and c.U == 0.0
            assert (c.chi, c.z) == (chi, z)  # frozen while the fallback acts


def _zero_module(synthesis):
    """The Python module of the same synthesis with design.singular zero (the unfloored law)."""
    import dataclasses
    import tempfile

    from ibismc_sym.codegen.law import _build
    from ibismc_sym.codegen.pyloader import import_module_from_path
    from ibismc_sym.codegen.python import render_python
    zero = dataclasses.replace(synthesis, model=dataclasses.replace(synthesis.model, singular="zero"))
    le = _build(zero)
    folder = Path(tempfile.mkdtemp())
    for name, text in render_python(le).items():
        (folder / name).write_text(text)
    return import_module_from_path(folder / f"{NAME}.py")


def test_floor_agrees_with_the_design_where_b_is_large(generated):
    option, synthesis, _, _, py = generated
    if option != "floor":
        pytest.skip("the floored law only")
    zero = _zero_module(synthesis)
    rng = np.random.default_rng(3)
    P, checked = py.param_vector(), 0
    for _ in range(200):
        q = rng.uniform([-1, -2, -1.1, -3], [1, 2, 1.1, 3])
        chi, z, ref = rng.normal(size=3) * 0.1, float(rng.normal() * 0.1), rng.normal(size=5) * 0.1
        a, b = py.law_scalar(P, q, chi, z, ref), zero.law_scalar(P, q, chi, z, ref)
        if abs(b[zero.Y_B]) >= P[py.PARAM_NAMES.index("b_min")]:
            assert a == pytest.approx(b, rel=1e-12, abs=1e-12)
            checked += 1
    assert checked > 150


def test_casadi_floor_matches_python(generated):
    option, _, folder, _, py = generated
    pytest.importorskip("casadi")
    from ibismc_sym.codegen.casadi_export import load
    law = load(folder / f"{NAME}.casadi")["law"]
    P = py.param_vector()
    for q in _small_b_points(py, 3):
        y = py.law_scalar(P, q, (0.0, 0.0, 0.0), 0.0, (0.0,) * 5)
        got = law(q, [0, 0, 0], 0, [0] * 5, list(P))
        U = float(got[1])
        if option == "floor":
            assert U == pytest.approx(y[py.Y_U_TRANSFORMED], rel=1e-9)
            assert abs(U) < 1e6 * abs(y[py.Y_SIGMA] + 1.0)  # bounded: divided by b_min, not by b ~ 0
        else:
            assert U == pytest.approx(y[py.Y_U_TRANSFORMED], rel=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("compiler", ["gcc", "clang"])
@pytest.mark.parametrize("precision", ["double", "single"])
def test_compiles_strictly(generated, tmp_path, compiler, precision):
    from test_codegen_c import SINGLE
    from test_codegen_c import STRICT as ALL_WARNINGS
    _, _, folder, _, _ = generated
    if not shutil.which(compiler):
        pytest.skip(f"{compiler} is not installed")
    assert set(STRICT) <= set(ALL_WARNINGS)
    flags = ALL_WARNINGS + (SINGLE if precision == "single" else [])
    for src in (f"{NAME}.c", "example_main.c"):
        proc = subprocess.run([compiler, *flags, "-O2", "-c", str(folder / src), "-o", str(tmp_path / f"{src}.o")],
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("precision", ["double", "single"])
def test_fuzz_under_sanitizers(generated, tmp_path, precision):
    from fuzz_harness import compiler, run_fuzz
    option, _, folder, _, _ = generated
    if compiler() is None:
        pytest.skip("no C compiler")
    counts = run_fuzz(folder, NAME, precision, 100000)
    assert all(counts[k] > 0 for k in ("nonfinite", "domain", "saturated", "badparams")), counts
    mine = {"zero": "singular", "floor": "floored", "lqr": "fallback"}[option]
    assert counts[mine] > 0, counts
    if option == "zero":
        assert counts["floored"] == counts["fallback"] == 0, counts
    if option == "floor":
        assert counts["fallback"] == 0, counts
    if option == "lqr":
        assert counts["floored"] == 0, counts
