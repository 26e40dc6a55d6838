"""The NMPC baseline: its terminal cost, its bound, its engine runs against a direct loop, failures recorded.

Short horizons and runs keep this in the fast tier; the comparisons are bench/bench_nmpc.py.
"""

import math

import casadi
import numpy as np
import pytest
import scipy.linalg

from ibismc_sym.controllers.nmpc import NmpcController
from ibismc_sym.controllers.nmpc_problem import NmpcOptions, NmpcProblem
from ibismc_sym.core.interface import Status
from ibismc_sym.simulation import closed_loop as S
from ibismc_sym.simulation.nmpc_engine import NmpcEngine
from ibismc_sym.simulation.plant import ExtraAcceleration, Plant
from ibismc_sym.synthesis.lqr import lqr_design, plant_linearization, riccati_cost

SHORT = NmpcOptions(horizon=8, period=0.05)
BAND = (0.02, 0.05, 0.0175, 0.05)


@pytest.fixture(scope="module")
def problem(cart_synthesis):
    return NmpcProblem(cart_synthesis, SHORT)


def test_terminal_cost_is_the_lqr_riccati_matrix(cart_synthesis, problem):
    d = lqr_design(cart_synthesis)
    A, B = plant_linearization(cart_synthesis)
    Q, R = np.diag(d.weights.Q), np.array([[d.weights.R]])
    P = riccati_cost(cart_synthesis)
    assert np.allclose(A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T @ P) + Q, 0, atol=1e-8 * np.abs(P).max())
    assert np.allclose(problem.terminal, scipy.linalg.solve_continuous_are(A, B, Q, R), rtol=1e-12, atol=0)
    # the LQR's gain is R^-1 B' P of the same P, and the stage cost is the LQR's weights
    assert np.allclose(np.linalg.solve(R, B.T @ P).ravel(), d.K, rtol=1e-9)
    assert np.array_equal(problem.Q, Q) and problem.R == d.weights.R
    # and the NLP's cost at a horizon of zero error but x_N is x_N' P x_N
    xN = np.array([0.01, -0.02, 0.03, 0.01])
    w = np.zeros(problem.n_w)
    w[-4:] = xN
    J = casadi.Function("J", [problem.nlp["x"], problem.nlp["p"]], [problem.nlp["f"]])
    f = float(J(w, np.r_[np.zeros(8), problem.nominal]))
    assert math.isclose(f, xN @ problem.terminal @ xN, rel_tol=1e-12)


def test_the_input_bound_holds_and_saturation_is_marked(cart_synthesis, problem):
    ctrl = NmpcController(problem, {"u_limit": 5.0})
    res = S.simulate(cart_synthesis, ctrl, duration=0.5, period=SHORT.period)
    assert np.all(np.abs(res.u) <= 5.0)
    sat = (res.ctrl_status & int(Status.SATURATED)) != 0
    assert sat.any() and np.allclose(np.abs(res.u[sat]), 5.0)
    # with 5 N the domain cannot be held from this start: the infeasible solves are each counted
    # and marked, and the bound still holds on the fallback's input
    assert ctrl.run.failed == np.count_nonzero(res.ctrl_status & int(Status.FALLBACK))


def test_engine_runs_are_the_direct_loop(cart_synthesis, problem):
    """The engine's NMPC runs against simulate's Python loop with the same NMPC: the same solves,
    the same plant, the metrics recomputed from the samples."""
    from test_batch import _expected

    engine = NmpcEngine(cart_synthesis, problem=problem)
    pn = list(engine.plant_param_names)
    plant = np.tile(engine.runs().plant_params[0], (3, 1))
    plant[1, pn.index("m")] *= 1.2  # parameter error: the NMPC keeps its nominal model
    q0 = np.array([[0.2, 0.0, 0.6, 0.0], [0.1, 0.0, -0.4, 0.2], [-0.3, 0.0, 0.3, 0.0]])
    runs = engine.runs(q0=q0, plant_params=plant, duration=1.0, accel_p2=[0, 0, 0.8], accel_t_on=[0, 0, 0.3])
    got = engine.run(runs, settle_band=BAND, rms_after=0.5)
    assert got.backend == "numpy" and got.solves is not None
    assert np.all(got.solves.n_solves == got.n_samples) and got.solves.times.size == got.solves.n_solves.sum()
    for i in range(len(runs)):
        extra = ExtraAcceleration(runs.accel_p1[i], runs.accel_p2[i], runs.accel_matched[i], runs.accel_t_on[i])
        pl = Plant(cart_synthesis, int(runs.substeps[i]), dict(zip(pn, runs.plant_params[i])), kernel="python",
                   extra_acceleration=extra)
        ctrl = NmpcController(problem)
        res = S.simulate(cart_synthesis, ctrl, duration=1.0, period=float(runs.period[i]), plant=pl, fused=False,
                         initial=dict(zip(cart_synthesis.model.state_names, runs.q0[i])))
        want = _expected(res, BAND, 0.5, float(runs.period[i]))
        want.pop("e1_final")
        for key, value in want.items():
            g, w = np.asarray(getattr(got, key)[i], dtype=float), np.asarray(value, dtype=float)
            assert np.allclose(g, w, rtol=1e-9, atol=1e-9, equal_nan=True), (i, key, g, w)
        assert got.solves.n_failed[i] == ctrl.run.failed == 0


def test_a_failed_solve_is_recorded_never_hidden(cart_synthesis):
    """IPOPT stopped at one iteration cannot converge from a far start: every such solve is
    counted, marked FALLBACK at its sample, and the run still goes through the engine."""
    pb = NmpcProblem(cart_synthesis, NmpcOptions(horizon=8, period=0.05, max_iter=1))
    engine = NmpcEngine(cart_synthesis, problem=pb)
    res = engine.run(engine.runs(q0=[0.2, 0.0, 0.6, 0.0], duration=0.3), settle_band=BAND)
    st = res.solves
    assert st.n_failed[0] > 0 and st.summary()["failed"] == st.n_failed[0]
    assert "Maximum_Iterations_Exceeded" in st.messages
    ctrl = NmpcController(pb)
    r = S.simulate(cart_synthesis, ctrl, duration=0.3, period=0.05)
    assert ctrl.run.failed == st.n_failed[0]
    assert np.any(r.ctrl_status & int(Status.FALLBACK))


def test_the_command_line_names_the_nmpc_variants():
    import argparse

    from ibismc_sym.cli import _compare_list, _nmpc_list
    assert _compare_list("lqr,nmpc,nmpc-rti") == ("lqr", "nmpc", "nmpc-rti")
    assert _nmpc_list("nmpc-rti") == ("nmpc-rti",)
    with pytest.raises(argparse.ArgumentTypeError, match="nmpc, nmpc-rti"):
        _nmpc_list("lqr")
