"""The sampled closed loop: integrator, sampling, backends, the benchmark, divergence."""

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
from sympy_oracle import SympyController

from ibismc_sym.controllers.ibismc import make_controller
from ibismc_sym.core.interface import Status
from ibismc_sym.model.loading import load_model
from ibismc_sym.simulation import closed_loop as S
from ibismc_sym.simulation.plant import Plant
from ibismc_sym.synthesis.stages import synthesize

ROOT = Path(__file__).resolve().parents[1]
MODELS = Path(__file__).resolve().parent / "models"


@pytest.fixture(scope="module")
def linear():
    return synthesize(load_model(str(MODELS / "sim_linear.yaml")))


@pytest.fixture(scope="module")
def cart(sim_cart):
    return sim_cart


@pytest.fixture(scope="module")
def example(cart_synthesis):
    return cart_synthesis


def _linear_law(ctrl):
    """Coefficients of (e1..e4, U) in w = (x1..x4, chi1..3, z) at ref = 0 (the law is linear)."""
    def at(w):
        return np.array(ctrl._law(*w, 0.0, 0.0, 0.0, 0.0, 0.0, *ctrl._p, *ctrl._g)[:5], dtype=float)
    base = at(np.zeros(8))
    assert np.allclose(base, 0.0)
    return np.stack([at(np.eye(8)[i]) for i in range(8)], axis=1)  # (5, 8)


def test_linear_plant_matches_the_exact_sampled_response(linear):
    """p1'' = g p2, p2'' = U under the (linear) law: exact ZOH discretization vs the simulation."""
    ctrl = SympyController(linear)
    F = _linear_law(ctrl)
    # the law is linear: check it at a random point
    w = np.random.default_rng(0).normal(size=8)
    assert np.allclose(F @ w, ctrl._law(*w, 0, 0, 0, 0, 0, *ctrl._p, *ctrl._g)[:5], atol=1e-10)
    g = linear.model.parameters["g"]
    h = linear.model.simulation.controller_period
    A = np.array([[0, 1, 0, 0], [0, 0, g, 0], [0, 0, 0, 1], [0, 0, 0, 0]], float)
    B = np.array([0, 0, 0, 1.0])
    M = np.zeros((5, 5))
    M[:4, :4], M[:4, 4] = A * h, B * h
    E = scipy.linalg.expm(M)
    Ad, Bd = E[:4, :4], E[:4, 4]
    eta4 = linear.model.gains["eta4"]
    q = np.array(S.initial_state(linear))
    chi, z = np.zeros(3), 0.0
    z = -(F[3] @ np.r_[q, chi, 0.0])
    n = int(round(linear.model.simulation.duration / h))
    exact = [q.copy()]
    for _ in range(n):
        w = np.r_[q, chi, z]
        e1, e2, e3, e4, U = F @ w
        chi = chi + h * np.array([e1, e2, e3])
        z = z + h * eta4 * e4
        q = Ad @ q + Bd * U
        exact.append(q.copy())
    exact = np.array(exact)
    res = S.simulate(linear, ctrl, substeps=4)
    assert res.status == "ok" and res.q.shape == exact.shape
    assert np.max(np.abs(res.q - exact)) < 1e-9
    # sampling matters: the same law evaluated on a 10x faster clock gives a visibly different run
    fast = S.simulate(linear, SympyController(linear), period=h / 10)
    assert np.max(np.abs(fast.q[::10] - exact)) > 1e-6


@pytest.mark.slow
def test_rk4_matches_solve_ivp_on_the_same_held_input(cart):
    res = S.simulate(cart, SympyController(cart), duration=0.5)
    plant = Plant(cart, kernel="python")
    h = cart.model.simulation.controller_period
    q = np.array(res.q[0])
    worst = 0.0
    for k in range(len(res.t) - 1):
        sol = scipy.integrate.solve_ivp(lambda t, y: plant.rhs(y, res.u[k], t), (res.t[k], res.t[k] + h), q,
                                        method="DOP853", rtol=1e-11, atol=1e-12)
        q = sol.y[:, -1]
        worst = max(worst, float(np.max(np.abs(q - res.q[k + 1]))))
    assert worst < 1e-8


def test_c_and_python_plant_kernels_agree(cart):
    q = (0.2, 0.1, 0.7, -0.3)
    pc, pp = Plant(cart, kernel="c"), Plant(cart, kernel="python")
    assert pc.kernel == "c" and pp.kernel == "python"
    a, b = np.array(pc.period(q, 12.5, 0.3, 1e-3)), np.array(pp.period(q, 12.5, 0.3, 1e-3))
    assert np.max(np.abs(a - b)) < 1e-14
    assert np.max(np.abs(a - np.array(q))) > 1e-5


def _codegen_backends():
    out = ["python", "casadi"]
    try:
        from ibismc_sym.codegen import cloader  # noqa: F401
        out.append("c")
    except ImportError:
        pass
    return out


@pytest.mark.slow
def test_backends_agree_on_a_10s_closed_loop(cart, tmp_path):
    ref = S.simulate(cart, SympyController(cart))
    assert ref.status == "ok"
    for backend in _codegen_backends():
        ctrl = make_controller(cart, backend, tmp_path / backend)
        res = S.simulate(cart, ctrl)
        assert res.status == "ok", (backend, res.message)
        assert res.q.shape == ref.q.shape
        assert np.max(np.abs(res.q - ref.q)) < 1e-9, backend
        assert np.max(np.abs(res.u - ref.u)) < 1e-9 * 100, backend


def test_unknown_backend_is_refused(cart):
    with pytest.raises(ValueError, match="unknown backend"):
        make_controller(cart, "fortran")


def test_benchmark_settles_from_the_papers_start_with_the_shipped_gains(example):
    from ibismc_sym.simulation.metrics import run_metrics
    m = example.model
    assert m.simulation.initial["theta"] == pytest.approx(math.pi / 4)
    res = S.simulate(example, SympyController(example))
    out = run_metrics(res)
    assert res.status == "ok", res.message
    assert out["settled"]
    assert out["p1"]["settling_time"] <= 3.12 and out["p2"]["settling_time"] <= 2.04


def test_published_gains_are_reported_as_leaving(cart):
    from ibismc_sym.reports.simulation_report import PUBLISHED_GAINS
    res = S.simulate(cart, SympyController(cart, PUBLISHED_GAINS))
    assert res.status in (S.RUN_LEFT_DOMAIN, S.RUN_FAULT)
    assert res.end_time < 1.0
    assert str(round(res.end_time, 3))[:3] in res.message


def test_a_diverging_model_is_reported_as_diverged():
    s = synthesize(load_model(str(MODELS / "sim_diverging.yaml")))
    res = S.simulate(s, SympyController(s))
    assert res.status == S.RUN_DIVERGED
    assert 0 < res.end_time < 1.0
    assert "not finite" in res.message and f"{res.end_time:.4f}" in res.message
    assert res.t[-1] == pytest.approx(res.end_time)


def test_saturation_recomputes_U_and_stops_the_integrators(cart):
    ctrl = SympyController(cart, {"u_limit": 5.0})
    q = S.initial_state(cart)
    ctrl.reset(q)
    z0 = ctrl.z
    u = ctrl.step(q, dt=1e-3)
    assert abs(u) == 5.0 and ctrl.status == int(Status.SATURATED)
    assert ctrl.z == z0 and ctrl.chi == [0.0, 0.0, 0.0]
    p = cart.model.parameters
    assert ctrl.U == pytest.approx(u + p["m"] * p["l"] * q[3] ** 2 * math.sin(q[2]))


def test_progress_is_silent_off_a_terminal(cart, capsys):
    S.simulate(cart, SympyController(cart), duration=0.05, progress=True)
    assert capsys.readouterr().err == ""


@pytest.mark.slow
def test_simulate_and_report_writes_deterministic_outputs(cart, tmp_path):
    import json

    from ibismc_sym.pipeline import simulate_and_report
    outs = []
    for run in ("a", "b"):
        folder = tmp_path / run / cart.model.name
        # the C backend's all-C loop where a compiler works: the Python one is held to it elsewhere
        data = simulate_and_report(cart, folder, backend="auto", progress=False)
        outs.append(folder)
        assert set(data["controllers"]) == {"ibismc", "sosmc", "lqr"}
        for name, c in data["controllers"].items():
            assert {"settled", "status", "p1", "p2", "u"} <= set(c) and "stable" not in c
            assert set(c["p1"]) == {"rise_time", "settling_time", "overshoot_percent", "undershoot_percent", "peak",
                                    "peak_time", "max_value", "max_value_time", "min_value", "iae", "itae",
                                    "final_abs_error"}
            assert set(c["u"]) == {"max_abs", "total_variation", "rms"}
        assert data["controllers"]["ibismc"]["settled"]
        assert data["published_gains"]["settled"] is False
        assert data["settings"]["step_metrics"]["settling_band"] == 0.02
        assert json.loads((folder / "metrics.json").read_text()) == data
    a, b = outs
    names = sorted(p.name for p in a.iterdir() if p.suffix in (".json", ".md", ".png"))
    assert {"metrics.json", "report.md", "x_position.png", "theta_angle.png", "control_input.png",
            "sliding_and_errors.png", "published_gains.png"} <= set(names)
    for n in ("metrics.json", "report.md"):
        assert (a / n).read_bytes() == (b / n).read_bytes(), n
    report = (a / "report.md").read_text()
    assert "Table 1" in report and "| settling time (s) | 8.752 | 3.1214 |" in report
    assert "stepinfo" in report and "SOSMC" in report
    assert "issue" not in report.lower()
    assert '| "peak overshoot": largest value (m, deg) | 0.6159 | 0.5477 |' in report
    assert "## Sample rate" in report and "carries to the sampled loop for every period up to" in report
    assert "the model's period is 0.001 s" in report and "| IBISMC |" in report.split("## Sample rate")[1]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tora", "ball_and_beam", "inertia_wheel_pendulum"])
def test_every_other_bundled_example_settles_with_its_shipped_gains(examples, name):
    """The examples a user copies from must work: both outputs settled (2 % band)."""
    from ibismc_sym.simulation.metrics import run_metrics
    s = examples(name)
    res = S.simulate(s, SympyController(s))
    assert res.status == "ok", res.message
    out = run_metrics(res)
    assert out["settled"]
    assert out["p1"]["settling_time"] < s.model.simulation.duration
    assert out["p2"]["settling_time"] < s.model.simulation.duration


def test_the_report_of_a_run_without_a_disturbance_or_baselines_has_no_section_for_them(tmp_path):
    """report.md shows what the run had: no disturbance line, no robustness condition against a
    disturbance, no SOSMC* note, no tracking line; and it names "settled" for what it is."""
    from ibismc_sym.pipeline import simulate_and_report
    s = synthesize(load_model(str(MODELS / "sim_linear.yaml")))
    data = simulate_and_report(s, tmp_path, backend="python", compare=(), progress=False)
    report = (tmp_path / "report.md").read_text()
    assert data["settings"]["disturbance"] == {}
    for absent in ("disturbance:", "Robustness condition", "SOSMC", "tracking", "issue", "| stable |"):
        assert absent not in report, absent
    assert "| controller | settled | status | ended at (s) |" in report
    assert "| SettlingTime, 2 % band (s) |" in report and "% of the initial deviation" in report
