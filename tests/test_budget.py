"""The symbolic budget: one total for a run's stages, not one per stage (ibismc_sym.core.budget)."""

from __future__ import annotations

import re
import threading
import time
from pathlib import Path

import pytest

from ibismc_sym.cli import main
from ibismc_sym.core import budget as budget_module
from ibismc_sym.core.budget import (
    BUDGET_VARIABLE,
    DEFAULT_SYMBOLIC_BUDGET_S,
    OLD_BUDGET_VARIABLE,
    BudgetExceeded,
    symbolic_budget,
    symbolic_budget_s,
    time_budget,
)
from ibismc_sym.synthesis import stages as synthesis_module
from ibismc_sym.synthesis.stages import synthesize_file

ROOT = Path(__file__).resolve().parents[1]
CART = ROOT / "examples" / "cart_pendulum.yaml"
LEFT = re.compile(r"did not finish within the ([0-9.]+) s left of the symbolic budget \(([0-9.]+) s for the whole run")


@pytest.fixture
def no_budget_variables(monkeypatch):
    monkeypatch.delenv(BUDGET_VARIABLE, raising=False)
    monkeypatch.delenv(OLD_BUDGET_VARIABLE, raising=False)


def test_the_default_and_the_variables(monkeypatch, no_budget_variables):
    assert symbolic_budget_s() == DEFAULT_SYMBOLIC_BUDGET_S == 120.0
    monkeypatch.setenv(OLD_BUDGET_VARIABLE, "7")  # the former name still works
    assert symbolic_budget_s() == 7.0
    monkeypatch.setenv(BUDGET_VARIABLE, "3.5")  # and the new one wins
    assert symbolic_budget_s() == 3.5
    monkeypatch.setenv(BUDGET_VARIABLE, "-1")  # not a positive number: unset
    assert symbolic_budget_s() == 7.0
    monkeypatch.setenv(OLD_BUDGET_VARIABLE, "soon")
    assert symbolic_budget_s() == DEFAULT_SYMBOLIC_BUDGET_S


def test_stages_share_one_total():
    with symbolic_budget(1.0) as run:
        with time_budget("first"):
            time.sleep(0.6)
        start = time.monotonic()
        with pytest.raises(BudgetExceeded, match=r"^second: did not finish within the 0\.[34]\d* s left") as err:
            with time_budget("second", hint="simplify it"):
                time.sleep(5)  # a fresh budget per stage would let this run 1 s
        assert time.monotonic() - start < 0.6
    assert err.value.exit_status == 7 and err.value.args[0].endswith("; simplify it")
    assert run.spent_s == pytest.approx(1.0, abs=0.1)


def test_a_stage_that_begins_with_nothing_left_ends_at_once():
    with symbolic_budget(0.2):
        with time_budget("first"):
            time.sleep(0.15)
        with pytest.raises(BudgetExceeded):
            with time_budget("second"):
                time.sleep(0.1)  # runs past what is left
        with pytest.raises(BudgetExceeded, match="^third: "):
            with time_budget("third"):
                raise AssertionError("must not run")  # pragma: no cover


def test_a_stage_outside_a_run_is_a_run_of_its_own(monkeypatch):
    monkeypatch.setenv(BUDGET_VARIABLE, "0.3")
    for _ in range(2):  # each gets the whole budget
        with time_budget("alone"):
            time.sleep(0.2)
    with pytest.raises(BudgetExceeded, match="0.3 s left"):
        with time_budget("alone"):
            time.sleep(1)


def test_a_nested_run_joins_the_outer_one():
    with symbolic_budget(0.5) as outer:
        with symbolic_budget(100.0) as inner:
            assert inner is outer


def test_outside_the_main_thread_nothing_is_interrupted():
    done = []

    def work():
        with symbolic_budget(0.05):
            with time_budget("thread"):
                time.sleep(0.2)
        done.append(True)
    thread = threading.Thread(target=work)
    thread.start()
    thread.join()
    assert done == [True]


def _slow(seconds: float, real):
    def wrapped(*args, **kwargs):
        time.sleep(seconds)
        return real(*args, **kwargs)
    return wrapped


@pytest.fixture(scope="module")
def cart_regular_form():
    """The cart's regular form, derived outside any budget: the tests below replace the stage by a
    stand-in of a known duration, so that the figures do not depend on the machine's speed."""
    from ibismc_sym.model.loading import load_model
    from ibismc_sym.synthesis.regular_form import derive_regular_form
    return derive_regular_form(load_model(str(CART)))


def _takes(seconds: float, result):
    def stand_in(*args, **kwargs):  # noqa: ARG001 -- the stage's signature
        time.sleep(seconds)
        return result
    return stand_in


def test_a_slow_model_fails_in_a_later_stage_with_what_is_left(monkeypatch, cart_regular_form):
    """Reading the model, the regular form and the assumptions draw on one budget: a slow regular
    form leaves the assumptions what remains, and they fail with that, not with a budget of their own."""
    monkeypatch.setenv(BUDGET_VARIABLE, "4")
    monkeypatch.setattr(synthesis_module, "derive_regular_form", _takes(2.5, cart_regular_form))
    monkeypatch.setattr(synthesis_module, "factorize", _slow(30.0, synthesis_module.factorize))
    started: dict[str, float] = {}
    start = time.monotonic()
    with pytest.raises(BudgetExceeded) as err:
        synthesize_file(str(CART), progress=lambda stage: started.setdefault(stage, time.monotonic() - start))
    took = time.monotonic() - start
    assert list(started) == ["reading model", "regular form", "assumptions"]
    message = err.value.args[0]
    assert message.startswith("assumptions: ") and "narrow `domain`" in message
    left, total = map(float, LEFT.search(message).groups())
    assert total == 4.0
    assert left == pytest.approx(4.0 - started["assumptions"], abs=0.3)  # what the earlier stages left
    assert took == pytest.approx(4.0, abs=0.5)  # the whole run, reading the model too, within the total


def test_the_command_reports_the_stage_and_exit_status_7(monkeypatch, tmp_path, capsys, cart_regular_form):
    monkeypatch.setenv(OLD_BUDGET_VARIABLE, "5")  # through the former name
    monkeypatch.setattr(synthesis_module, "derive_regular_form", _takes(2.0, cart_regular_form))
    monkeypatch.setattr(synthesis_module, "derive_design", _slow(30.0, synthesis_module.derive_design))
    start = time.monotonic()
    status = main([str(CART), "-o", str(tmp_path), "--no-simulate", "-q"])
    assert status == 7 and time.monotonic() - start < 5.5
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"{CART}: design: did not finish within the ")
    left, total = map(float, LEFT.search(line).groups())
    assert total == 5.0 and left < 3.0  # the regular form's 2 s are gone
    assert "(5 s for the whole run, $IBISMC_SYMBOLIC_BUDGET_S; too large or too slow); simplify drift(x) and " \
           "gain(x) (H1 is differentiated three times)" in line  # in the file's words: it lists x by name
    assert not list(tmp_path.iterdir())


def test_the_module_keeps_its_former_names():
    assert budget_module.stage_budget_s is budget_module.symbolic_budget_s
    assert budget_module.DEFAULT_STAGE_BUDGET_S == budget_module.DEFAULT_SYMBOLIC_BUDGET_S
