"""A reaction-wheel pendulum written from a blank file, the way a newcomer writes one: the wheel's
angle free, friction on both joints, the parameters named physically.  What the tool says when the
file's domain or order of the coordinates is what stands in the way."""

from __future__ import annotations

import pytest

from ibismc_sym.core.errors import IbismcError
from ibismc_sym.model.loading import load_model_text
from ibismc_sym.reports.console import outcome_line
from ibismc_sym.synthesis.stages import synthesize

WHEEL = """name: bench_wheel
coordinates:
  unactuated: {name: q, velocity: dq}
  actuated: {name: phi, velocity: dphi}
parameters: {mp: 0.3, lp: 0.12, Jp: 0.0015, Jw: 0.0004, g: 9.81}
mechanics:
  kinetic: (Jp + mp*lp**2)*dq**2/2 + Jw*(dq + dphi)**2/2
  potential: mp*g*lp*cos(q)
  input: {phi: tau}
input: {transformed: U, physical: tau, limit: 0.3}
domain: {q: [-0.6, 0.6], phi: [-40, 40]}
design: {case: II, gains: {kappa1: 1, kappa2: 1, kappa3: 1, kappa4: 1, kappa5: 0.01}}
"""


@pytest.mark.slow
def test_a4_failing_inside_the_files_domain_names_the_bound_that_holds():
    """dH1d/dx3 is a multiple of cos(Jw phi/J1 - x1): it vanishes at phi = (pi/2) J1/Jw, 24.4259 rad,
    inside the file's +-40, and the message gives that bound from the zero itself, not the grid's."""
    with pytest.raises(IbismcError) as info:
        synthesize(load_model_text(WHEEL, "wheel.yaml"))
    text = " ".join(p.message for p in info.value.problems)
    J1 = 0.0015 + 0.3 * 0.12 ** 2 + 0.0004
    assert "A4 fails" in text and f"x3 = {3.141592653589793 / 2 * J1 / 0.0004:.6g}" in text
    assert "inside the file's domain phi in [-40, 40]" in text and "|phi| < 24.43 about 0" in text


def test_a_run_that_stopped_says_where():
    m = {"status": "left_domain", "settled": False,
         "message": "phi = 6.312 left the domain [-6.28, 6.28] at t = 0.2 s"}
    assert outcome_line(m) == "left_domain: phi = 6.312 left the domain [-6.28, 6.28] at t = 0.2 s"
    assert outcome_line({"status": "diverged", "settled": False}) == "diverged"


@pytest.mark.slow
def test_leaving_a_domain_the_tool_found_is_said_with_what_to_write():
    """Without a domain for the wheel, the tool searches phi's interval within +-2 pi; a run that
    leaves it is told that the interval is the tool's and how the file gives its own."""
    from ibismc_sym.cli import _found_domain_note
    s = synthesize(load_model_text(WHEEL.replace(", phi: [-40, 40]", ""), "wheel.yaml"))
    said: list[str] = []

    class Report:
        def info(self, text: str) -> None:
            said.append(text)

    left = {"status": "left_domain", "settled": False,
            "message": "phi = 6.312 left the domain [-6.28, 6.28] at t = 0.2 s"}
    _found_domain_note(s, {"ibismc": left}, Report())  # type: ignore[arg-type]
    assert len(said) == 1 and "the file gives no domain for phi" in said[0]
    assert "`domain: {phi: [low, high]}`" in said[0] and "found" in said[0]
    said.clear()
    _found_domain_note(s, {"ibismc": {**left, "message": "q = 0.61 left the domain [-0.6, 0.6] at t = 1 s"}},
                       Report())  # type: ignore[arg-type]
    assert said == []  # q's interval is the file's


def test_an_error_that_names_the_file_is_not_prefixed_twice(monkeypatch, capsys):
    import ibismc_sym.cli as cli
    from ibismc_sym.core.errors import UsageError

    def refuse(args, *_):
        raise UsageError(f"{args.model}: no hand-over box found\nsecond line")
    import dataclasses
    monkeypatch.setattr(cli, "MAIN", dataclasses.replace(cli.MAIN, run=refuse))
    assert cli.main(["wheel.yaml", "-q"]) == UsageError.exit_status
    assert capsys.readouterr().err.splitlines() == ["wheel.yaml: no hand-over box found", "wheel.yaml: second line"]
