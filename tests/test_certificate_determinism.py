"""The certificate's method depends on the size of each identity, never on a clock or the machine's
load, and the proof runs in the calling process (a dask worker cannot start children)."""

from __future__ import annotations

import itertools
import multiprocessing
import os
import time
from pathlib import Path

import pytest
import sympy

from ibismc_sym.model.loading import load_model
from ibismc_sym.synthesis import certificate
from ibismc_sym.synthesis.certificate import SYMBOLIC_MAX_OPS, certify, identities, prove_symbolically
from ibismc_sym.synthesis.stages import synthesize

ROOT = Path(__file__).resolve().parents[1]
NUMERIC = "numeric (1000 points, float64)"
SYMBOLIC = "symbolic"
EXACT = "exact"  # the evaluation at random points modulo a prime (its degree and probability stated)
# Every bundled example's certificate, method per identity in the order of synthesis.json (e1', e2',
# e3', sigma', e4', V'): e1' cancels as built and V' is algebra in abstract symbols ("symbolic"), the
# others are proved by the exact evaluation, but e2' of the models with friction on the pivot, which
# neither that nor the reduction shows zero (delta2 brings a second angle's atoms): it is sampled.
PROVED = [SYMBOLIC, EXACT, EXACT, EXACT, EXACT, SYMBOLIC]
FRICTION = [SYMBOLIC, NUMERIC, EXACT, EXACT, EXACT, SYMBOLIC]
EXPECTED = {
    "ball_and_beam": PROVED,
    "ball_and_beam_friction": PROVED,
    "ball_and_beam_roa": PROVED,
    "ball_and_beam_friction_roa": PROVED,
    "cart_pendulum": PROVED,
    "cart_pendulum_dc_motor": FRICTION,
    "cart_pendulum_dc_motor_encoders": FRICTION,
    "cart_pendulum_encoders": PROVED,
    "cart_pendulum_encoders_roa": PROVED,
    "cart_pendulum_friction": FRICTION,
    "cart_pendulum_friction_roa": FRICTION,
    "cart_pendulum_quiet": PROVED,
    "cart_pendulum_robust": PROVED,
    "cart_pendulum_roa": PROVED,
    "cart_pendulum_roa_quiet": PROVED,
    "cart_pendulum_swing_up": FRICTION,
    "furuta_qube_swing_up": PROVED,
    "inertia_wheel_pendulum": PROVED,
    "inertia_wheel_pendulum_roa": PROVED,
    "inertia_wheel_pendulum_friction": PROVED,
    "inertia_wheel_pendulum_friction_roa": PROVED,
    "tora": PROVED,
    "tora_friction": PROVED,
}


def kinds(methods) -> list[str]:
    """Each method as its kind: the exact evaluation's text carries its degree bound and probability."""
    return [EXACT if m.startswith("exact (Schwartz-Zippel: ") and "error probability <= " in m else m
            for m in methods]


def test_every_example_is_in_the_table():
    assert set(EXPECTED) == {p.stem for p in (ROOT / "examples").glob("*.yaml")}


# Examples whose plant is another example's: the encoder ones (the robust cart's and the DC-motor
# cart's hand-derived M-form, with other gains and a sensor) and the *_roa ones (other gains only).
# The certificate's methods do not depend on the gains, so they are not synthesized again here (the
# table still names them: a new example cannot be missed).
SAME_PLANT = {"cart_pendulum_encoders", "cart_pendulum_encoders_roa", "cart_pendulum_dc_motor_encoders",
              "cart_pendulum_roa",
              "cart_pendulum_roa_quiet",
              "ball_and_beam_roa", "cart_pendulum_friction_roa",
              "ball_and_beam_friction_roa", "inertia_wheel_pendulum_roa",
              "inertia_wheel_pendulum_friction_roa"}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(set(EXPECTED) - SAME_PLANT))
def test_every_example_gets_the_same_methods(name):
    s = synthesize(load_model(str(ROOT / "examples" / f"{name}.yaml")))
    assert kinds(c.method for c in s.certificate) == EXPECTED[name]
    assert all(c.holds for c in s.certificate)


@pytest.fixture
def a_clock_that_races_and_no_processes(monkeypatch):
    """Every clock jumps a minute each time it is read, and starting a process fails: a method that
    depended on elapsed time would give up, one that forked would raise."""
    ticks = itertools.count()

    def racing() -> float:
        return 60.0 * next(ticks)
    for name in ("monotonic", "perf_counter", "time"):
        monkeypatch.setattr(time, name, racing)

    def refuse(*args, **kwargs):
        raise AssertionError("the certificate started a process")
    monkeypatch.setattr(multiprocessing.Process, "start", refuse)
    monkeypatch.setattr(os, "fork", refuse)


def test_the_method_does_not_depend_on_a_clock_or_a_process(cart_synthesis, a_clock_that_races_and_no_processes):
    s = cart_synthesis
    results = certify(s.model, s.regular_form, s.design, s.domain)
    assert [r.method for r in results] == [c.method for c in s.certificate]
    assert kinds(r.method for r in results) == PROVED
    assert all(r.holds for r in results)


def test_the_method_follows_the_size_of_the_residual(cart_synthesis):
    s = cart_synthesis
    sigma = next(i for i in identities(s.regular_form, s.design) if i.name.startswith("sigma'"))
    residual = sigma.lhs - sigma.rhs
    size = sympy.count_ops(residual)
    assert 0 < size <= SYMBOLIC_MAX_OPS
    assert prove_symbolically(residual, max_ops=size) is True
    assert prove_symbolically(residual, max_ops=size - 1) is None  # too large: not tried
    at_bound = certify(s.model, s.regular_form, s.design, s.domain, max_ops=size - 1, points=200)
    methods = {r.identity.split(" =")[0]: kinds([r.method])[0] for r in at_bound}
    assert methods["sigma'"].startswith("numeric") and methods["e3'"] == EXACT
    assert all(r.holds for r in at_bound)


def test_a_numerator_too_large_is_not_reduced(monkeypatch):
    x = sympy.Symbol("x", real=True)
    residual = sympy.sin(x) ** 2 + sympy.cos(x) ** 2 - 1  # numerator of 3 terms
    assert prove_symbolically(residual) is True
    assert prove_symbolically(residual, max_terms=2) is None


def test_the_module_has_no_wall_clock_budget():
    assert not hasattr(certificate, "SYMBOLIC_BUDGET_S")
    assert "multiprocessing" not in vars(certificate)
