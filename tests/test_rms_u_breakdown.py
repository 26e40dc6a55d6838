"""bench/rms_u_breakdown.py's model variants: the disturbance removed and the switching replaced
on the text of the model file, and the variant still a model the loader reads as meant."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from ibismc_sym.model.loading import load_model

ROOT = Path(__file__).resolve().parents[1]
CART = ROOT / "examples" / "cart_pendulum_roa.yaml"


@pytest.fixture(scope="module")
def breakdown():
    spec = importlib.util.spec_from_file_location("rms_u_breakdown", ROOT / "bench" / "rms_u_breakdown.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_variants_are_the_model_with_one_thing_changed(breakdown, tmp_path):
    text = CART.read_text()
    plain = tmp_path / "cart.yaml"
    plain.write_text(breakdown.variant_text(text, disturbance=False, switching="tanh", phi=0.01))
    m, base = load_model(str(plain)), load_model(str(CART))
    assert m.switching == "tanh" and m.boundary_layer == pytest.approx(0.01) and base.switching == "sign"
    assert base.simulation.disturbance and not m.simulation.disturbance
    assert m.scenarios.disturbances == base.scenarios.disturbances  # the scenarios' list is another key
    assert m.gains == base.gains
    assert breakdown.variant_text(text) == text


def test_a_file_without_the_line_to_change_is_refused(breakdown):
    with pytest.raises(AssertionError, match="disturbance"):
        breakdown.variant_text("name: x\n", disturbance=False)
    with pytest.raises(AssertionError, match="switching"):
        breakdown.variant_text("name: x\n", switching="tanh", phi=0.1)
