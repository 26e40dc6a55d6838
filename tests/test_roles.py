"""Coordinates by physics: the file lists its coordinates and where the input acts; the tool finds
which takes which role of the regular form, states it in the file's words, and tries the other order
only where the first fails (ibismc_sym.model.roles, read_roles, ibismc_sym.synthesis.stages).

The plants here are written from scratch the way a control engineer writes them (the cart pushed by
a force, the pendulum free), not copied from the examples; what the tool derives is compared with an
independent computation (the textbook's G' = -4 L / (3 cos theta)).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import sympy

from ibismc_sym.core.errors import MethodModelError, ModelError
from ibismc_sym.model.loading import load_model, load_model_text
from ibismc_sym.model.located import Origin, located_problems
from ibismc_sym.reports.synthesis_report import derivation_markdown, synthesis_dict
from ibismc_sym.synthesis.regular_form import derive_regular_form
from ibismc_sym.synthesis.stages import LocatedAssumptionError, synthesize, synthesize_file

ROOT = Path(__file__).resolve().parents[1]
GAINS = """design:
  case: II
  gains: {kappa1: 3.5923, kappa2: 0.032794, kappa3: 20.193, kappa4: 0.66151, kappa5: 7.5775e-05,
          eta1: 0.01677, eta2: 0.00097749, eta3: 0.00029778, eta4: 4.7203}
"""
# The textbook cart-pole (pole of half-length L from the pivot to its centre, theta from upright),
# solved for the accelerations with the force F: both equations reach the input.
EQUATIONS = """name: textbook_cartpole
coordinates: {pos: vel, th: om}
parameters: {mc: 1.0, mp: 0.1, L: 0.5, grav: 9.81}
definitions:
  tot: mc + mp
  den: L*(4/3 - mp*cos(th)**2/tot)
  ath: (grav*sin(th) - cos(th)*mp*L*om**2*sin(th)/tot)/den
dynamics:
  pos: {drift: mp*L*om**2*sin(th)/tot - mp*L*cos(th)*ath/tot, gain: 1/tot + mp*L*cos(th)**2/(tot**2*den)}
  th: {drift: ath, gain: -cos(th)/(tot*den)}
input: {transformed: U, physical: F, u: U, limit: 20}
domain: {th: [-1, 1]}
""" + GAINS
# The same cart-pole from its energies, the pendulum listed first: the file's order fails the cheap check.
MECHANICS = """name: energy_cartpole
coordinates: {phi: dphi, s: ds}
parameters: {mc: 1.0, mp: 0.1, L: 0.5, grav: 9.81}
mechanics:
  kinetic: (mc + mp)*ds**2/2 + mp*L*cos(phi)*ds*dphi + (4/3*mp*L**2)*dphi**2/2
  potential: mp*grav*L*cos(phi)
  input: {s: F}
input: {transformed: U, physical: F, limit: 20}
domain: {phi: [-1, 1]}
""" + GAINS
# a'' = k sin(a) + U, b'' = U: both orders pass the cheap check (the gains' ratio is 1); with a in the
# p1 role H1 = k sin(x1 + x3) does not steer on [-2, 2], with b in it H1 = -k sin(x3) factors.
SECOND = """name: second_order
coordinates: {a: da, b: db}
parameters: {k: 1}
dynamics:
  a: {drift: k*sin(a), gain: 1}
  b: {drift: 0, gain: 1}
input: {transformed: U, physical: u, u: U}
domain: {b: [-2, 2]}
design:
  case: II
  gains: {kappa1: 1, kappa2: 1, kappa3: 1, kappa4: 1, kappa5: 0.1}
"""


def test_a_cart_pole_written_the_engineers_way_takes_the_cart_as_p1():
    """Both forms: the equations synthesized whole, the energies (the pendulum listed first) to their
    regular form, and their accelerations compared."""
    s = synthesize(load_model_text(EQUATIONS, "cartpole.yaml"))
    energies = load_model_text(MECHANICS, "energy.yaml")
    for m, rf, cart, pole in ((s.model, s.regular_form, "pos", "th"),
                              (energies, derive_regular_form(energies), "s", "phi")):
        assert (m.roles.p1, m.roles.p2, m.unactuated.name, m.actuated.name) == (cart, pole, cart, pole)
        L, angle = m.symbol("L"), m.symbol(pole)
        assert sympy.simplify(rf.G_prime - (-4 * L / (3 * sympy.cos(angle)))) == 0
    assert [r.status for r in s.assumptions] == ["pass", "warn", "pass", "warn"]
    text = derivation_markdown(s)
    assert "pos takes the regular form's p1 role \\(r = pos \\- G\\(th\\)\\), th the p2 role" in text
    equations = s.model
    assert energies.roles.rejected and "with phi in the p1 role and s in the p2 role" in energies.roles.rejected[0]
    assert not equations.roles.rejected  # the file's order held at once: the other one was not looked at
    same = {equations.symbol(a): energies.symbol(b) for a, b in (("pos", "s"), ("vel", "ds"), ("th", "phi"),
                                                                  ("om", "dphi"), ("F", "F"))}
    U = energies.mechanics.transformed_input  # in F: the energies move the centrifugal term into U
    for drift, gain in (("M11", "M12"), ("M21", "M22")):  # the accelerations in F agree
        by_hand = (getattr(equations, drift) + getattr(equations, gain) * equations.symbol("F")).xreplace(same)
        derived = getattr(energies, drift) + getattr(energies, gain) * U
        assert sympy.simplify(by_hand - derived) == 0, drift


def test_only_the_second_order_holds():
    s = synthesize(load_model_text(SECOND, "second.yaml"))
    assert (s.model.roles.p1, s.model.roles.p2) == ("b", "a")
    (why,) = s.model.roles.rejected
    assert why.startswith("with a in the p1 role and b in the p2 role: assumption A4 fails") and "pi/2" in why
    assert "The other order was tried first and does not hold: with a in the p1 role" in derivation_markdown(s)


def test_both_orders_failing_give_both_reasons_at_the_files_keys():
    text = SECOND.replace("domain: {b: [-2, 2]}", "domain: {a: [-2, 2], b: [-2, 2]}")
    with pytest.raises(LocatedAssumptionError) as info:
        synthesize(load_model_text(text, "both.yaml"))
    first, second = info.value.problems
    assert info.value.exit_status == 3 and isinstance(info.value, ModelError)
    assert (first.line, first.where.split(", ")[0]) == (5, "dynamics.a.drift")
    assert first.message.startswith("with a in the p1 role and b in the p2 role: assumption A4 fails")
    assert (second.line, second.where.split(", ")[0]) == (6, "dynamics.b.drift")
    assert second.message.startswith("with b in the p1 role and a in the p2 role: assumption A4 fails")
    assert not any("M11" in p.where or "M12" in p.message for p in info.value.problems)


def test_both_orders_failing_the_cheap_check_are_refused_while_reading():
    text = EQUATIONS.replace("gain: -cos(th)/(tot*den)", "gain: -cos(th)/(tot*den)*(1 + pos**2)")
    with pytest.raises(MethodModelError) as info:
        load_model_text(text, "bad.yaml")
    problems = {p.where: p for p in info.value.problems}
    assert set(problems) == {"dynamics.pos.gain", "dynamics.th.gain"}
    assert problems["dynamics.th.gain"].line == 10 and "depends on pos" in problems["dynamics.th.gain"].message
    assert problems["dynamics.pos.gain"].message.startswith("with th in the p1 role and pos in the p2 role")


def test_a_reference_on_the_other_coordinate_chooses_the_order():
    """Case II regulates the coordinate in the p1 role: a reference on the wheel puts the wheel there."""
    text = SECOND.replace("domain: {b: [-2, 2]}", "reference: {b: 0}")
    assert load_model_text(text).roles.p1 == "b"
    with pytest.raises(MethodModelError, match="the reference names pos, but case I regulates"):
        load_model_text(EQUATIONS.replace("case: II", "case: I") + "reference: {pos: 0}\n")


@pytest.mark.slow
def test_the_old_form_gives_the_identical_model_and_synthesis():
    notes: list[str] = []

    class Reporter:
        def __call__(self, stage: str) -> None:
            pass

        def info(self, text: str) -> None:
            notes.append(text)

    old = synthesize_file(str(ROOT / "tests" / "models" / "old_form" / "cart_pendulum.yaml"), progress=Reporter())
    new = synthesize(load_model(ROOT / "examples" / "cart_pendulum.yaml"))
    metadata = {"path", "roles", "origins", "words", "units", "source"}
    for f in dataclasses.fields(old.model):
        if f.name not in metadata:
            assert getattr(old.model, f.name) == getattr(new.model, f.name), f.name
    a, b = synthesis_dict(old), synthesis_dict(new)
    a["model"].pop("path"), b["model"].pop("path")
    assert a == b
    assert old.model.roles.by_file and len(notes) == 1
    assert notes[0].endswith("`coordinates: {x: dx, theta: dtheta}`, with each coordinate's `dynamics: {<name>: "
                             "{drift: ..., gain: ...}}` (or `mechanics`), and the tool finds the roles "
                             "(docs/model-file.md)") and ":4:3: coordinates: note: " in notes[0]


def test_channels_name_the_coordinate_whose_equation_they_enter():
    text = EQUATIONS + ("scenarios:\n  disturbances:\n    - {channel: th, value: 0.5}\n"
                        "    - {channel: pos, value: 1}\n    - {channel: matched, value: 2}\n")
    assert [d.channel for d in load_model_text(text).scenarios.disturbances] == ["actuated", "unactuated", "matched"]
    with pytest.raises(ModelError) as info:
        load_model_text(text.replace("channel: th,", "channel: actuated,").replace("channel: pos,", "channel: poss,"))
    problems = {p.where: p.message for p in info.value.problems}
    assert "the roles are the tool's to choose" in problems["scenarios.disturbances[0].channel"]
    assert "(did you mean 'pos'?)" in problems["scenarios.disturbances[1].channel"]


def test_m_keys_with_coordinates_listed_by_name_are_refused():
    text = EQUATIONS.replace(
        "  pos: {drift: mp*L*om**2*sin(th)/tot - mp*L*cos(th)*ath/tot, gain: 1/tot + mp*L*cos(th)**2/(tot**2*den)}\n"
        "  th: {drift: ath, gain: -cos(th)/(tot*den)}\n",
        "  M11: 0\n  M12: 1\n  M21: ath\n  M22: -cos(th)\n")
    with pytest.raises(ModelError, match="M11..M22 are written in the regular form's roles"):
        load_model_text(text)


def test_a_domain_error_in_a_derived_expression_names_the_users_key_and_line():
    """The domain crosses pi/2, where the pendulum's gain vanishes: told at the energies, not at M22."""
    text = MECHANICS.replace("domain: {phi: [-1, 1]}", "domain: {phi: [-3, 3]}")
    with pytest.raises(MethodModelError) as info:
        synthesize(load_model_text(text, "energy.yaml"))
    kept = [p for p in info.value.problems if p.message.startswith("with s in the p1 role")]
    assert kept and all(p.where.startswith("mechanics") and p.line in (4, 5) for p in kept)
    assert not any("dynamics.M" in p.where or "M22" in p.message for p in info.value.problems)
    assert any("G2 = " in p.message and "vanishes at x3 = phi = pi/2" in p.message for p in kept)


def test_sympy_names_are_said_in_words():
    origins = {"dynamics.M11": Origin("dynamics.x.drift", 7, 9)}
    (p,) = located_problems("f.yaml", origins, "dynamics.M11 is zoo at the equilibrium; M12 = nan, -oo",
                            {"M12": "gain(x)"})
    assert (p.line, p.column, p.where) == (7, 9, "dynamics.x.drift")
    assert p.message == ("dynamics.x.drift is infinite (a division by zero) at the equilibrium; gain(x) = undefined "
                         "(0/0), -infinity")
