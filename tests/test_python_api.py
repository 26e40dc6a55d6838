"""The Python API a notebook uses: a model from a path, text or a dict; arrays states x time; status
as named flags; dt required; the estimator's measured step; the rich display; velocities as dots."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from ruamel.yaml import YAML
from synth_models import ROOT
from test_estimator import _sensors

import ibismc_sym
from ibismc_sym.controllers import make_controller
from ibismc_sym.core.errors import ModelError
from ibismc_sym.core.interface import STATUS_MEMBERS, Status
from ibismc_sym.model.loading import load_model, model_text
from ibismc_sym.reports.synthesis_report import derivation_markdown
from ibismc_sym.simulation.closed_loop import simulate
from ibismc_sym.simulation.sensing import estimator_module, sensing_for

EXAMPLE = ROOT / "examples" / "cart_pendulum.yaml"


def _same_model(a, b) -> None:
    assert (a.name, a.state_names, dict(a.parameters), a.case, dict(a.gains)) == \
        (b.name, b.state_names, dict(b.parameters), b.case, dict(b.gains))
    assert list(a.parameters) == list(b.parameters)  # the file's order: the generated code's
    for key in ("M11", "M12", "M21", "M22", "physical_input_expr", "reference"):
        assert getattr(a, key) == getattr(b, key), key


def test_a_model_from_a_path_text_or_dict_is_the_same_model():
    from_path = load_model(EXAMPLE)
    text = EXAMPLE.read_text()
    from_text = load_model(text)
    data = YAML(typ="safe").load(text)
    data["parameters"]["m"] = np.float64(data["parameters"]["m"])  # a notebook's numbers are numpy's
    from_dict = ibismc_sym.load_model(data)
    _same_model(from_path, from_text)
    _same_model(from_path, from_dict)
    assert (from_path.path, from_text.path, from_dict.path) == (str(EXAMPLE), "<string>", "<dict>")


def test_a_dict_keeps_its_strings_and_its_problems_their_line():
    data = YAML(typ="safe").load(EXAMPLE.read_text())
    data["description"] = "on"  # YAML 1.1 reads a bare `on` as true: a dict's string stays a string
    assert load_model(data).description == "on"
    data["dynamics"]["x"]["drift"] = "-m*g*cos(thetaa)"
    with pytest.raises(ModelError) as e:
        load_model(data)
    (problem,) = e.value.problems
    assert problem.file == "<dict>" and problem.where == "dynamics.x.drift"
    assert "did you mean 'theta'" in problem.message
    assert "thetaa" in model_text(data).splitlines()[problem.line - 1]  # the line of the text the dict became
    data["dynamics"]["x"]["drift"] = object()
    with pytest.raises(ModelError, match="a object cannot be a model file's value") as e:
        load_model(data)
    assert e.value.problems[0].where == "dynamics.x.drift"


def test_the_generated_module_names_its_status_flags_and_requires_dt(cart_py):
    assert {m.name: int(m) for m in cart_py.Status.__members__.values()} == \
        {m.name: int(m) for m in STATUS_MEMBERS}
    c = cart_py.Controller({"u_limit": 5.0})
    assert c.reset([0.2, 0.0, 0.7, 0.0]) is cart_py.Status.OK
    with pytest.raises(TypeError, match="needs dt"):
        c.step([0.2, 0.0, 0.7, 0.0])
    c.step([0.2, 0.0, 0.7, 0.0], None, 1e-3)
    assert isinstance(c.status, cart_py.Status) and cart_py.Status.SATURATED in c.status
    assert c.status == cart_py.STATUS_SATURATED and c.status.name == "SATURATED"


@pytest.mark.parametrize("backend", ["python", "c"])
def test_the_backends_and_a_run_report_status_by_name(cart_synthesis, backend):
    ctrl = make_controller(cart_synthesis, backend, params={"u_limit": 50.0})
    res = simulate(cart_synthesis, ctrl, duration=0.05, fused=False)
    assert isinstance(ctrl.status, Status)
    n = len(res.t)
    # python-control's layout: states x time, the same samples as the record's rows
    assert res.states.shape == (4, n) and np.array_equal(res.states, res.q.T)
    assert res.outputs.shape == (2, n) and np.array_equal(res.outputs[1], res.q[:, 2])
    assert np.array_equal(res.inputs, res.u) and np.array_equal(res.time, res.t)
    assert res.errors.shape == (4, n) and res.regular_state.shape == (4, n) and res.reference.shape == (5, n)
    assert [int(s) for s in res.statuses] == [int(s) for s in res.ctrl_status]
    assert all(isinstance(s, Status) for s in res.statuses)
    assert res.statuses[0] == Status.SATURATED and Status.SATURATED in res.status_seen


def test_the_rich_display_of_a_model_a_synthesis_and_a_run(cart_synthesis):
    model = cart_synthesis.model._repr_markdown_()
    assert "**Model `cart_pendulum`**" in model and r"\dot{\theta}^{2}" in model and "dtheta" not in model
    shown = cart_synthesis._repr_markdown_()
    assert "| A5 | warn |" in shown and "6 of 6 Lyapunov identities hold" in shown and "kappa1 = 3.5923" in shown
    res = simulate(cart_synthesis, make_controller(cart_synthesis, "python"), duration=0.2, fused=False)
    run = res._repr_markdown_()
    assert run.startswith("**Closed-loop run**: ok") and "| | x | theta |" in run and "SATURATED" in run


def test_derivation_typesets_the_velocities_as_dots(cart_synthesis):
    text = derivation_markdown(cart_synthesis)
    assert r"u = U - \dot{\theta}^{2} l m" in text and r"+ \dot{x}" in text
    maths = " ".join(text.split("$$")[1::2])  # inside the display maths
    assert "dtheta" not in maths and "dx" not in maths


def test_the_estimators_measured_step_applies_the_input_in_the_same_call(cart_synthesis, cart_py):
    """step_measured = step, the law on the estimate, applied(u): the same numbers as the three
    calls (which tests/test_codegen_estimator.py holds to the C <name>_step_measured), and no warning;
    forgetting applied(u) warns once."""
    est_mod = estimator_module(sensing_for(cart_synthesis, _sensors("kalman", 1)))
    a, b = est_mod.Estimator(), est_mod.Estimator()
    ca, cb = cart_py.Controller(), cart_py.Controller()
    y, ref, h = [0.2, 0.7], [0.0] * 5, 1e-3
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ua = a.init_measured(ca, y, ref, h)
        qhat = b.init(y)
        cb.reset(qhat, ref)
        ub = cb.step(qhat, ref, h)
        b.applied(ub)
        assert ua == ub
        for k in range(200):
            y = [0.2 * math.cos(k / 40), 0.7 * math.exp(-k / 60)]
            fresh = k % 9 != 4
            ua = a.step_measured(ca, y, fresh, ref, h)
            ub = cb.step(b.step(y, fresh, h), ref, h)
            b.applied(ub)
            assert ua == ub and a.status_measured == int(cb.status) | b.status
    with pytest.warns(RuntimeWarning, match="applied"):
        b.step(y, True, h)
        b.step(y, True, h)  # the second step without applied(u) in between
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        b.step(y, True, h)  # once per estimator


def test_the_package_face_has_the_api():
    for name in ("load_model", "synthesize", "simulate", "linearize", "plant_system", "controller_system",
                 "closed_loop_system"):
        assert name in ibismc_sym.__all__ and callable(getattr(ibismc_sym, name))
