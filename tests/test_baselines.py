"""The baselines: the LQR of the linearization and the twisting SOSMC stand-in, as generated code.

The generated laws are checked against the formulas written out here on their own (an
oracle of each step), the C against the numpy module, and both in the closed loop.
"""

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import sympy

from ibismc_sym import controllers
from ibismc_sym.controllers.sosmc import gain_conditions, twisting_disturbance_rate
from ibismc_sym.core.cbuild import compiler_available
from ibismc_sym.core.interface import Status
from ibismc_sym.core.symbols import X
from ibismc_sym.simulation import closed_loop as S
from ibismc_sym.simulation.metrics import run_metrics
from ibismc_sym.simulation.plant import Plant
from ibismc_sym.synthesis.baseline_laws import (
    BaselineError,
    TwistingGains,
    sosmc_law,
    surface,
    surface_slope,
)
from ibismc_sym.synthesis.dynamics import input_maps
from ibismc_sym.synthesis.lqr import GAIN_DIGITS, LQRError, lqr_design, plant_linearization

MODELS = Path(__file__).resolve().parent / "models"
needs_cc = pytest.mark.skipif(not compiler_available(), reason="no C compiler")
BACKENDS = [pytest.param("c", marks=needs_cc), "python"]


@pytest.fixture(scope="module")
def cart(sim_cart):
    return sim_cart


@pytest.mark.slow
def test_linearization_matches_finite_differences(cart):
    A, Bm = plant_linearization(cart)
    plant = Plant(cart, with_disturbance=False, kernel="python")
    eps = 1e-6
    for j in range(4):
        dq = np.zeros(4)
        dq[j] = eps
        col = (plant.rhs(dq, 0.0, 0.0) - plant.rhs(-dq, 0.0, 0.0)) / (2 * eps)
        assert np.allclose(col, A[:, j], atol=1e-6)
    assert np.allclose((plant.rhs(np.zeros(4), eps, 0) - plant.rhs(np.zeros(4), -eps, 0)) / (2 * eps), Bm[:, 0])
    # the cart-pendulum upright is unstable open loop
    assert np.max(np.linalg.eigvals(A).real) > 1.0


def test_lqr_gain_solves_the_riccati_equation_to_its_printed_digits(cart):
    d = lqr_design(cart)
    Q, R = np.diag(d.weights.Q), np.array([[d.weights.R]])
    P = scipy.linalg.solve_continuous_are(d.A, d.B, Q, R)
    exact = np.linalg.solve(R, d.B.T @ P).ravel()
    assert np.allclose(d.K, exact, rtol=10 ** (1 - GAIN_DIGITS), atol=0)
    assert all(k == float(f"{k:.{GAIN_DIGITS}g}") for k in d.K)  # rounded, the same on every machine
    # the Riccati residual with the exact K is zero: P is the stabilizing solution
    res = d.A.T @ P + P @ d.A - P @ d.B @ np.linalg.solve(R, d.B.T @ P) + Q
    assert np.max(np.abs(res)) < 1e-8 * np.max(np.abs(P))
    assert np.all(d.poles.real < 0)
    assert np.allclose(np.sort_complex(d.poles), np.sort_complex(np.linalg.eigvals(d.A - d.B @ np.array(d.K)[None])))


def test_no_lqr_for_an_unstabilizable_linearization(cart):
    # the LQR is refused, clearly, where the input cannot move the linearization
    import dataclasses
    m = cart.model
    theta, dtheta = m.symbol("theta"), m.symbol("dtheta")
    flat = dataclasses.replace(cart, model=dataclasses.replace(m, M12=sympy.Integer(0) * theta,
                                                                M22=sympy.Integer(0) * dtheta + 1e-300))
    with pytest.raises(LQRError):
        lqr_design(flat, params={"m": 0.23})


def _lqr_oracle(K, q, ref, u_limit):
    u = -sum(k * d for k, d in zip(K, (q[0] - ref[0], q[1] - ref[1], q[2], q[3])))
    return math.copysign(u_limit, u) if u_limit > 0 and abs(u) > u_limit else u


class _TwistingOracle:
    """The twisting SOSMC written from the formulas of ibismc_sym.synthesis.baseline_laws, on its own."""

    def __init__(self, synthesis, gains=TwistingGains()):
        rf, m = synthesis.regular_form, synthesis.model
        subs = m.parameter_values()
        a = float(sympy.diff(rf.H1, X[2]).subs({x: 0 for x in X}).subs(subs))
        p = gains.pole
        self.c, self.g = (p ** 3 / a, 3 * p ** 2 / a, 3 * p), gains
        qs = list(m.state_symbols)
        self.f = sympy.lambdify(list(X), [e.subs(subs) for e in (rf.H1, rf.H2, rf.G2)], modules="math")
        self.q_to_x = sympy.lambdify(qs, [e.subs(subs) for e in rf.q_to_x], modules="math")
        u_of_U, U_of_u, Usym, usym = input_maps(synthesis)
        self.u_of_U = sympy.lambdify([Usym, *qs], u_of_U.subs(subs), modules="math")
        self.U_of_u = sympy.lambdify([usym, *qs], U_of_u.subs(subs), modules="math")
        self.limit = float(m.input_limit)
        self.v, self.s_prev = 0.0, None

    def step(self, q, ref, dt):
        x = self.q_to_x(*q)
        H1, H2, G2 = self.f(*x)
        c1, c2, c3 = self.c
        s = c1 * (x[0] - ref[0]) + c2 * (x[1] - ref[1]) + c3 * x[2] + x[3]
        U = (self.v - c1 * x[1] - c2 * H1 - c3 * x[3] - H2) / G2
        u = self.u_of_U(U, *q)
        saturated = abs(u) > self.limit
        if saturated:
            u = math.copysign(self.limit, u)
            U = self.U_of_u(u, *q)
        if dt:
            s_dot = self.v if self.s_prev is None else (s - self.s_prev) / dt
            self.s_prev = s
            if not saturated:
                self.v += dt * (-self.g.r1 * np.sign(s) - self.g.r2 * np.sign(s_dot))
        return u, U, s


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_generated_laws_are_the_formulas(cart, backend):
    rng = np.random.default_rng(3)
    K = lqr_design(cart).K
    lqr = controllers.make_controller(cart, backend, kind="lqr")
    sosmc = controllers.make_controller(cart, backend, kind="sosmc")
    oracle = _TwistingOracle(cart)
    q = np.array([0.2, 0.0, 0.7, 0.0])
    ref = [0.05, 0.0, 0.0, 0.0, 0.0]
    assert lqr.reset(q, ref) == 0 and sosmc.reset(q, ref) == 0
    for k in range(300):
        q = q + rng.normal(0, 0.02, 4)
        u = lqr.step(q, ref, 1e-3)
        assert u == pytest.approx(_lqr_oracle(K, q, ref, 100.0), rel=1e-13, abs=1e-13)
        assert lqr.status in (0, int(Status.SATURATED))
        u_o, U_o, s_o = oracle.step(q, ref, 1e-3)
        assert sosmc.step(q, ref, 1e-3) == pytest.approx(u_o, rel=1e-9, abs=1e-9), k
        assert sosmc.U == pytest.approx(U_o, rel=1e-9, abs=1e-9)
        assert sosmc.sigma == pytest.approx(s_o, rel=1e-9, abs=1e-12)
        assert (sosmc.status == int(Status.SATURATED)) == (abs(u_o) >= 100.0)


@needs_cc
@pytest.mark.parametrize("kind", ["lqr", "sosmc"])
def test_c_and_numpy_baselines_agree_step_by_step(cart, kind):
    c, py = controllers.make_controller(cart, "c", kind=kind), controllers.make_controller(cart, "python", kind=kind)
    rng = np.random.default_rng(7)
    q = np.array([0.1, 0.0, 0.5, 0.0])
    ref = [0.0] * 5
    c.reset(q, ref), py.reset(q, ref)
    for _ in range(200):
        q = q + rng.normal(0, 0.05, 4)
        assert c.step(q, ref, 1e-3) == pytest.approx(py.step(q, ref, 1e-3), rel=1e-12, abs=1e-12)
        for name in ("U", "sigma", "status"):
            assert getattr(c, name) == pytest.approx(getattr(py, name), rel=1e-12, abs=1e-12), name
        assert np.allclose(c.e, py.e, rtol=1e-12, atol=1e-12) and np.allclose(c.x, py.x, rtol=1e-12, atol=1e-12)
    # non-finite input: u = 0 and a fault, in both
    for ctrl in (c, py):
        assert ctrl.step([np.nan, 0, 0, 0], ref, 1e-3) == 0.0 and ctrl.status & int(Status.NONFINITE_INPUT)


@pytest.mark.slow
@pytest.mark.parametrize("backend", BACKENDS)
def test_lqr_and_sosmc_stabilize_the_benchmark(cart, backend):
    plant = Plant(cart)
    for name in controllers.DEFAULT_COMPARE:
        ctrl = controllers.make_controller(cart, backend, kind=name)
        res = S.simulate(cart, ctrl, plant=plant)
        out = run_metrics(res)
        assert out["stable"], (name, res.message)
        assert abs(res.q[-1, 2]) < 1e-2 and abs(res.q[-1, 0]) < 1e-2
        assert out["u"]["max_abs"] <= cart.model.input_limit
        if name == "sosmc":
            C = twisting_disturbance_rate(cart, res.t, res.q)
            cond = gain_conditions(cart, C)
            assert 0 < C and cond["r1 > r2 + C"] and cond["r2 > C"]


def test_sosmc_surface_places_the_sliding_poles(cart):
    law = sosmc_law(cart, TwistingGains(pole=2.0))
    c1, c2, c3 = (law.defaults[k] for k in ("c1", "c2", "c3"))
    a = surface_slope(cart)
    assert (c1, c2, c3) == surface(2.0, a)
    # x1''' + c3 x1'' + a c2 x1' + a c1 x1 = (s + 2)^3
    assert np.allclose(np.poly([-2.0, -2.0, -2.0]), [1, c3, a * c2, a * c1])


def test_no_sosmc_without_a_slope_at_the_equilibrium(cart):
    import dataclasses
    flat = dataclasses.replace(cart, regular_form=dataclasses.replace(cart.regular_form, H1=sympy.Integer(0)))
    with pytest.raises(BaselineError, match="dH1/dx3"):
        sosmc_law(flat)


def test_unknown_baseline(cart):
    with pytest.raises(ValueError, match="unknown controller 'pid'"):
        controllers.make_controller(cart, kind="pid")


def test_make_baseline_still_works_and_says_it_is_deprecated(cart):
    with pytest.warns(DeprecationWarning, match="make_controller"):
        old = controllers.make_baseline("lqr", cart, backend="python")
    new = controllers.make_controller(cart, "python", kind="lqr")
    q, ref = [0.1, 0.0, 0.2, 0.0], [0.0] * 5
    old.reset(q, ref), new.reset(q, ref)
    assert old.step(q, ref, 1e-3) == new.step(q, ref, 1e-3) != 0.0
