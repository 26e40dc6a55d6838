"""The generated Python module: imports, Controller, law(), and the CasADi file."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest


def test_imports_only_stdlib_and_numpy(cart_generated):
    code = (
        "import sys, json, importlib.util\n"
        f"spec = importlib.util.spec_from_file_location('m', {str(cart_generated / 'cart_pendulum.py')!r})\n"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    mods = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                     check=True).stdout)
    roots = {m.split(".")[0] for m in mods}
    for forbidden in ("sympy", "casadi", "ibismc_sym", "scipy", "mpmath"):
        assert forbidden not in roots


def test_source_has_no_third_party_imports(cart_generated):
    imports = [line for line in (cart_generated / "cart_pendulum.py").read_text().splitlines()
               if line.startswith(("import ", "from "))]
    assert imports == ["import enum", "import math", "import numpy as np"]


def test_controller_interface(cart_py):
    c = cart_py.Controller({"kappa1": 6.0, "u_limit": 50.0})
    assert c.params["kappa1"] == 6.0 and c.params["u_limit"] == 50.0
    assert c.reset([0.1, 0, 0.1, 0]) == 0
    u = c.step([0.1, 0, 0.1, 0], dt=1e-3)
    assert isinstance(u, float) and u == c.u
    assert len(c.e) == 4 and len(c.x) == 4 and len(c.chi) == 3 and math.isfinite(c.z)
    assert c.status in (0, 8)
    with pytest.raises(KeyError):
        cart_py.Controller({"kappa9": 1.0})


def test_python_and_c_status_logic_agree(cart_py, cart_c):
    rng = np.random.default_rng(3)
    specials = [math.nan, math.inf, -math.inf, 1e300, -1e300, 0.0, math.pi / 2]
    pc = cart_py.Controller()
    cart_c.set_defaults()
    for _ in range(300):
        q = rng.uniform(-2, 2, 4)
        if rng.random() < 0.3:
            q[rng.integers(4)] = specials[rng.integers(len(specials))]
        dt = [1e-3, 0.0, -1.0, math.nan, 1e300][rng.integers(5)]
        pc.reset([0, 0, 0, 0])
        cart_c.reset([0, 0, 0, 0])
        up = pc.step(q, None, dt)
        uc = cart_c.step(q, None, dt)
        assert pc.status == cart_c.status, (q, dt)
        assert up == pytest.approx(uc, rel=1e-9, abs=1e-9)
        assert pc.chi == pytest.approx(cart_c.chi, rel=1e-9, abs=1e-12)
        assert all(math.isfinite(v) for v in (pc.u, pc.U, pc.sigma, *pc.e, *pc.x, *pc.chi, pc.z))


def test_law_vectorized_shapes_and_saturation(cart_py):
    q = np.zeros((4, 3, 5))
    q[2] = np.linspace(-1.5, 1.5, 15).reshape(3, 5)
    out = cart_py.law(q, params={"u_limit": 1.0})
    assert out["u"].shape == (3, 5) and out["e"].shape == (4, 3, 5)
    assert np.all(np.abs(out["u"]) <= 1.0)
    assert np.all((out["status"] & 8) == (np.abs(out["u_raw"]) > 1.0) * 8)
    assert np.all((out["status"] & 2) != 0) == False  # noqa: E712  (some points are inside)
    assert np.any(out["status"] & 2)  # |theta| > 1.2 is outside the domain


def test_casadi_file_has_the_functions(cart_casadi):
    assert set(cart_casadi) == {"law", "errors", "du_dq"}
    assert cart_casadi["law"].name_in() == ["q", "chi", "z", "ref", "params"]
    assert cart_casadi["du_dq"].size_out(0) == (1, 4)


def test_scalar_step_equals_array_step(cart_py):
    """Controller.step (floats) and step_arrays (numpy) run one _step over two op sets: same outputs."""
    rng = np.random.default_rng(11)
    specials = [math.nan, math.inf, -math.inf, 1e300, 0.0, 1.3]
    N = 400
    q = rng.uniform(-1.5, 1.5, (4, N))
    mask = rng.random((4, N)) < 0.05
    q[mask] = rng.choice(specials, mask.sum())
    chi = rng.uniform(-0.5, 0.5, (3, N))
    z = rng.uniform(-1, 1, N)
    dt = rng.choice([1e-3, 0.0, -1.0, math.nan], N)
    ref = np.zeros(5)
    P = cart_py.param_vector({"u_limit": 40.0, "state_limit": 0.8})
    out, chi_next, z_next = cart_py.step_arrays(P, q, ref.reshape(5, 1), chi, z, dt)
    c = cart_py.Controller({"u_limit": 40.0, "state_limit": 0.8})
    for i in range(N):
        c.chi, c.z = [float(v) for v in chi[:, i]], float(z[i])
        u = c.step(q[:, i].tolist(), ref.tolist(), float(dt[i]))
        assert c.status == out["status"][i]
        # math and numpy round sin, pow, ... apart by an ulp or so: the laws agree to 1e-12
        np.testing.assert_allclose([u, c.U, c.sigma, c.b, *c.e, *c.x, *c.chi, c.z],
                                   [out["u"][i], out["U"][i], out["sigma"][i], out["b"][i], *out["e"][:, i],
                                    *out["x"][:, i], *chi_next[:, i], z_next[i]], rtol=1e-12, atol=1e-13)
    assert len(set(out["status"].tolist())) >= 4  # the draw reaches several branches
