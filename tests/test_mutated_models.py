"""Property: a mutated model file (a parameter set to 0, negative, huge or tiny; an expression perturbed;
a key dropped) loads and synthesizes, or ends with the tool's own error (an IbismcError: exit 2, 3 or
7), never another exception.  Hypothesis draws the mutations of three bundled examples (the `dynamics`
cart-pendulum, the `mechanics` DC-motor cart and ball-and-beam), derandomized so that every run tries
the same files; each synthesis runs under a short symbolic budget (exit 7 beyond it counts as the
tool's own answer).  $IBISMC_MUTATION_EXAMPLES sets how many files are tried (default 10: a few tens
of seconds).
"""

from __future__ import annotations

import io
import os
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from ruamel.yaml import YAML

from ibismc_sym.core.budget import symbolic_budget
from ibismc_sym.core.errors import IbismcError
from ibismc_sym.model.loading import load_model_text
from ibismc_sym.synthesis.stages import synthesize

ROOT = Path(__file__).resolve().parents[1]
BASES = ("cart_pendulum", "cart_pendulum_dc_motor", "ball_and_beam")
BUDGET_S = 6.0
EXAMPLES = int(os.environ.get("IBISMC_MUTATION_EXAMPLES", "10"))
EXPRESSION_KEYS = ("dynamics", "mechanics", "definitions", "input")
PERTURBATIONS = (
    lambda v, s: "0",
    lambda v, s: f"({v}) - ({v})",  # identically 0
    lambda v, s: f"1/({v})",
    lambda v, s: f"({v})**2",
    lambda v, s: f"({v}) + 1",
    lambda v, s: f"({v})*{s}",
    lambda v, s: f"({v})/{s}",
    lambda v, s: f"sqrt({v})",
    lambda v, s: f"({v}) + 0.001*{s}**3",
)
VALUES = (0.0, -1.0, 1e300, 1e-300, -0.5, 1e12)


def _yaml() -> YAML:
    y = YAML(typ="safe", pure=True)
    y.default_flow_style = None
    return y


def _load(name: str) -> dict:
    return _yaml().load((ROOT / "examples" / f"{name}.yaml").read_text())


def _dump(data: dict) -> str:
    out = io.StringIO()
    _yaml().dump(data, out)
    return out.getvalue()


def _expression_slots(data: dict) -> list[tuple[str, ...]]:
    slots = []
    for key in EXPRESSION_KEYS:
        section = data.get(key)
        if not isinstance(section, dict):
            continue
        for k, v in section.items():
            if isinstance(v, str):
                slots.append((key, k))
            elif isinstance(v, dict):
                slots += [(key, k, kk) for kk, vv in v.items() if isinstance(vv, str)]
    return slots


@st.composite
def mutated(draw) -> str:
    """The text of a bundled example with one to three mutations."""
    data = _load(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(("parameter", "expression", "drop")))
        if kind == "parameter" and data.get("parameters"):
            name = draw(st.sampled_from(sorted(data["parameters"])))
            value = draw(st.sampled_from(VALUES))
            data["parameters"][name] = value if value else 0  # 0 as an integer too, the way a user writes it
        elif kind == "expression":
            slots = _expression_slots(data)
            if not slots:
                continue
            path = draw(st.sampled_from(slots))
            section = data
            for k in path[:-1]:
                section = section[k]
            symbols = sorted(data.get("parameters", {})) or ["1"]
            f = draw(st.sampled_from(PERTURBATIONS))
            section[path[-1]] = f(section[path[-1]], draw(st.sampled_from(symbols)))
        else:
            top = draw(st.sampled_from(sorted(data)))
            if isinstance(data[top], dict) and data[top] and draw(st.booleans()):
                del data[top][draw(st.sampled_from(sorted(data[top])))]
            else:
                del data[top]
    return _dump(data)


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(mutated())
def test_a_mutated_model_loads_and_synthesizes_or_says_why(text):
    try:
        model = load_model_text(text, "mutated.yaml")
    except IbismcError:
        return
    with symbolic_budget(BUDGET_S):
        try:
            synthesize(model)
        except IbismcError as err:
            assert str(err).strip(), "an error must say what is wrong"
