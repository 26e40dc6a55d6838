"""The closed loop's linearization at its equilibrium and its constant-disturbance steady states.

Expected values come from computations independent of ibismc_sym.analysis.linearization: the error
dynamics of the design (the certificate's identities) on a linear plant, written out here; the
cart-pendulum's equations written by hand; python-control's LQR poles; finite differences of
the generated Python module; and the simulator.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize
import sympy

from ibismc_sym.analysis import linearization as L
from ibismc_sym.model.loading import load_model_text
from ibismc_sym.synthesis.lqr import lqr_design
from ibismc_sym.synthesis.stages import synthesize

MODELS = Path(__file__).resolve().parent / "models"
LINEAR = (MODELS / "sim_linear.yaml").read_text()
SIGN_LINEAR = LINEAR.replace("switching: sat", "switching: sign").replace("  boundary_layer: 1000\n", "")
TANH_LINEAR = LINEAR.replace("switching: sat", "switching: tanh")
LINEAR_GAINS = {"g": 2.0, "kappa1": 1.0, "kappa2": 1.5, "kappa3": 2.0, "kappa4": 3.0, "kappa5": 1.0,
                "eta1": 0.1, "eta2": 0.2, "eta3": 0.3, "eta4": 0.5}
PHI = 1000.0  # sim_linear's boundary layer


@pytest.fixture(scope="module")
def linear():
    return synthesize(load_model_text(LINEAR))


@pytest.fixture(scope="module")
def sign_linear():
    return synthesize(load_model_text(SIGN_LINEAR))


@pytest.fixture(scope="module")
def cart_lin(cart_synthesis):
    return L.closed_loop_linearization(cart_synthesis, check=True)


def error_dynamics_eigenvalues(v: dict[str, float], slope: float) -> np.ndarray:
    """Eigenvalues of the IBISMC on p1'' = g p2, p2'' = U, from the design's error dynamics.

    For this plant H1d = g x3 = H11 H12(x3) with H11 = g, H12 = x3 (H12' = 1), delta2 = 0, and
    along the closed loop (the certificate's identities, switch(sigma) ~ slope * sigma):
        e1' = e2 - k1 e1 - h1 chi1,  e2' = -e1 - k2 e2 - h2 chi2 + g e3,
        e3' = -g e2 - k3 e3 - h3 chi3 + e4,  sigma' = -k4 (sigma + k5 slope sigma),
        e4' = sigma' - z',  chi_i' = e_i,  z' = h4 e4,  sigma = e4 + z.
    (q, chi, z) -> (e, chi, z) is linear and invertible here, so the eigenvalues are the same.
    """
    e1, e2, e3, e4, c1, c2, c3, z, lam = sympy.symbols("e1 e2 e3 e4 c1 c2 c3 z lam")
    g = sympy.nsimplify(v["g"])
    k1, k2, k3, k4, k5 = (sympy.nsimplify(v[f"kappa{i}"]) for i in range(1, 6))
    h1, h2, h3, h4 = (sympy.nsimplify(v[f"eta{i}"]) for i in range(1, 5))
    sigma = e4 + z
    sigma_dot = -k4 * (sigma + k5 * sympy.nsimplify(slope) * sigma)
    z_dot = h4 * e4
    rhs = [e2 - k1 * e1 - h1 * c1, -e1 - k2 * e2 - h2 * c2 + g * e3, -g * e2 - k3 * e3 - h3 * c3 + e4,
           sigma_dot - z_dot, e1, e2, e3, z_dot]
    M = sympy.Matrix(rhs).jacobian([e1, e2, e3, e4, c1, c2, c3, z])
    poly = sympy.Poly((M - lam * sympy.eye(8)).det(), lam)
    roots = np.array([complex(r) for r in poly.nroots(n=30)])
    return roots[np.lexsort((roots.imag, roots.real))]


def assert_same_spectrum(got: np.ndarray, want: np.ndarray, rtol: float = 1e-8) -> None:
    assert len(got) == len(want)
    scale = max(1.0, float(np.max(np.abs(want))))
    for lam in want:  # every expected eigenvalue has a computed one next to it
        assert np.min(np.abs(got - lam)) <= rtol * scale, (lam, got)


# ---------------------------------------------------------------------------------------
# Closed form: a linear plant
# ---------------------------------------------------------------------------------------

@pytest.mark.slow
def test_linear_plant_eigenvalues_match_the_error_dynamics(linear):
    lin = L.closed_loop_linearization(linear, check=True)
    assert_same_spectrum(lin.eigenvalues, error_dynamics_eigenvalues(LINEAR_GAINS, 1.0 / PHI))
    assert np.allclose(lin.equilibrium, 0.0)
    assert lin.check_error < 1e-10
    assert lin.states == ("y", "dy", "a", "da", "chi1", "chi2", "chi3", "z")


def test_linear_plant_with_other_parameters_and_a_wide_layer_slope(linear):
    # kappa5/phi = 0.4: the boundary layer's slope is visibly in sigma's eigenvalue -kappa4 (1 + 0.4)
    over = {"g": 3.0, "kappa4": 2.0, "kappa5": 400.0, "eta1": 0.7}
    lin = L.closed_loop_linearization(linear, over)
    assert_same_spectrum(lin.eigenvalues, error_dynamics_eigenvalues({**LINEAR_GAINS, **over}, 1.0 / PHI))
    assert np.min(np.abs(lin.eigenvalues - (-2.0 * 1.4))) < 1e-9


@pytest.mark.slow
def test_tanh_and_sign_switching_enter_by_their_slope(sign_linear):
    tanh = L.closed_loop_linearization(synthesize(load_model_text(TANH_LINEAR)), {"kappa5": 500.0})
    assert_same_spectrum(tanh.eigenvalues, error_dynamics_eigenvalues({**LINEAR_GAINS, "kappa5": 500.0}, 1 / PHI))
    sign = L.closed_loop_linearization(sign_linear, check=True)
    assert_same_spectrum(sign.eigenvalues, error_dynamics_eigenvalues(LINEAR_GAINS, 0.0))
    assert sign.check_error < 1e-10
    assert "excluded" in " ".join(sign.notes)


def test_lqr_on_the_linear_plant(linear):
    lin = L.lqr_linearization(linear, check=True)
    assert lin.check_error < 1e-12
    g = 2.0
    A = np.array([[0, 1, 0, 0], [0, 0, g, 0], [0, 0, 0, 1], [0, 0, 0, 0]], dtype=float)
    B = np.array([[0], [0], [0], [1.0]])
    K = np.array(lqr_design(linear).K)
    assert np.allclose(lin.A, A - B @ K[None, :], rtol=0, atol=1e-12)
    assert_same_spectrum(lin.eigenvalues, np.linalg.eigvals(A - B @ K[None, :]), 1e-10)


# ---------------------------------------------------------------------------------------
# The shipped cart-pendulum
# ---------------------------------------------------------------------------------------

@pytest.mark.slow
def test_cart_pendulum_shipped_gains_reproduce_the_measured_eigenvalues(cart_lin, cart_synthesis):
    measured = [-12.6, -7.09, -4.72, -4.11, -0.66, -4.4e-3, -1.9e-4, -1.6e-5]  # issue 11
    lam = cart_lin.eigenvalues
    assert np.all(lam.imag == 0)
    for got, want in zip(lam.real, measured):
        digits = len(f"{abs(want):e}".split("e")[0].rstrip("0").replace(".", "")) or 1
        assert float(f"{got:.{digits - 1}e}") == pytest.approx(want, rel=1e-12), (got, want)
    # sign switching excluded: the z-sigma block gives exactly -eta4 and -kappa4
    gains = cart_synthesis.model.gains
    assert np.min(np.abs(lam + gains["eta4"])) < 1e-9 and np.min(np.abs(lam + gains["kappa4"])) < 1e-9
    assert cart_lin.check_error < 1e-10
    assert 6.2e4 < cart_lin.slowest_time_constant < 6.3e4  # about 17 hours
    assert cart_lin.smallest_damping_ratio == pytest.approx(1.0)
    assert cart_lin.slowest_mode()[1] == "chi3"


def test_cart_jacobian_matches_finite_differences_of_the_generated_module(cart_synthesis, cart_lin, cart_py):
    # kappa5 = 0 removes the sign term, which A excludes: the two Jacobians must be equal
    no_switch = L.closed_loop_linearization(cart_synthesis, {"kappa5": 0.0})
    assert np.allclose(no_switch.A, cart_lin.A, rtol=0, atol=1e-12 * np.max(np.abs(cart_lin.A)))
    m, M, l, g = (cart_synthesis.model.parameters[k] for k in ("m", "M", "l", "g"))
    eta4 = cart_synthesis.model.gains["eta4"]

    def field(W: np.ndarray) -> np.ndarray:  # W: (8, n), the loop with the plant written by hand
        out = cart_py.law(W[:4], W[4:7], W[7], None, {"kappa5": 0.0})
        x, dx, th, dth = W[:4]
        U = out["u"] + m * l * dth**2 * np.sin(th)
        Xi = 4 / 3 * (M + m) - m * np.cos(th) ** 2
        xdd = (-m * g * np.cos(th) * np.sin(th) + 4 / 3 * U) / Xi
        thdd = ((M + m) * g * np.sin(th) - np.cos(th) * U) / (l * Xi)
        return np.vstack([dx, xdd, dth, thdd, out["e"][:3], eta4 * out["e"][3]])
    h = 1e-6
    steps = h * np.eye(8)
    A_fd = (field(steps) - field(-steps)) / (2 * h)
    assert np.max(np.abs(A_fd - cart_lin.A)) < 1e-6 * np.max(np.abs(cart_lin.A))


def test_cart_lqr_linearization_has_the_riccati_poles(cart_synthesis):
    lin = L.lqr_linearization(cart_synthesis)
    assert_same_spectrum(lin.eigenvalues, lqr_design(cart_synthesis).poles, 1e-9)
    assert L.lqr_linearization(cart_synthesis, check=True).check_error < 1e-12 and lin.stable
    assert math.isnan(lin.check_error) and "check" not in lin.to_json()  # the run path does not check


def test_warning_and_json(cart_lin):
    text = L.slowest_mode_warning(cart_lin, 10.0)
    assert text and "6.25e+04 s" in text and "10 s" in text and "chi3" in text
    assert L.slowest_mode_warning(cart_lin, 1e5) is None
    data = json.loads(json.dumps(cart_lin.to_json(), allow_nan=False))
    assert len(data["eigenvalues"]) == 8 and len(data["A"]) == 8
    assert data["slowest_time_constant_s"] == pytest.approx(cart_lin.slowest_time_constant)
    assert data["eigenvalues"][-1]["dominant_state"] == "chi3" and data["stable"] is True


def test_a_missing_integrator_is_a_marginal_mode(linear):
    lin = L.closed_loop_linearization(linear, {"eta1": 0.0})  # chi1 integrates e1 but nothing reads it
    assert not lin.stable and math.isinf(lin.slowest_time_constant)
    assert np.min(np.abs(lin.eigenvalues)) < 1e-12
    assert "not asymptotically stable" in L.slowest_mode_warning(lin, 3.0)
    assert json.loads(json.dumps(lin.to_json(), allow_nan=False))["slowest_time_constant_s"] is None


def test_time_constants_and_damping_of_a_given_matrix():
    A = np.array([[-1.0, 2.0], [-2.0, -1.0]])  # -1 +- 2i
    lin = L.Linearization("test", ("a", "b"), np.zeros(2), 0.0, A, np.linalg.eigvals(A), "none", 0.0)
    assert lin.slowest_time_constant == pytest.approx(1.0)
    assert lin.smallest_damping_ratio == pytest.approx(1 / math.sqrt(5))
    assert L.slowest_mode_warning(lin, 0.5).count("1 s") == 1


# ---------------------------------------------------------------------------------------
# Constant disturbances
# ---------------------------------------------------------------------------------------

def cart_tilt_at_rest(p: dict[str, float], d: float) -> tuple[float, float]:
    """(theta*, U*) holding d on theta'' with the cart at rest, from the equations by hand."""
    m, M, l, g = p["m"], p["M"], p["l"], p["g"]

    def U_of(th):  # x'' = 0
        return 0.75 * m * g * math.cos(th) * math.sin(th)

    def thdd(th):
        Xi = 4 / 3 * (M + m) - m * math.cos(th) ** 2
        return ((M + m) * g * math.sin(th) - math.cos(th) * U_of(th)) / (l * Xi) + d
    th = scipy.optimize.brentq(thdd, -0.5, 0.5, xtol=1e-15)
    return th, U_of(th)


def test_cart_constant_disturbance_on_theta(cart_synthesis, cart_py):
    p = dict(cart_synthesis.model.parameters)
    th, U = cart_tilt_at_rest(p, 0.5)
    floor = -(4 * p["l"] / 3) * math.atanh(math.sin(th))  # G(theta*) - G(0), x1 = x - G(theta)
    ib = L.disturbance_steady_state(cart_synthesis, 0.5, "actuated")
    assert ib.e1 == pytest.approx(0.0, abs=1e-12)  # integral action: e1 = 0 exactly
    assert ib.offset_p2 == pytest.approx(th, abs=1e-12)
    assert ib.structural_floor == pytest.approx(floor, abs=1e-12)
    assert ib.offset_p1 == pytest.approx(floor, abs=1e-12)
    assert round(100 * floor, 1) == 1.2  # cm, as issue 11 says
    out = cart_py.law(np.array(ib.q), np.array(ib.chi), ib.z)  # the generated module at rest
    assert np.allclose(out["e"], 0.0, atol=1e-10) and out["u"] == pytest.approx(U, abs=1e-10)
    lqr = L.disturbance_steady_state(cart_synthesis, 0.5, "actuated", "lqr")
    K = np.array(lqr_design(cart_synthesis).K)  # at rest u = U = -(K1 x + K3 theta)
    assert lqr.offset_p1 == pytest.approx(-(U + K[2] * th) / K[0], abs=1e-10)
    assert lqr.offset_p2 == pytest.approx(th, abs=1e-12)
    assert lqr.structural_floor == pytest.approx(floor, abs=1e-12)
    assert lqr.e1 == pytest.approx(lqr.offset_p1 - floor, abs=1e-12)
    assert json.dumps(ib.to_json(), allow_nan=False)


def test_cart_disturbance_in_the_time_domain(cart_synthesis, tmp_path):
    r = L.disturbance_response(cart_synthesis, 0.5, "actuated", times=(5.0, 10.0, 30.0), workdir=tmp_path)
    assert r.status == "ok"
    # issue 11: 2.8 cm after 5 s, 2.5 cm after 30 s, e1 still 1.3 cm after 30 s
    assert round(100 * r.offset_p1[0], 1) == 2.8 and round(100 * r.offset_p1[2], 1) == 2.5
    assert round(100 * r.e1[2], 1) == 1.3
    assert r.e1[0] > r.e1[1] > r.e1[2] > 0  # creeping towards e1 = 0
    lqr = L.disturbance_response(cart_synthesis, 0.5, "actuated", "lqr", times=(10.0,))
    ss = L.disturbance_steady_state(cart_synthesis, 0.5, "actuated", "lqr")
    assert lqr.offset_p1[0] == pytest.approx(ss.offset_p1, rel=1e-5)
    assert lqr.e1[0] == pytest.approx(ss.e1, rel=1e-5)


@pytest.mark.slow
def test_shipped_robust_gains_reject_a_constant_disturbance_within_seconds(examples, tmp_path):
    """Issue 11, item 3: e1 = x1 - r under 1 mm within 10 s of 0.5 rad/s^2 on theta'', from rest,
    and the cart's offset then near its structural floor G(theta*) - G(0)."""
    robust = examples("cart_pendulum_robust")
    r = L.disturbance_response(robust, 0.5, "actuated", times=(10.0, 30.0), workdir=tmp_path)
    assert r.status == "ok"
    assert abs(r.e1[0]) < 1e-3 and abs(r.e1[1]) < 1e-4
    ss = L.disturbance_steady_state(robust, 0.5, "actuated")
    assert ss.e1 == pytest.approx(0.0, abs=1e-9)
    assert abs(r.offset_p1[0] - ss.structural_floor) < 2e-3
    assert ss.structural_floor == pytest.approx(ss.offset_p1, rel=1e-6)


@pytest.mark.parametrize("channel", L.CHANNELS)
def test_linear_plant_steady_states_in_closed_form(linear, channel):
    d, g = 0.1, 2.0
    ib = L.disturbance_steady_state(linear, d, channel)
    # p1'' = g p2 + d_unactuated, p2'' = U + d (actuated and matched: M22 = 1, M12 = 0)
    assert ib.e1 == pytest.approx(0.0, abs=1e-12) and ib.offset_p1 == pytest.approx(0.0, abs=1e-12)
    assert ib.offset_p2 == pytest.approx(-d / g if channel == "unactuated" else 0.0, abs=1e-12)
    assert ib.structural_floor == 0.0 and ib.regime == "smooth"
    A = np.array([[0, 1, 0, 0], [0, 0, g, 0], [0, 0, 0, 1], [0, 0, 0, 0]], dtype=float)
    B = np.array([[0], [0], [0], [1.0]])
    E = np.array([0, 1.0, 0, 0]) if channel == "unactuated" else np.array([0, 0, 0, 1.0])
    q = -np.linalg.solve(A - B @ np.array(lqr_design(linear).K)[None, :], E * d)
    lqr = L.disturbance_steady_state(linear, d, channel, "lqr")
    assert np.allclose(lqr.q, q, rtol=0, atol=1e-12)


def test_sign_switching_steady_states(sign_linear):
    d, k4 = 0.1, 3.0
    # kappa4 kappa5 = 3 > d: held on sigma = 0 (sliding), the equivalent input is -d
    s = L.disturbance_steady_state(sign_linear, d, "actuated", params={"kappa5": 1.0})
    assert s.regime == "sliding" and s.u == pytest.approx(-d, abs=1e-12) and s.z == pytest.approx(0, abs=1e-12)
    # kappa4 kappa5 < d: off sigma = 0, kappa4 (sigma + kappa5 sign(sigma)) = d (a = 0, b = 1 at rest)
    k5 = 1e-3
    s = L.disturbance_steady_state(sign_linear, d, "actuated", params={"kappa5": k5})
    assert s.regime == "smooth" and s.z == pytest.approx(d / k4 - k5, abs=1e-12)
    assert s.e1 == pytest.approx(0.0, abs=1e-12)


def test_user_mistakes_are_clear_errors(linear):
    with pytest.raises(L.LinearizationError, match="channel"):
        L.disturbance_steady_state(linear, 0.1, "sideways")
    with pytest.raises(L.LinearizationError, match="unknown parameter 'kapa1'"):
        L.closed_loop_linearization(linear, {"kapa1": 1.0})
    with pytest.raises(L.LinearizationError, match="controller"):
        L.disturbance_steady_state(linear, 0.1, "matched", "pid")


def test_linear_plant_settles_where_the_steady_state_says(linear, tmp_path):
    # with the plant's g overridden (law and plant alike), p2 holds d on p1'' at -d/g and e1 -> 0
    over = {"g": 3.0}
    ss = L.disturbance_steady_state(linear, 0.1, "unactuated", params=over)
    r = L.disturbance_response(linear, 0.1, "unactuated", times=(250.0,), workdir=tmp_path, params=over)
    assert ss.offset_p2 == pytest.approx(-0.1 / 3.0, abs=1e-12)
    assert r.status == "ok" and r.offset_p2[0] == pytest.approx(ss.offset_p2, rel=1e-4)
    assert abs(r.e1[0]) < 1e-5
