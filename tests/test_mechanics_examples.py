"""The examples rewritten in the `mechanics` form derive the plant they used to give by hand.

tests/models/hand_derived/ keeps each example as it was, with M11..M22 and input.u typed in
from a Lagrangian derivation done by hand; the example now gives the energies and forces and
the loader derives them (ibismc_sym.model.mechanics).  Each derived M and the physical input
equals the hand-written one symbolically: sympy simplifies their difference to 0.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import sympy

from ibismc_sym.model.loading import load_model

ROOT = Path(__file__).resolve().parents[1]
HAND = Path(__file__).resolve().parent / "models" / "hand_derived"
REWRITTEN = sorted(p.stem for p in HAND.glob("*.yaml"))


def test_every_rewritten_example_is_in_mechanics_form():
    assert len(REWRITTEN) == 8
    for name in REWRITTEN:
        model = load_model(ROOT / "examples" / f"{name}.yaml")
        assert model.mechanics is not None, name
    assert load_model(ROOT / "examples" / "cart_pendulum.yaml").mechanics is None  # the paper's M-form


def _zero(expr: sympy.Expr) -> bool:
    return sympy.simplify(sympy.cancel(sympy.together(expr))) == 0


@pytest.mark.parametrize("name", REWRITTEN)
def test_derived_plant_equals_the_hand_derivation(name):
    derived = load_model(ROOT / "examples" / f"{name}.yaml")
    hand = load_model(HAND / f"{name}.yaml")
    for key in ("M11", "M12", "M21", "M22", "physical_input_expr"):
        difference = getattr(derived, key) - getattr(hand, key)
        assert _zero(difference), (name, key, getattr(derived, key), getattr(hand, key))
    # everything besides the plant is the file's own, unchanged
    for key in ("parameters", "domain", "case", "gains", "switching", "input_limit", "reference", "simulation",
                "scenarios", "unactuated", "actuated", "transformed_input", "physical_input"):
        assert getattr(derived, key) == getattr(hand, key), (name, key)
