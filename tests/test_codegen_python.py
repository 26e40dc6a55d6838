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
    assert imports == ["import math", "import numpy as np"]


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
