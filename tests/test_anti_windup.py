"""Anti-windup: every backend's step freezes chi1..chi3 and z while |u| is at its limit and advances
them by forward Euler otherwise, and the backends agree along a run that saturates."""

from __future__ import annotations

import numpy as np
import pytest

from ibismc_sym.controllers.ibismc import make_controller
from ibismc_sym.core.cbuild import compiler_available
from ibismc_sym.core.interface import Status
from ibismc_sym.simulation import closed_loop as S
from ibismc_sym.simulation.batch import BatchEngine

U_LIMIT = 20.0  # N: the cart-pendulum's law asks for more from the far states below
DT = 1e-3
LOOP_U_LIMIT, LOOP_START = 50.0, (0.2, 0.0, 0.4, 0.0)  # the closed loop saturates for 0.28 s and settles
BACKENDS = ["python", "casadi", pytest.param("c", marks=pytest.mark.skipif(not compiler_available(),
                                                                           reason="no C compiler"))]


def _states(n: int = 400) -> np.ndarray:
    """A scripted path of measured states from far (saturating) to near rest (not), and back out."""
    s = np.concatenate([np.linspace(1.0, 0.02, n // 2), np.linspace(0.02, 0.6, n // 2)])
    far = np.array([0.25, -0.3, 0.6, 0.4])
    return s[:, None] * far[None, :]


def _record(ctrl, qs: np.ndarray) -> dict[str, np.ndarray]:
    ctrl.reset(qs[0])
    rows: dict[str, list] = {"chi": [], "z": [], "u": [], "e": [], "status": []}
    for q in qs:
        rows["chi"].append(list(ctrl.chi))
        rows["z"].append(float(ctrl.z))
        rows["u"].append(ctrl.step(q, None, DT))
        rows["e"].append(list(ctrl.e))
        rows["status"].append(int(ctrl.status))
    rows["chi"].append(list(ctrl.chi))
    rows["z"].append(float(ctrl.z))
    return {k: np.array(v) for k, v in rows.items()}


@pytest.fixture(scope="module")
def records(cart_synthesis):
    qs = _states()
    return {b: _record(make_controller(cart_synthesis, b, params={"u_limit": U_LIMIT}), qs)
            for b in ("python", "casadi", *(("c",) if compiler_available() else ()))}


@pytest.mark.parametrize("backend", BACKENDS)
def test_integrators_are_frozen_while_saturated_and_resume_after(records, cart_synthesis, backend):
    r = records[backend]
    sat = (r["status"] & int(Status.SATURATED)) != 0
    assert sat[:20].all() and not sat.all() and sat[-20:].all()  # saturated, then not, then again
    assert np.all(np.abs(r["u"][sat]) == U_LIMIT) and np.all(np.abs(r["u"][~sat]) < U_LIMIT)
    d_chi, d_z = np.diff(r["chi"], axis=0), np.diff(r["z"])
    assert np.all(d_chi[sat] == 0.0) and np.all(d_z[sat] == 0.0)  # frozen, exactly
    eta4 = cart_synthesis.model.gains["eta4"]
    assert np.allclose(d_chi[~sat], DT * r["e"][~sat, :3], rtol=1e-12, atol=1e-15)  # forward Euler
    assert np.allclose(d_z[~sat], DT * eta4 * r["e"][~sat, 3], rtol=1e-12, atol=1e-15)
    assert np.max(np.abs(d_chi[~sat])) > 1e-6  # they do move where not saturated


def test_the_backends_agree_along_the_saturating_path(records):
    ref = records["python"]
    for name, r in records.items():
        assert np.array_equal(r["status"], ref["status"]), name
        for key in ("chi", "z", "u", "e"):
            assert np.allclose(r[key], ref[key], rtol=1e-12, atol=1e-12), (name, key)


@pytest.mark.slow
def test_the_batch_engines_agree_with_the_scalar_loop_through_saturation(cart_synthesis):
    paths = ["numpy", *(["c"] if compiler_available() else [])]
    results = {}
    for path in paths:
        engine = BatchEngine(cart_synthesis, path)
        P = engine.default_params()
        P[engine.param_names.index("u_limit")] = LOOP_U_LIMIT
        results[path] = engine.run(engine.runs(ctrl_params=P[None, :], q0=[LOOP_START], duration=3.0),
                                   settle_band=np.array([0.05, 0.1, 0.02, 0.1]), rms_after=1.5)
    got = results["numpy"]
    assert got.sat_time[0] > 0.1 and got.outcome[0] == 0  # saturated on the way, and settled
    for path, other in results.items():
        for key in ("q_final", "u_peak", "sat_time", "itae", "u_rms"):
            assert np.allclose(getattr(other, key), getattr(got, key), rtol=1e-12, atol=1e-12), (path, key)
    for backend in ("python", *(["c"] if compiler_available() else [])):
        ctrl = make_controller(cart_synthesis, backend, params={"u_limit": LOOP_U_LIMIT})
        res = S.simulate(cart_synthesis, ctrl, duration=3.0,
                         initial=dict(zip(cart_synthesis.model.state_names, LOOP_START)))
        sat = (res.ctrl_status[:-1] & int(Status.SATURATED)) != 0
        assert DT * np.count_nonzero(sat) == pytest.approx(got.sat_time[0], abs=1e-12), backend
        assert np.allclose(res.q[-1], got.q_final[0], rtol=1e-12, atol=1e-12), backend
