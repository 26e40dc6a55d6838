"""The plant and the generated controller as python-control systems (ibismc_sym.analysis.control_systems):
A, B against finite differences of the plant; the sampled closed loop against the simulation, sample
for sample; the continuous closed loop's linearization against the analysis layer's (CasADi)."""

from __future__ import annotations

import numpy as np
import pytest
from synth_models import ROOT

from ibismc_sym.analysis import control_systems as cs
from ibismc_sym.analysis.linearization import closed_loop_linearization
from ibismc_sym.controllers import make_controller
from ibismc_sym.model.loading import load_model
from ibismc_sym.simulation.closed_loop import simulate
from ibismc_sym.simulation.plant import Plant
from ibismc_sym.synthesis import conditions
from ibismc_sym.synthesis.stages import synthesize

control = pytest.importorskip("control")


def test_linearize_is_the_plants_jacobian_at_rest(cart_synthesis):
    lin = cs.linearize(cart_synthesis)
    plant = Plant(cart_synthesis, kernel="python", with_disturbance=False)
    h = 1e-6
    A = np.column_stack([(plant.rhs(h * e, 0.0, 0.0) - plant.rhs(-h * e, 0.0, 0.0)) / (2 * h) for e in np.eye(4)])
    B = (plant.rhs(np.zeros(4), h, 0.0) - plant.rhs(np.zeros(4), -h, 0.0)) / (2 * h)
    assert np.allclose(lin.A, A, rtol=1e-7, atol=1e-9) and np.allclose(lin.B[:, 0], B, rtol=1e-7, atol=1e-9)
    ss = lin.statespace()
    assert ss.state_labels == ["x", "dx", "theta", "dtheta"] and ss.input_labels == ["u"]
    assert ss.output_labels == ["x", "theta"]
    assert np.allclose(np.sort_complex(ss.poles()), np.sort_complex(np.linalg.eigvals(A)), atol=1e-6)
    assert np.linalg.matrix_rank(control.ctrb(lin.A, lin.B)) == 4  # the cart-pole is controllable at rest


def test_the_sampled_closed_loop_is_the_simulations(cart_synthesis):
    """control.input_output_response of the generated step against the RK4 plant, sampled at the
    controller's period: the simulation's loop, to the last bit."""
    h = cart_synthesis.model.simulation.controller_period
    n = 250
    x0 = np.concatenate([conditions.initial_state(cart_synthesis), cs.controller_initial_state(cart_synthesis)])
    response = control.input_output_response(cs.closed_loop_system(cart_synthesis, h), np.arange(n + 1) * h, 0, x0)
    run = simulate(cart_synthesis, make_controller(cart_synthesis, "python"), duration=n * h, fused=False)
    assert response.states.shape == (8, n + 1)
    assert np.array_equal(response.states[:4], run.states)
    assert np.array_equal(response.outputs[4], run.inputs)


def test_the_continuous_closed_loop_linearizes_as_the_analysis_says():
    """python-control's finite-difference linearization of the continuous loop (plant and law with
    its four integrators) at rest: the eigenvalues the analysis layer finds with CasADi."""
    s = synthesize(load_model(ROOT / "tests" / "models" / "sim_linear.yaml"))
    loop = cs.closed_loop_system(s)
    assert loop.nstates == 8 and loop.output_labels == ["y", "dy", "a", "da", "u"]
    lin = control.linearize(loop, np.zeros(8), [])
    ours = np.sort_complex(np.linalg.eigvals(lin.A))
    expected = np.sort_complex(closed_loop_linearization(s).eigenvalues)
    assert np.allclose(ours, expected, rtol=1e-5, atol=1e-6), (ours, expected)
    # and its run from the model's start is the sampled simulation's to within the sampling's effect
    # (first order in the 10 ms period: 3.4e-3 of a start of 0.5)
    x0 = np.concatenate([conditions.initial_state(s), cs.controller_initial_state(s)])
    run = simulate(s, make_controller(s, "python"), fused=False)
    response = control.input_output_response(loop, run.t, 0, x0)
    assert np.max(np.abs(response.states[:4] - run.states)) < 1e-2 * np.max(np.abs(run.states))
