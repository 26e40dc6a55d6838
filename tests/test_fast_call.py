"""The CPython extension behind CController (templates/pyext.c.j2) against the ctypes path, which calls
<name>_step itself: the same bits and statuses on random and hostile inputs, the same refusals of bad
argument types, parameters shared with `_params`, and a warning-free build."""

from __future__ import annotations

import ctypes
import math
import subprocess
import sysconfig

import numpy as np
import pytest

from ibismc_sym.core.cbuild import CompileError, compiler_available

NAME = "cart_pendulum"
SPECIALS = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 0.0, -0.0, math.pi / 2, 1e30]


def _pair(cart_generated, single: bool, params=None):
    from ibismc_sym.codegen.cloader import compile_extension, load_c_controller
    if not compiler_available():
        pytest.skip("no C compiler")
    try:
        compile_extension(cart_generated, NAME, single=single)
    except CompileError as err:
        pytest.skip(f"the extension does not build here (Python headers?): {err}")
    fast = load_c_controller(cart_generated, NAME, single=single, params=params)
    slow = load_c_controller(cart_generated, NAME, single=single, params=params, fast=False)
    assert fast.fast and not slow.fast
    return fast, slow


def _snapshot(c) -> tuple:
    return (c.u, c.U, c.sigma, c.b, c.status, *c.e, *c.x, *c.chi, c.z)


def _same_bits(a: tuple, b: tuple) -> bool:
    """Equal as bit patterns (NaN == NaN, 0.0 != -0.0)."""
    return np.array(a, dtype=float).tobytes() == np.array(b, dtype=float).tobytes()


def _hostile(rng, n: int, scale: float) -> list[float]:
    v = list(rng.uniform(-scale, scale, n))
    for i in range(n):
        if rng.random() < 0.15:
            v[i] = SPECIALS[rng.integers(len(SPECIALS))]
    return v


@pytest.fixture(scope="module", params=["double", "single"])
def pair(request, cart_generated):
    return _pair(cart_generated, request.param == "single")


def test_random_and_hostile_inputs_give_the_same_bits(pair):
    fast, slow = pair
    rng = np.random.default_rng(7)
    param_names = list(fast.params)
    statuses = set()
    try:
        for k in range(3000):
            if k % 200 == 0:  # start over, sometimes from a hostile state
                q0 = _hostile(rng, 4, 1.0)
                assert fast.reset(q0) == slow.reset(q0)
                assert _same_bits(_snapshot(fast), _snapshot(slow))
            if rng.random() < 0.03:  # a perturbed or broken parameter, seen by both through _params
                key = param_names[rng.integers(len(param_names))]
                value = SPECIALS[rng.integers(len(SPECIALS))] if rng.random() < 0.5 else rng.uniform(-5, 5)
                fast.set_param(key, value)
                slow.set_param(key, value)
            elif rng.random() < 0.03:
                fast.set_defaults()
                slow.set_defaults()
            if rng.random() < 0.02:
                chi, z = _hostile(rng, 3, 1.0), _hostile(rng, 1, 1.0)[0]
                fast.chi, slow.chi, fast.z, slow.z = chi, chi, z, z
            q = _hostile(rng, 4, 1.6)
            ref = None if rng.random() < 0.3 else _hostile(rng, 5, 0.5)
            dt = [1e-3, 0.0, -1e-3, math.nan, math.inf, 1e300, 0.5][rng.integers(7)] if rng.random() < 0.2 else 1e-3
            uf, us = fast.step(q, ref, dt), slow.step(q, ref, dt)
            assert _same_bits((uf,), (us,)), (q, ref, dt)
            assert _same_bits(_snapshot(fast), _snapshot(slow)), (q, ref, dt, _snapshot(fast), _snapshot(slow))
            assert all(math.isfinite(v) for v in (fast.u, fast.U, fast.sigma, fast.b, *fast.e, *fast.x))
            statuses.add(fast.status)
    finally:
        fast.set_defaults()
        slow.set_defaults()
    bits = 0
    for s in statuses:
        bits |= s
    assert bits & 0b111111 == 0b111111, statuses  # every bit but NULL_ARGUMENT was exercised


def test_bad_params_seen_by_the_fast_path(pair):
    fast, slow = pair
    fast.reset([0.1, 0, 0.1, 0])
    try:
        fast.set_param("g", math.nan)
        assert fast.step([0.1, 0, 0.1, 0], None, 1e-3) == 0.0 and fast.status == 32
        fast.set_param("g", 9.81)
        fast.set_param("state_limit", 0.0)
        assert fast.step([0.1, 0, 0.1, 0], None, 1e-3) == 0.0 and fast.status == 32
    finally:
        fast.set_defaults()
    assert fast.step([0.1, 0, 0.1, 0], None, 1e-3) != 0.0 and fast.status in (0, 8)
    assert isinstance(fast._params, ctypes.Structure)  # simulate()'s fused loop passes it to C


def test_keywords_and_defaults(pair):
    fast, slow = pair
    q, ref = [0.05, 0.0, 0.05, 0.0], [0.01, 0, 0, 0, 0]
    for c in (fast, slow):
        c.reset(q=q, ref=ref)
    for c in (fast, slow):  # dt is required: its omission is refused alike, nothing stepped
        chi, z = c.chi, c.z
        with pytest.raises(TypeError, match="needs dt"):
            c.step(q)
        with pytest.raises(TypeError, match="needs dt"):
            c.step(q, ref)
        assert (c.chi, c.z) == (chi, z)
    for call in (lambda c: c.step(q, dt=1e-3), lambda c: c.step(q, ref, dt=1e-3),
                 lambda c: c.step(q=q, ref=ref, dt=1e-3), lambda c: c.step(q, None, 1e-3),
                 lambda c: c.step(tuple(q), np.array(ref), np.float64(1e-3)), lambda c: c.step([0, 0, 0, 0], None, 1)):
        assert _same_bits((call(fast),), (call(slow),))
        assert _same_bits(_snapshot(fast), _snapshot(slow))


@pytest.mark.parametrize("args, error", [
    ((None, None, 1e-3), TypeError), (("abcd", None, 1e-3), TypeError), ((b"abcd", None, 1e-3), TypeError),
    (([0.0, 0.0, True, 0.0], None, 1e-3), TypeError), (([0.0, 0.0, "1", 0.0], None, 1e-3), TypeError),
    (([0.0, 0.0, None, 0.0], None, 1e-3), TypeError), ((True, None, 1e-3), TypeError),
    (([0.0] * 4, "abcde", 1e-3), TypeError), (([0.0] * 4, [0, 0, False, 0, 0], 1e-3), TypeError),
    (([0.0] * 4, None, None), TypeError), (([0.0] * 4, None, "0.1"), TypeError), (([0.0] * 4, None, True), TypeError),
    ((3.0, None, 1e-3), TypeError), (([0.0] * 3, None, 1e-3), ValueError), (([0.0] * 4, [0.0] * 4, 1e-3), ValueError),
])
def test_bad_argument_types_are_refused_alike(pair, args, error):
    for c in pair:
        chi, z, before = c.chi, c.z, _snapshot(c)
        with pytest.raises(error):
            c.step(*args)
        assert (c.chi, c.z) == (chi, z) and _same_bits(_snapshot(c), before)  # nothing ran
    if args[2] == 1e-3:  # the bad one is q or ref: reset refuses it too
        for c in pair:
            with pytest.raises(error):
                c.reset(*args[:2])


def test_state_setters(pair):
    fast, slow = pair
    for c in pair:
        c.chi = [0.1, -0.2, 0.3]
        c.z = 0.25
        assert c.chi == pytest.approx([0.1, -0.2, 0.3], rel=1e-7) and c.z == pytest.approx(0.25)
        with pytest.raises(TypeError):
            c.chi = None
        with pytest.raises(TypeError):
            c.z = "1"
        with pytest.raises(ValueError):
            c.chi = [0.0, 0.0]
    assert _same_bits((*fast.chi, fast.z), (*slow.chi, slow.z))


def test_extension_compiles_without_warnings(cart_generated, tmp_path):
    from ibismc_sym.core.cbuild import BASE_FLAGS
    from ibismc_sym.core.templating import render
    if not compiler_available():
        pytest.skip("no C compiler")
    src = tmp_path / f"{NAME}_pyext.c"
    src.write_text(render("pyext.c.j2", name=NAME, NAME=NAME.upper(), module="_check"))
    include = sysconfig.get_paths()["include"]
    for extra in ([], [f"-D{NAME.upper()}_SINGLE"]):
        proc = subprocess.run(["cc", *BASE_FLAGS, "-Wall", "-Wextra", "-Werror", *extra, f"-I{include}",
                               f"-I{cart_generated}", "-c", str(src), "-o", str(tmp_path / "x.o")],
                              capture_output=True, text=True)
        if proc.returncode != 0 and "Python.h" in proc.stderr:
            pytest.skip("Python headers are not installed")
        assert proc.returncode == 0, proc.stderr


def test_fallback_when_the_extension_does_not_build(cart_generated, monkeypatch):
    from ibismc_sym.codegen import cloader

    def broken(*args, **kwargs):
        raise CompileError("no Python.h")
    monkeypatch.setattr(cloader, "compile_extension", broken)
    c = cloader.load_c_controller(cart_generated, NAME)
    assert not c.fast
    assert c.reset([0.1, 0, 0.1, 0]) == 0 and math.isfinite(c.step([0.1, 0, 0.1, 0], None, 1e-3))


@pytest.mark.parametrize("chi, z, dt, ref", [
    ([1.0, 1.0, 0.0], 0.0, 0.0, None),          # (times BIG) the sum of the arguments overflows, all finite
    ([0.0, 0.0, 0.0], 1.0, 1.0, None),
    ([0.0, 0.0, 0.0], 0.0, 1e-3, [1.0, 1.0, 1.0, 0.0, 0.0]),
    ([1e-3, 0.0, 0.0], -1.0, 1e-3, [0.01, 0.0, 0.0, 0.0, 0.0]),
])
def test_overflowing_sums_of_finite_values_are_not_refused(pair, cart_py, chi, z, dt, ref):
    """The fast test of <name>_step sums the arguments; an overflow only sends it to the exact checks,
    so the status is what the generated Python module (checks one by one) gives."""
    single = pair[0].single
    big = 3e38 if single else 1e308  # finite in the precision, twice it is not
    chi = [v * big if abs(v) == 1.0 else v for v in chi]
    z = z * big if abs(z) == 1.0 else z
    dt = dt * big if dt == 1.0 else dt
    ref = None if ref is None else [v * big if v == 1.0 else v for v in ref]
    q = [0.05, 0.0, 0.05, 0.0]
    pc = cart_py.Controller()
    for c in (*pair, pc):
        c.reset(q)
        c.chi, c.z = chi, z
        c.step(q, ref, dt)
    assert pair[0].status == pair[1].status and not pair[0].status & 1  # not a non-finite input
    if not single:  # the module computes in double
        assert pair[0].status == pc.status, (pair[0].status, pc.status)
    assert _same_bits(_snapshot(pair[0]), _snapshot(pair[1]))
