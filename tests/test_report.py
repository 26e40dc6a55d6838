"""What the synthesis writes (ibismc_sym.reports.synthesis_report): deterministic synthesis.json and derivation.md,
the template's branches, and the stage timings apart in timings.json."""

from __future__ import annotations

import dataclasses
import json
import re

import pytest
from synth_models import CART, IWP, ROOT, variant

from ibismc_sym.cli import main
from ibismc_sym.model.loading import load_model_text
from ibismc_sym.reports import synthesis_report as report
from ibismc_sym.synthesis.stages import synthesize

EXAMPLE = "examples/cart_pendulum.yaml"
COMMITTED = ROOT / "generated" / "cart_pendulum"
STAGES = ["regular form", "assumptions", "design", "certificate"]


@pytest.mark.slow
def test_two_runs_write_byte_identical_synthesis_json_and_derivation_md(tmp_path, monkeypatch):
    # As `ibismc-synth examples/cart_pendulum.yaml -o A` and `-o B` from the checkout.
    monkeypatch.chdir(ROOT)
    for out in ("a", "b"):
        assert main([EXAMPLE, "-o", str(tmp_path / out), "--quiet", "--no-simulate"]) == 0
    a, b = tmp_path / "a" / "cart_pendulum", tmp_path / "b" / "cart_pendulum"
    for name in ("synthesis.json", "derivation.md"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
        # and the demo's committed copy is what a run writes, so `make demo` leaves it unchanged
        assert (a / name).read_bytes() == (COMMITTED / name).read_bytes(), name
    text = (a / "synthesis.json").read_text()
    assert "timing" not in text and str(ROOT) not in text
    for folder in (a, b):
        timings = json.loads((folder / "timings.json").read_text())
        assert timings["model"] == "cart_pendulum"
        assert list(timings["stages_s"]) == STAGES
        assert all(isinstance(v, float) and v >= 0 for v in timings["stages_s"].values())
        # the stage times are the ones the synthesis measured, not made up: together they
        # are a good part of a synthesis, which takes well over 10 ms
        assert sum(timings["stages_s"].values()) > 0.01


def test_shown_path_is_never_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert report.shown_path("examples/m.yaml") == "examples/m.yaml"
    assert report.shown_path("../m.yaml") == "../m.yaml"
    assert report.shown_path(str(tmp_path / "sub" / "m.yaml")) == "sub/m.yaml"
    assert report.shown_path(str(tmp_path.parent / "elsewhere" / "m.yaml")) == "m.yaml"


def test_synthesis_json_shows_the_path_relative_or_by_name(cart_synthesis, tmp_path, monkeypatch):
    # the session fixture loads the example by its absolute path
    assert cart_synthesis.model.path == str(ROOT / "examples" / "cart_pendulum.yaml")
    monkeypatch.chdir(ROOT)
    assert report.synthesis_dict(cart_synthesis)["model"]["path"] == EXAMPLE
    monkeypatch.chdir(tmp_path)
    data = report.synthesis_dict(cart_synthesis)
    assert data["model"]["path"] == "cart_pendulum.yaml"
    assert "timings_s" not in data
    assert report.timings_dict(cart_synthesis)["stages_s"] == {
        k: round(v, 4) for k, v in cart_synthesis.timings_s.items()}


def test_description_is_shown_literally(cart_synthesis, monkeypatch):
    # Template syntax and Markdown in the model's own text are text: escaped, never interpreted.
    monkeypatch.chdir(ROOT)
    text = "x {{ y }} {% if %} {# z #} | 100% $a_{1}$ *bold* [link](u)"
    model = dataclasses.replace(cart_synthesis.model, description=text)
    out = report.derivation_markdown(dataclasses.replace(cart_synthesis, model=model))
    from ibismc_sym.core.escaping import markdown_text
    assert out.splitlines()[2] == markdown_text(text)
    assert "\\{\\{ y \\}\\}" in out.splitlines()[2] and "\\*bold\\*" in out.splitlines()[2]
    committed = (COMMITTED / "derivation.md").read_text().splitlines()
    assert out.splitlines()[:2] + out.splitlines()[3:] == committed[:2] + committed[3:]


def _sections(text: str) -> dict[str, str]:
    """'## n. Title' -> the text under it."""
    parts = re.split(r"^## (\d)\. .*$", text, flags=re.M)
    return {parts[i]: parts[i + 1] for i in range(1, len(parts), 2)}


def test_case_II_product_path_derivation(cart_synthesis, monkeypatch):
    monkeypatch.chdir(ROOT)
    text = report.derivation_markdown(cart_synthesis)
    design = _sections(text)["4"]
    assert "## 4. Design, case II (eq. 20-36; path: product)" in text
    for piece in ("(20)$$", "(21)$$", "erratum 5", "\\zeta^* = \\frac{v - H_{10}}{H_{11}}", "(25, 41)$$",
                  "erratum 6"):
        assert piece in design, piece
    assert "acceleration-level" not in design
    assert "(docs/method.md, section 3).\n\nWhere the certificate holds (docs/method.md, section 10)" in text
    assert text.endswith("the model's period is 0.001 s.\n") and not text.endswith("\n\n")
    # one table row per assumption and per identity, in order
    rows = [line.split(" | ")[0].lstrip("| ") for line in _sections(text)["3"].splitlines()
            if line.startswith("| A")]
    assert rows == [r.id for r in cart_synthesis.assumptions]
    cert = [line for line in _sections(text)["5"].splitlines() if line.startswith("| ") and "|---" not in line]
    assert len(cert) == 1 + len(cart_synthesis.certificate)
    for line, c in zip(cert[1:], cart_synthesis.certificate):
        assert line.startswith(f"| {c.identity} | yes | {c.method} | "), line


@pytest.fixture(scope="module")
def iwp_synthesis():
    return synthesize(load_model_text(IWP, "iwp.yaml"))


@pytest.mark.slow
def test_acceleration_path_derivation(iwp_synthesis):
    s = iwp_synthesis
    assert s.design.path == "acceleration" and s.regular_form.delta2 == 0
    text = report.derivation_markdown(s)
    design = _sections(text)["4"]
    assert "path: acceleration)" in text
    assert "On the acceleration-level path x3* is implicit: $H_{1d}(x_1, x_2, x_3^*) = v$." in design
    assert "$$v = " in design and "\\zeta^* = \\frac" not in design and "(25, 41)" not in design
    assert "\n\n$\\delta_2 = 0$.\n\nWhere the certificate holds" in text and not text.endswith("\n\n")


@pytest.mark.slow
def test_case_I_derivation():
    s = synthesize(load_model_text(variant(CART, ("case: II", "case: I"),
                                           ("reference: {x: 0}", "reference: {theta: 0}"))))
    text = report.derivation_markdown(s)
    design = _sections(text)["4"]
    assert "## 4. Design, case I (eq. 7-18; path: case I)" in text
    assert "e_3 = x_3 - x_{3r} = " in design and "(7)$$" in design and "(9)$$" in design
    assert "(20)" not in design and "erratum 6" not in design
    # the chain of a constant reference: five zeros
    assert "Reference chain $r_0..r_4$: $0$, $0$, $0$, $0$, $0$." in design


def test_module_lists_its_public_names():
    assert set(report.__all__) == {"DERIVATION_TEMPLATE", "DERIVATION_MAX_OPS", "SIDE_FILE", "derivation_markdown",
                                   "derivation_side_text", "roles_sentences", "shown_path", "synthesis_dict",
                                   "residual_bound",
                                   "timings_dict", "write_synthesis"}
    for name in report.__all__:
        obj = getattr(report, name)
        if callable(obj):
            assert "Parameters\n    ----------" in obj.__doc__ and "Returns\n    -------" in obj.__doc__, name
