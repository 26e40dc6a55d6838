"""The paper's constants (ibismc_sym.core.paper) against the model files that restate them and
against what the paper's own numbers imply."""

from __future__ import annotations

import math

import pytest
import sympy
from synth_models import ROOT

from ibismc_sym.core import paper
from ibismc_sym.model.loading import load_model


@pytest.mark.parametrize("path", ["examples/cart_pendulum.yaml", "tests/models/paper_cart_pendulum.yaml"])
def test_the_benchmark_files_restate_the_paper(path):
    model = load_model(ROOT / path)
    assert dict(model.parameters) == paper.PARAMETERS
    assert dict(model.simulation.initial) == pytest.approx(paper.START, abs=1e-15)
    assert model.case == "II" and model.reference_coordinate == "x"
    assert float(model.reference) == paper.REFERENCE
    x1, x3 = sympy.symbols("x1 x3", real=True)
    expected = sympy.parse_expr(paper.DISTURBANCE, local_dict={"x1": x1, "x3": x3})
    assert sympy.simplify(model.simulation.disturbance["theta"] - expected) == 0


def test_the_frozen_test_model_carries_the_published_kappas():
    gains = load_model(ROOT / "tests" / "models" / "paper_cart_pendulum.yaml").gains
    assert {k: gains[k] for k in paper.PUBLISHED_KAPPAS} == paper.PUBLISHED_KAPPAS


def test_published_gains_are_the_kappas_and_the_stand_in_etas():
    assert list(paper.PUBLISHED_GAINS) == ["kappa1", "kappa2", "kappa3", "kappa4", "kappa5",
                                           "eta1", "eta2", "eta3", "eta4"]
    assert [paper.PUBLISHED_GAINS[f"kappa{i}"] for i in range(1, 6)] == [5.65, 2.65, 4.35, 2.09, 0.003]
    assert all(paper.PUBLISHED_GAINS[f"eta{i}"] == 0.05 for i in range(1, 5))


def test_start_angle_is_45_degrees_in_radians():
    assert paper.START["theta"] == pytest.approx(math.pi / 4, abs=1e-15)


def test_table1_as_printed():
    assert paper.TABLE1_COLUMNS == ("cart SOSMC", "cart IBISMC", "pendulum SOSMC", "pendulum IBISMC")
    assert set(paper.TABLE1) == set(paper.TABLE1_NAMES)
    assert all(len(row) == 4 for row in paper.TABLE1.values())
    assert paper.IBISMC_SETTLING_S == {"cart": 3.1214, "pendulum": 2.0427}
    assert paper.SOSMC_SETTLING_S == {"cart": 8.752, "pendulum": 2.5847}
    # The pendulum's overshoot is its start, printed in degrees: 0.8 rad (the paper's errata).
    assert paper.TABLE1["overshoot"][3] == pytest.approx(math.degrees(0.8), abs=5e-5)


def test_published_robustness_product_is_far_below_the_disturbance():
    # kappa4 kappa5 = 0.00627 against |x1 + 3 sin x3| of about 2.1 at the start (x1 ~ x there)
    product = paper.PUBLISHED_KAPPAS["kappa4"] * paper.PUBLISHED_KAPPAS["kappa5"]
    assert product == pytest.approx(0.00627)
    assert 3 * math.sin(paper.START["theta"]) > 300 * product


def test_the_report_uses_these_numbers():
    from ibismc_sym.reports import simulation_report as simreport
    assert simreport.PAPER_PARAMETERS == paper.PARAMETERS
    assert simreport.PUBLISHED_GAINS == paper.PUBLISHED_GAINS
    assert simreport.PAPER_TABLE1 == paper.TABLE1
    assert simreport.TABLE1_NAMES == paper.TABLE1_NAMES


def test_module_lists_its_public_names():
    for name in paper.__all__:
        assert hasattr(paper, name), name
    assert "Ullah" in paper.__doc__ and paper.TITLE in " ".join(paper.__doc__.split())
