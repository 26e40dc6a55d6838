"""No sympy internals in a message: zoo, nan, oo, ComplexInfinity, Dummy names or set notation
are printed in the user's terms (ibismc_sym.core.plain), and the models that used to show them
are told in those terms."""

from __future__ import annotations

import math

import pytest
import sympy
from synth_models import CART, variant

from ibismc_sym.cli import main
from ibismc_sym.core.plain import plain, plain_number, plain_points

INTERNALS = ("zoo", "nan", "ComplexInfinity", "oo", "_U", "{0}", "sympy", "internal error")


def test_the_special_values_in_words():
    x = sympy.Symbol("x")
    assert plain(sympy.zoo) == "infinite (a division by zero)"
    assert plain(sympy.nan) == "undefined (0/0)"
    assert plain(sympy.oo) == "infinity" and plain(-sympy.oo) == "-infinity"
    assert plain(x + sympy.Dummy("U")) == "U + x" and "_U" in str(x + sympy.Dummy("U"))
    assert "zoo" not in plain(sympy.zoo * x) and "nan" not in plain(sympy.nan + x)
    assert plain(float("nan")) == plain_number(math.nan) == "undefined (0/0)"
    assert plain_number(math.inf) == "infinite" and plain_number(0.25) == "0.25"
    assert plain(sympy.sin(x) / 2) == str(sympy.sin(x) / 2)  # everything else as sympy writes it
    assert plain_points(sympy.FiniteSet(0)) == "t = 0"
    assert plain_points(sympy.Union(sympy.Interval.Ropen(0, 1), sympy.FiniteSet(3)), "s") == "s in [0, 1) and s = 3"


@pytest.mark.parametrize("old,new,status,says", [
    # M22 = 0 at the origin: M12/M22 is infinite there (was an internal error: KeyError 'ComplexInfinity')
    ("M22: -cos(theta)/(l*Xi)", "M22: -sin(theta)/(l*Xi)", 3, "M22 is 0 at theta = 0"),
    # a division by zero at rest (was "dynamics.M22 is zoo at the equilibrium")
    ("M22: -cos(theta)/(l*Xi)", "M22: -1/(theta*l*Xi)", 3, "dynamics.M22 is infinite (a division by zero)"),
    # a reference undefined at t = 0 (was "it is not at {0}")
    ("reference: {x: 0}", "reference: {x: 1/t}", 2, "it is not at t = 0"),
])
def test_a_model_that_showed_sympy_internals_is_told_in_its_own_terms(tmp_path, capsys, old, new, status, says):
    path = tmp_path / "model.yaml"
    path.write_text(variant(CART, (old, new)))
    assert main([str(path), "-o", str(tmp_path / "out"), "-q", "--no-simulate"]) == status
    err = capsys.readouterr().err
    assert says in err, err
    assert not [w for w in INTERNALS if w in err.replace(str(tmp_path), "")], err
