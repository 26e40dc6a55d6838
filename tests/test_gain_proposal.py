"""The gains the synthesis proposes where the model file gives none: the LQR's targets, the poles
placed (checked on the generated code's own linearization), the run from the file's start, the one
source of LQR weights, and the structure's reach."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from synth_models import CART, variant

from ibismc_sym.core.errors import ModelError
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.model.loading import load_model_text
from ibismc_sym.model.types import LQRSettings
from ibismc_sym.synthesis.gain_placement import choose_six, exact_solutions, structured_polynomial
from ibismc_sym.synthesis.gain_proposal import PLACED_TOLERANCE
from ibismc_sym.synthesis.lqr import lqr_design, lqr_weights, plant_linearization

ROOT = Path(__file__).resolve().parents[1]
FLAGSHIP = (ROOT / "examples" / "cart_pendulum.yaml").read_text()
# the flagship without its gains: the design section keeps its case, LQR weights and switching
NO_GAINS = re.sub(r"\n  gains: \{[^}]*\}", "", FLAGSHIP)


def _matched_distance(achieved, targets) -> float:
    """The largest |achieved - target| / |target| over the best one-to-one matching."""
    a, t = np.asarray(achieved, dtype=complex), np.asarray(targets, dtype=complex)
    cost = np.abs(a[:, None] - t[None, :]) / np.abs(t)[None, :]
    rows, cols = scipy.optimize.linear_sum_assignment(cost)
    return float(np.max(cost[rows, cols]))


@pytest.fixture(scope="module")
def proposed():
    from ibismc_sym.synthesis.stages import synthesize
    assert "gains:" not in NO_GAINS.split("design:")[1].split("reference:")[0]
    return synthesize(load_model_text(NO_GAINS, str(ROOT / "examples" / "cart_pendulum_no_gains.yaml")))


def test_absent_gains_and_gains_auto_are_the_same_model():
    absent = load_model_text(NO_GAINS, "a.yaml")
    auto = load_model_text(NO_GAINS.replace("  case: II\n", "  case: II\n  gains: auto\n"), "a.yaml")
    assert absent.gains_source == auto.gains_source == "auto" and dict(absent.gains) == {}
    assert auto == absent


def test_gains_that_are_neither_a_mapping_nor_auto_are_refused_at_their_line():
    text = NO_GAINS.replace("  case: II\n", "  case: II\n  gains: automatic\n")
    with pytest.raises(ModelError) as err:
        load_model_text(text, "m.yaml")
    line = text.splitlines().index("  gains: automatic") + 1
    assert f"m.yaml:{line}:" in str(err.value) and "auto" in str(err.value)


def test_case_one_without_gains_is_refused_with_what_to_give():
    text = variant(NO_GAINS, ("case: II", "case: I"), ("reference: {x: 0}", "reference: {theta: 0}"))
    with pytest.raises(ModelError, match="case I needs its gains"):
        load_model_text(text, "m.yaml")


def test_lqr_weights_name_the_models_coordinates():
    text = variant(CART, ("  case: II\n", "  case: II\n  lqr: {Q: {x: 1, thta: 2}, R: 0.5}\n"))
    text = re.sub(r"\n  lqr: \{Q: \{x: 10[^\n]*", "", text)  # the model's own weights, stated once
    with pytest.raises(ModelError, match="'thta' is not a coordinate or velocity.*theta"):
        load_model_text(text, "m.yaml")


def test_absent_weights_follow_brysons_rule_from_the_bands_and_the_limit():
    text = re.sub(r"\n  lqr: \{[^\n]*", "", FLAGSHIP)
    m = load_model_text(text, "m.yaml")
    w = lqr_weights(m)
    bands = m.scenarios.bands  # the file's: x 0.02, dx 0.05, theta 0.0175, dtheta 0.05
    assert w.Q == pytest.approx(tuple(1.0 / bands[n] ** 2 for n in m.state_names))
    assert w.R == pytest.approx(1.0 / m.input_limit ** 2)
    given = load_model_text(variant(text, ("  case: II\n", "  case: II\n  lqr: {Q: {theta: 7}}\n")), "m.yaml")
    assert lqr_weights(given).Q[2] == 7.0 and lqr_weights(given).Q[0] == w.Q[0]


def test_design_lqr_weights_change_the_lqr_baselines_gain(cart_synthesis):
    s = cart_synthesis
    other = LQRSettings(Q={"x": 1.0, "dx": 2.0, "theta": 30.0, "dtheta": 0.5}, R=0.2)
    s2 = dataclasses.replace(s, model=dataclasses.replace(s.model, lqr=other))
    K1, K2 = np.array(lqr_design(s).K), np.array(lqr_design(s2).K)
    assert not np.allclose(K1, K2, rtol=1e-3)
    A, B = plant_linearization(s)  # the Riccati equation solved here, with the file's weights
    P = scipy.linalg.solve_continuous_are(A, B, np.diag([1.0, 2.0, 30.0, 0.5]), np.array([[0.2]]))
    assert np.allclose(K2, (B.T @ P).ravel() / 0.2, rtol=1e-9)
    P1 = scipy.linalg.solve_continuous_are(A, B, np.diag([10.0, 1.0, 100.0, 1.0]), np.array([[0.01]]))
    assert np.allclose(K1, (B.T @ P1).ravel() / 0.01, rtol=1e-9)  # the flagship's stated weights


def test_the_structures_polynomial_and_its_jacobian():
    g, coupling = np.array([1.2, 0.7, 3.1, 2.0, 0.4, 5.0]), 9.81
    P, J = structured_polynomial(coupling, g)
    # the 6x6 block at the linear level (docs/method.md, the certificate's identities), independently
    k, h = g[:3], g[3:]
    Ae = np.array([[-k[0], 1, 0], [-1, -k[1], coupling], [0, -coupling, -k[2]]])
    M = np.block([[Ae, -np.diag(h)], [np.eye(3), np.zeros((3, 3))]])
    assert np.allclose(P, np.real(np.poly(np.linalg.eigvals(M))), rtol=1e-10)
    for i in range(6):
        dg = np.zeros(6)
        dg[i] = 1e-6 * g[i]
        fd = (structured_polynomial(coupling, g + dg)[0] - structured_polynomial(coupling, g - dg)[0]) / (2 * dg[i])
        assert np.allclose(J[:, i], fd, rtol=1e-6, atol=1e-8)
    assert P[2] >= coupling ** 2 + 1  # the s^4 floor no positive gains go below


def test_exact_solutions_place_six_poles_and_choose_six_moves_a_pair_the_structure_cannot_reach():
    coupling = 9.81
    six = np.roots(structured_polynomial(coupling, np.array([2.0, 0.5, 15.0, 3.0, 10.0, 12.0]))[0])
    solutions, best, _ = exact_solutions(coupling, six)
    assert solutions and best < 1e-10
    for sol in solutions:
        assert _matched_distance(np.roots(structured_polynomial(coupling, sol)[0]), six) < 1e-6
    slow = np.array([-1.5 + 0.4j, -1.5 - 0.4j, -1.3 + 1.1j, -1.3 - 1.1j, -0.8 + 1.6j, -0.8 - 1.6j, -8.6 + 3.6j,
                     -8.6 - 3.6j])
    chosen = choose_six(slow[np.argsort(np.abs(slow))], coupling, 200.0)
    assert chosen.exact and chosen.moved is None  # the LQR's fast pair stays, a slow one is left out
    assert np.any(np.isclose(chosen.six, -8.6 + 3.6j))
    too_slow = np.array([-1.0 + 2.4j, -1.0 - 2.4j, -2.0 + 1.6j, -2.0 - 1.6j, -2.7, -2.9 + 1.1j, -2.9 - 1.1j, -1800.0])
    chosen = choose_six(too_slow[np.argsort(np.abs(too_slow))], coupling, 200.0)
    assert chosen.exact and chosen.moved is not None and np.max(np.abs(chosen.six)) < 200.0
    assert np.real(np.poly(chosen.six))[2] > coupling ** 2 + 1


def test_proposed_gains_place_the_eight_poles_on_the_generated_codes_linearization(proposed):
    from ibismc_sym.analysis.linearization import closed_loop_linearization
    p = proposed.gain_proposal
    assert proposed.model.gains_source == "proposed" and p.placed
    assert set(p.gains) == set(GAIN_NAMES) and dict(proposed.model.gains) == p.gains
    assert len(p.targets) == 8 and p.roles[6:] == ("sigma", "z")
    # the targets are the LQR's own poles but for the two sigma's and z's replace
    lqr = list(p.lqr_poles)
    for t in p.targets[:6]:
        assert min(abs(t - v) for v in lqr) < 1e-9 * abs(t)
    # the analysis's linearization differentiates the generated CasADi law: an independent Jacobian
    lin = closed_loop_linearization(proposed)
    assert _matched_distance(lin.eigenvalues, p.targets) <= PLACED_TOLERANCE
    assert p.achieved == pytest.approx(p.targets, rel=PLACED_TOLERANCE)


def test_proposed_gains_settle_the_flagship_from_its_start(proposed):
    from ibismc_sym.controllers import make_controller
    from ibismc_sym.simulation.closed_loop import simulate
    from ibismc_sym.simulation.metrics import run_metrics
    res = simulate(proposed, make_controller(proposed, "c"))
    m = run_metrics(res)
    assert res.status == "ok" and m["settled"], m  # within 2 % of the start's error over the last dwell
