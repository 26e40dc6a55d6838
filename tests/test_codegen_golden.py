"""Golden files of the generated cart-pendulum code, in tests/golden/cart_pendulum/.

They are apart from the demo's output (generated/), so `make demo` can never approve a
regression: a template, printer or synthesis change, or a retuned example, shows up here as a
readable diff; when the change is intended, run `pytest tests/test_codegen_golden.py
--update-golden` and review `git diff tests/golden`.
"""

from __future__ import annotations

import difflib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = Path(__file__).resolve().parent / "golden" / "cart_pendulum"
TEXT_FILES = ("cart_pendulum.h", "cart_pendulum.c", "cart_pendulum.py", "example_main.c", "Makefile",
              "CMakeLists.txt", "cart_pendulum_interface.json", "cart_pendulum_misra.md")


MODEL = ROOT / "examples" / "cart_pendulum.yaml"


@pytest.fixture(scope="module")
def golden_synthesis():
    from ibismc_sym.model.loading import load_model
    from ibismc_sym.synthesis.stages import synthesize
    return synthesize(load_model(str(MODEL)))


@pytest.fixture(scope="module")
def rendered(golden_synthesis):
    from ibismc_sym.codegen import render_all
    return render_all(golden_synthesis)


@pytest.mark.slow
@pytest.mark.parametrize("fname", TEXT_FILES)
def test_golden(rendered, fname, update_golden):
    new = rendered[fname].decode()
    path = GOLDEN / fname
    if update_golden:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(new)
        return
    if not path.exists():
        pytest.fail(f"no golden file {path}; run pytest --update-golden")
    old = path.read_text()
    if old != new:
        diff = "".join(difflib.unified_diff(old.splitlines(True), new.splitlines(True),
                                            f"tests/golden/cart_pendulum/{fname}", f"rendered now/{fname}", n=2))
        lines = diff.splitlines()
        shown = "\n".join(lines[:120]) + (f"\n... ({len(lines) - 120} more diff lines)" if len(lines) > 120 else "")
        pytest.fail(f"{fname} differs from its golden file (rerun with --update-golden if intended):\n{shown}",
                    pytrace=False)


def test_every_file_is_covered(rendered):
    assert set(rendered) == {*TEXT_FILES, "cart_pendulum.casadi"}


def test_output_is_deterministic(golden_synthesis, rendered):
    from ibismc_sym.codegen import render_all
    again = render_all(golden_synthesis)
    assert again == rendered  # byte-identical, the .casadi file included


def test_write_code_writes_what_render_all_renders(cart_synthesis, cart_generated):
    from ibismc_sym.codegen import render_all
    for fname, data in render_all(cart_synthesis).items():
        assert (cart_generated / fname).read_bytes() == data


def test_preamble_says_generated(rendered):
    for fname in TEXT_FILES:
        if fname.endswith(".json"):
            continue  # JSON has no comments; the contract names its generator by its keys
        head = rendered[fname].decode().splitlines()[:6]
        assert any("Do not edit" in line for line in head), fname
