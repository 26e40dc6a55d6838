"""Units and plausibility at load time (ibismc_sym.model.units, plausibility): numbers may carry
units, converted to SI by pint; a unit that does not fit, a bare angle beyond 2 pi and a start
outside the domain are told at their line and column, with what to write."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from ibismc_sym.core.errors import ModelError
from ibismc_sym.model.loading import load_model_text

ROOT = Path(__file__).resolve().parents[1]
BASE = """name: units_cartpole
coordinates: {pos: vel, th: om}
parameters: {mc: 1.0, mp: 0.1, L: 0.5, grav: 9.81}
definitions:
  den: L*(4/3 - mp*cos(th)**2/(mc + mp))
dynamics:
  pos: {drift: 0, gain: 1/(mc + mp) + mp*L*cos(th)**2/((mc + mp)**2*den)}
  th: {drift: grav*sin(th)/den, gain: -cos(th)/((mc + mp)*den)}
input: {transformed: U, physical: F, u: U, limit: 20}
domain: {th: [-1, 1]}
design:
  case: II
  gains: {kappa1: 1, kappa2: 1, kappa3: 1, kappa4: 1, kappa5: 0.1}
"""


def problems(text: str) -> list:
    with pytest.raises(ModelError) as info:
        load_model_text(text, "u.yaml")
    return info.value.problems


def test_units_convert_to_si():
    text = (BASE.replace("mc: 1.0, mp: 0.1, L: 0.5", "mc: 1 kg, mp: 100 g, L: 50 cm")
            .replace("limit: 20", "limit: 20 N").replace("[-1, 1]", "[-60 deg, 60 deg]")
            + "simulation:\n  initial: {pos: 36 mm, th: 20 deg, om: 30 rpm}\n  controller_period: 2 ms\n"
              "  duration: 0.1 min\nscenarios:\n  rates: [100 Hz]\n  uncertainty: {mp: 20 percent}\n"
              "  disturbances:\n    - {channel: th, value: 0.5 rad/s^2, at: 500 ms}\n")
    m = load_model_text(text)
    assert m.parameters == {"mc": 1.0, "mp": pytest.approx(0.1, rel=1e-15), "L": 0.5, "grav": 9.81}
    assert m.simulation.initial["pos"] == pytest.approx(0.036, rel=1e-15)
    assert m.simulation.initial["th"] == pytest.approx(math.radians(20), rel=1e-15)
    assert m.simulation.initial["om"] == pytest.approx(30 * 2 * math.pi / 60, rel=1e-15)
    assert (m.simulation.controller_period, m.simulation.duration, m.input_limit) == (0.002, 6.0, 20.0)
    assert m.domain["th"] == pytest.approx((-math.pi / 3, math.pi / 3), rel=1e-15)
    assert m.scenarios.rates == (100.0,) and m.scenarios.uncertainty == {"mp": pytest.approx(0.2)}
    assert (m.scenarios.disturbances[0].value, m.scenarios.disturbances[0].at) == (0.5, 0.5)
    assert all(type(v) is float for v in (*m.parameters.values(), *m.simulation.initial.values(), *m.domain["th"]))
    assert m.units == {"th": "rad", "om": "rad/s", "pos": "m", "vel": "m/s", "mc": "kg", "mp": "kg", "L": "m",
                       "F": "N"}
    assert load_model_text(BASE).units == {"th": "rad", "om": "rad/s"}  # no unit written: only the angle's is known


def test_a_bad_unit_and_a_unit_on_a_name_are_located():
    found = problems(BASE.replace("L: 0.5", "L: 50 cmm").replace("physical: F", "physical: F N"))
    by_where = {p.where: p for p in found}
    assert (by_where["parameters.L"].line, by_where["parameters.L"].column) == (3, 38)  # at the unit
    assert "'cmm' is not a unit" in by_where["parameters.L"].message
    assert "a name takes no unit" in by_where["input.physical"].message and by_where["input.physical"].line == 9


def test_a_value_and_unit_mapping_is_told_how_to_write_it():
    found = problems(BASE.replace("mp: 0.1", "mp: {value: 100, unit: g}"))
    [p] = [p for p in found if p.where == "parameters.mp"]
    assert p.line == 3 and "write the number and its unit as one value, `100 g`" in p.message


def test_a_unit_of_the_wrong_dimension_is_located():
    text = BASE + "simulation:\n  initial: {th: 20 cm}\n  controller_period: 1 m\n"
    by_where = {p.where: p for p in problems(text)}
    assert by_where["simulation.initial.th"].message.startswith("20 cm is a length, but this value is an angle")
    assert (by_where["simulation.initial.th"].line, by_where["simulation.initial.th"].column) == (15, 17)
    assert "1 m is a length, but this value is a time" in by_where["simulation.controller_period"].message
    found = problems(BASE + "reference: {pos: 20 cm}\n")
    assert found[0].where == "reference.pos" and "an expression takes no unit" in found[0].message


def test_a_bare_angle_beyond_two_pi_is_flagged_with_the_unit_to_write():
    found = problems(BASE.replace("[-1, 1]", "[-60, 60]") + "simulation:\n  initial: {th: 20}\n")
    at = sorted((p.line, p.column, p.where) for p in found)
    assert at == [(10, 15, "domain.th"), (10, 20, "domain.th"), (15, 17, "simulation.initial.th")]
    start = next(p for p in found if p.where == "simulation.initial.th")
    assert "write `20 deg`" in start.message and "`20 rad`" in start.message and "3.18 turns" in start.message
    assert load_model_text(BASE.replace("[-1, 1]", "[-60 rad, 60 rad]")).domain["th"] == (-60.0, 60.0)
    assert load_model_text(BASE + "simulation:\n  initial: {pos: 20}\n").simulation.initial["pos"] == 20  # no angle


def test_a_start_outside_the_domain_is_flagged():
    (p,) = problems(BASE + "simulation:\n  initial: {th: 1.5}\n")
    assert (p.line, p.where) == (15, "simulation.initial.th")
    assert p.message == "the start th = 1.5 is outside the domain th in [-1, 1]"


@pytest.mark.slow
def test_pint_is_imported_only_by_a_file_that_writes_a_unit():
    code = ("import sys\nfrom ibismc_sym.model.loading import load_model_text\n"
            "text = sys.stdin.read()\nload_model_text(text); assert 'pint' not in sys.modules\n"
            "load_model_text(text.replace('limit: 20', 'limit: 20 N')); assert 'pint' in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], input=BASE, text=True, check=True, cwd=ROOT)
