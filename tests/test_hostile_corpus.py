"""A corpus of hostile and unusual model files, by class: each case has its expected exit
status, prints no traceback, writes nothing when it fails (and leaves an earlier good result
whole), and ends in bounded time.  Mutations of the paper's cart-pendulum: most of them of its file in
the roles' form (tests/models/old_form/cart_pendulum.yaml, which every old file still is), the class
"listed" of examples/cart_pendulum.yaml, whose coordinates are listed by name, with units."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ibismc_sym.cli import main
from ibismc_sym.core.budget import BUDGET_VARIABLE, OLD_BUDGET_VARIABLE

ROOT = Path(__file__).resolve().parents[1]
BASE = (ROOT / "tests" / "models" / "old_form" / "cart_pendulum.yaml").read_text()
LISTED = (ROOT / "examples" / "cart_pendulum.yaml").read_text()
SYMBOLIC_BUDGET_S = 30.0  # the total in this test (exit 7 beyond it): the cart takes about 4 s, a loaded machine more
SLOWEST_S = 60.0  # no case may take longer than this, whatever it is


def sub(old: str, new: str) -> str:
    assert old in BASE, old
    return BASE.replace(old, new, 1)


def line(key: str, value: str) -> str:
    """The base file with the line that starts with `key` replaced by `key value`."""
    pattern = re.compile(rf"^(\s*){re.escape(key)}.*$", re.M)
    assert pattern.search(BASE), key
    return pattern.sub(lambda m: f"{m.group(1)}{key} {value}", BASE, count=1)


PARAMS = "parameters: {m: 0.23, M: 2.5, l: 0.36, g: 9.81}"


def param(name: str, value: str = "1.0") -> str:
    return sub(PARAMS, PARAMS[:-1] + f", {name}: {value}}}")


CASES: list[tuple[str, str, str, int]] = []  # (class, id, text, expected exit status)


def case(cls: str, ident: str, text: str, status: int) -> None:
    CASES.append((cls, ident, text, status))


# --- YAML and structure ------------------------------------------------------------------
for i, text in enumerate(["", "just a string", "- a\n- list\n", "{", "name: [unclosed", "\t", "? complex\n: key\n",
                          "a: &x 1\nb: *x\n", "name: a\nname: b\n", BASE + "extra_key: 1\n",
                          "\x00\x01\x02", BASE.replace("coordinates:", "coordinates:\n  - oops", 1),
                          "x:\n" + "  " * 1 + "[" * 50 + "]" * 50 + "\n"]):
    case("yaml", f"structure-{i}", text, 2)
# (`design` may be left out: the case from the reference, the gains proposed; tests/test_readme_walkthrough.py)
for key in ("name:", "coordinates:", "parameters:", "dynamics:", "input:"):
    case("yaml", f"missing-{key[:-1]}", re.sub(rf"^{key}.*(\n  .*)*", "", BASE, count=1, flags=re.M), 2)
case("yaml", "huge-file", BASE + "#" * (1 << 21), 2)

# --- names -----------------------------------------------------------------------------------
for name in ("NAN", "HUGE_VAL", "NULL", "errno", "M_PI", "CART_PENDULUM_STATUS_OK", "cart_pendulum_law", "kappa",
             "eta", "u_limit", "b_min", "state_limit", "_hidden", "1abc", "lambda", "int", "sin", "x1", "sigma",
             "t", "r5", "kappa1", "a-b", "é"):
    case("names", f"param-{name}", param(name), 2)
case("names", "duplicate-parameter-and-coordinate", param("theta"), 2)
case("names", "model-name-keyword", line("name:", "int"), 2)
case("names", "model-name-bad", line("name:", "'cart pendulum'"), 2)
case("names", "coordinate-reserved", sub("name: x, velocity: dx", "name: z, velocity: dx"), 2)

# --- numbers and expressions -------------------------------------------------------------
for ident, value in [("exp-tower", "exp(exp(exp(100)))"), ("cos-exp", "cos(exp(exp(60)))"),
                     ("power-tower", "9**9**9**9"), ("huge-literal", "1" + "0" * 400), ("nan", ".nan"),
                     ("inf", ".inf"), ("string", "'heavy'"), ("bool", "true"), ("null", "null"),
                     ("negative-mass-ok-parse", "-0.23")]:
    expected = 0 if ident == "negative-mass-ok-parse" else 2
    if expected == 2:
        case("numbers", ident, sub("m: 0.23", f"m: {value}"), expected)
for ident, expr in [("unknown-name", "thetaa"), ("unknown-function", "foo(theta)"),
                    ("injection", "__import__('os').system('echo pwned')"), ("lambda", "(lambda: 1)()"),
                    ("attribute", "theta.real"), ("subscript", "theta[0]"), ("comparison", "theta < 1"),
                    ("starred", "*theta"), ("walrus", "(a := 1)"), ("fstring", "f'{theta}'"),
                    ("long", "+".join(["theta"] * 5000)), ("deep", "(" * 300 + "theta" + ")" * 300),
                    ("keyword-arg", "sin(x=theta)"), ("too-many-args", "sin(theta, theta)"),
                    ("empty", "''"), ("huge-power", "theta**100000")]:
    case("expressions", ident, line("M11:", expr), 2)

# --- the method: regular form, assumptions, non-smooth, degenerate -----------------------
case("method", "no-regular-form", line("M12:", "4*dx/(3*Xi)"), 3)
case("method", "G2-zero-on-domain", sub("domain: {theta: [-1.2, 1.2]}", "domain: {theta: [-2, 2]}"), 3)
case("method", "M22-zero", line("M22:", "0"), 3)
case("method", "coulomb-friction", line("M11:", "-m*g*cos(theta)*sin(theta)/Xi - 0.1*sign(dx)"), 2)
case("method", "abs-theta", line("M21:", "(M + m)*g*sin(abs(theta))/(l*Xi)"), 2)
case("method", "sqrt-dx2", line("M11:", "-m*g*cos(theta)*sin(theta)/Xi - 0.1*sqrt(dx**2)"), 2)
case("method", "zero-masses", sub(PARAMS, "parameters: {m: 0, M: 0, l: 0.36, g: 9.81}"), 3)
case("method", "zero-length", sub(PARAMS, "parameters: {m: 0.23, M: 2.5, l: 0, g: 9.81}"), 3)
case("method", "not-an-equilibrium", line("M21:", "(M + m)*g*sin(theta)/(l*Xi) + 1"), 3)
case("method", "input-map-not-invertible", line("u:", "U**3 - m*l*dtheta**2*sin(theta)"), 3)

# --- not real on the domain, and nested too deeply: refused at load, at the call --------------
M21 = "(M + m)*g*sin(theta)/(l*Xi)"
SIN_CHAIN_55 = "sin(" * 55 + "theta" + ")" * 55
# case id -> (the refused call or the start of the chain, a fragment of the message)
LOCATED = {
    "sqrt-of-theta-too-slow": ("sqrt(theta)", "sqrt(theta) is not real for theta < 0, inside the domain "
                                              "theta in [-1.2, 1.2]"),
    "log-of-a-coordinate": ("log(theta)", "log(theta) is not real for theta <= 0"),
    "acos-of-2-theta": ("acos(2*theta)", "acos(2*theta) is not real where |2*theta| > 1"),
    "fractional-power-of-a-coordinate": ("theta**(3/2)", "theta**(3/2) is not real for theta < 0"),
    "fractional-power-of-a-velocity": ("dx**0.5", "dx**0.5 is not real for dx < 0 (dx is not bounded"),
    "sin-chain-55": ("sin(" * 9, "function calls are nested too deeply (more than 8 levels)"),
    "sin-chain-in-definitions": ("sin(sin(sin(sin(sin(S4)))))", "counting the definitions it uses"),
}
case("realness", "sqrt-of-theta-too-slow", line("M21:", f"{M21}*sqrt(theta)"), 2)
case("realness", "log-of-a-coordinate", line("M11:", "-m*g*cos(theta)*sin(theta)/Xi + 0.01*log(theta)"), 2)
case("realness", "acos-of-2-theta", line("M21:", f"{M21}*acos(2*theta)"), 2)
case("realness", "fractional-power-of-a-coordinate", line("M21:", f"{M21}*(1 + theta**(3/2))"), 2)
case("realness", "fractional-power-of-a-velocity", line("M11:", "-m*g*cos(theta)*sin(theta)/Xi - 0.1*dx**0.5"), 2)
case("realness", "sin-chain-55", line("M11:", f"-m*g*cos(theta)*{SIN_CHAIN_55}/Xi"), 2)
case("realness", "sin-chain-in-definitions",
     sub("  Xi: 4/3*(M + m) - m*cos(theta)**2",
         "  Xi: 4/3*(M + m) - m*cos(theta)**2\n  S4: sin(sin(sin(sin(theta))))\n  S9: sin(sin(sin(sin(sin(S4)))))"), 2)
case("realness", "sqrt-of-parameters-is-fine", line("M21:", f"{M21}*sqrt(M/(M + m))/sqrt(M/(M + m))"), 0)
case("realness", "sqrt-always-positive-is-fine",
     line("u:", "U - m*l*dtheta**2*sin(theta)*sqrt(dx**2 + 1)/sqrt(1 + dx**2)"), 0)
case("realness", "log-always-positive-is-fine",
     line("M11:", "-m*g*cos(theta)*sin(theta)/Xi*log(exp(1) + 0*theta**2)"), 0)
# the classes of held-out hostile files: these run with the default budget, not SYMBOLIC_BUDGET_S
DEFAULT_BUDGET = {"sqrt-of-theta-too-slow", "sin-chain-55"}

# --- references ----------------------------------------------------------------------------
for ident, ref, status in [("one-over-t", "1/t", 2), ("log-t", "log(t)", 2), ("abs", "abs(t - 1)", 2),
                           ("sqrt-t", "sqrt(t)", 2), ("tan-pole", "tan(t)", 2), ("sign", "sign(t - 2)", 2),
                           ("wrong-coordinate", None, 2), ("two-keys", None, 2), ("unknown-name", "q*t", 2)]:
    if ident == "wrong-coordinate":
        text = line("reference:", "{theta: 0}")
    elif ident == "two-keys":
        text = line("reference:", "{x: 0, theta: 0}")
    else:
        text = line("reference:", f"{{x: {ref}}}")
    case("references", ident, text, status)

# --- simulation ------------------------------------------------------------------------------
for ident, old, new in [("too-many-samples", "  duration: 10\n  controller_period: 0.001",
                         "  duration: 1e6\n  controller_period: 1e-9"),
                        ("negative-duration", "  duration: 10", "  duration: -1"),
                        ("period-longer", "  controller_period: 0.001", "  controller_period: 20"),
                        ("zero-period", "  controller_period: 0.001", "  controller_period: 0"),
                        ("unknown-initial", "initial: {x: 0.2,", "initial: {q: 0.2,"),
                        ("disturbance-unknown-coordinate", "disturbance: {theta:", "disturbance: {phi:"),
                        ("disturbance-unknown-name", "x1 + 3*sin(x3)", "x1 + 3*sin(x9)"),
                        ("initial-string", "initial: {x: 0.2,", "initial: {x: 'far',")]:
    case("simulation", ident, sub(old, new), 2)

# --- scenarios -----------------------------------------------------------------------------
for ident, old, new in [("bad-channel", "{channel: actuated, value: 0.5}", "{channel: sideways, value: 0.5}"),
                        ("negative-count", "  count: 6", "  count: -6"),
                        ("box-reversed", "x: [-0.6, 0.6]", "x: [0.6, -0.6]"),
                        ("rates-not-list", "  rates: [100]", "  rates: 100"),
                        ("band-unknown", "bands: {x: 0.02,", "bands: {q: 0.02,"),
                        ("unknown-key", "  seed: 0", "  seed: 0\n  colour: red"),
                        ("fractional-draws", "  draws: 1", "  draws: 1.5"),
                        ("negative-rate", "  rates: [100]", "  rates: [-100]")]:
    case("scenarios", ident, sub(old, new), 2)

# --- coordinates listed by name, and units -------------------------------------------------
def listed(old: str, new: str) -> str:
    assert old in LISTED, old
    return LISTED.replace(old, new, 1)


GAIN = "gain: -cos(theta)/(l*Xi)}"
for ident, old, new, status in [
        ("three-coordinates", "{x: dx, theta: dtheta}", "{x: dx, theta: dtheta, y: dy}", 2),
        ("mixed-forms", "{x: dx, theta: dtheta}", "{x: dx, theta: dtheta, unactuated: {name: q, velocity: dq}}", 2),
        ("velocity-mapping", "{x: dx, theta: dtheta}", "{x: {name: dx}, theta: dtheta}", 2),
        ("coordinate-reserved", "{x: dx, theta: dtheta}", "{sigma: dx, theta: dtheta}", 2),
        ("m-keys", "  x: {drift: -m*g*cos(theta)*sin(theta)/Xi, gain: 4/(3*Xi)}",
         "  M11: -m*g*cos(theta)*sin(theta)/Xi\n  M12: 4/(3*Xi)", 2),
        ("missing-gain", ", gain: 4/(3*Xi)}", "}", 2),
        ("unknown-coordinate-equation", "  theta: {drift:", "  phi: {drift:", 2),
        ("both-orders-fail", GAIN, "gain: -cos(theta)/(l*Xi)*(1 + x**2)}", 3),
        ("reference-on-the-other", "reference: {x: 0}", "reference: {theta: 0}", 3),
        ("channel-a-role", "{channel: theta, value: 0.5}", "{channel: actuated, value: 0.5}", 2),
        ("listed-the-other-way", "{x: dx, theta: dtheta}", "{theta: dtheta, x: dx}", 0),
        ("unit-unknown", "limit: 100 N", "limit: 100 blargh", 2),
        ("unit-exponent", "limit: 100 N", "limit: 100 m**999", 2),
        ("unit-dunder", "limit: 100 N", "limit: 100 __class__", 2),
        ("unit-long", "limit: 100 N", "limit: 100 " + "m*" * 40 + "m", 2),
        ("unit-on-a-name", "  physical: u\n", "  physical: u N\n", 2),
        ("unit-in-an-expression", "reference: {x: 0}", "reference: {x: 20 cm}", 2),
        ("unit-wrong-dimension", "theta: 45 deg,", "theta: 45 cm,", 2),
        ("bare-degrees", "theta: 45 deg,", "theta: 45,", 2),
        ("domain-in-degrees", "domain: {theta: [-1.2, 1.2]}", "domain: {theta: [-60, 60]}", 2),
        ("start-outside-the-domain", "theta: 45 deg,", "theta: 80 deg,", 2),
        ("time-not-a-time", "  controller_period: 0.001", "  controller_period: 1 m", 2)]:
    case("listed", ident, listed(old, new), status)

# --- text copied into generated files: accepted and escaped ------------------------------
for ident, desc in [("backslash", r"'C:\Users\Nick'"), ("nul", '"nul\\0byte"'), ("comment", "'a */ b /* c'"),
                    ("unicode", "'Wagen mit Pendel — θ ≈ 45°'")]:
    case("text", ident, line("description:", desc), 0)

CLASSES = sorted({c for c, *_ in CASES})


@pytest.fixture(scope="module")
def budget():
    mp = pytest.MonkeyPatch()
    mp.setenv(BUDGET_VARIABLE, str(SYMBOLIC_BUDGET_S))
    yield
    mp.undo()


def test_the_corpus_is_large_and_covers_every_class():
    assert len(CASES) >= 100
    assert {"yaml", "names", "numbers", "expressions", "method", "realness", "references", "simulation",
            "scenarios", "listed", "text"} <= set(CLASSES)


@pytest.mark.slow
@pytest.mark.parametrize("cls,ident,text,status", CASES, ids=[f"{c}-{i}" for c, i, *_ in CASES])
def test_hostile_case(cls, ident, text, status, tmp_path, capsys, budget, monkeypatch):
    if ident in DEFAULT_BUDGET:
        monkeypatch.delenv(BUDGET_VARIABLE, raising=False)
        monkeypatch.delenv(OLD_BUDGET_VARIABLE, raising=False)
    path = tmp_path / "model.yaml"
    path.write_bytes(text.encode("utf-8", "surrogatepass"))
    out = tmp_path / "out"
    start = time.perf_counter()
    got = main([str(path), "-o", str(out), "--no-simulate", "-q"])
    took = time.perf_counter() - start
    err = capsys.readouterr().err
    assert got == status, err
    assert "Traceback" not in err and "internal error" not in err
    assert took < SLOWEST_S
    if status == 0:
        assert (out / "cart_pendulum" / "cart_pendulum.c").exists()
        return
    assert err.strip(), "a failure says why"
    if status == 2:
        assert all(re.match(r".+:\d+:\d+: ", ln) for ln in err.strip().splitlines()), err
    if ident in LOCATED:  # one problem, at the call, saying which function, argument and range
        call, fragment = LOCATED[ident]
        (problem,) = err.strip().splitlines()
        assert fragment in problem, problem
        number = next(n for n, ln in enumerate(text.splitlines(), start=1) if call in ln)
        column = text.splitlines()[number - 1].index(call) + 1
        if ident == "sin-chain-55":  # at the call one level beyond the bound
            column += len(call) - len("sin(")
        assert problem.startswith(f"{path}:{number}:{column}: "), problem
        assert took < 10.0, took  # at load, not after the symbolic budget
    if status in (3, 4):  # the method's failures name the model key to change
        assert all(re.search(r": (dynamics|mechanics|input|domain|design|reference)[.:,]", ln)
                   for ln in err.strip().splitlines()), err
    leftovers = [p for p in out.rglob("*")] if out.exists() else []
    assert not [p for p in leftovers if p.is_file()], leftovers


@pytest.mark.slow
def test_a_failed_run_leaves_a_previous_good_result_whole(tmp_path, budget):
    good = tmp_path / "model.yaml"
    good.write_text(BASE)
    out = tmp_path / "out"
    assert main([str(good), "-o", str(out), "--no-simulate", "-q"]) == 0
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    bad = tmp_path / "bad.yaml"
    bad.write_text(line("M12:", "4*dx/(3*Xi)"))
    assert main([str(bad), "-o", str(out), "--no-simulate", "-q"]) == 3
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before


@pytest.mark.parametrize("ident", sorted(DEFAULT_BUDGET))
def test_the_held_out_classes_end_within_a_minute_as_a_command(ident, tmp_path):
    """The command, from the interpreter's start, with the default budget."""
    text = next(t for _, i, t, _ in CASES if i == ident)
    path = tmp_path / "model.yaml"
    path.write_text(text)
    env = {k: v for k, v in os.environ.items() if k not in (BUDGET_VARIABLE, OLD_BUDGET_VARIABLE)}
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "ibismc_sym.cli", str(path), "-o", str(tmp_path / "out"),
                           "--no-simulate", "-q"], capture_output=True, text=True, env=env, timeout=120)
    took = time.perf_counter() - start
    assert done.returncode == 2, done.stderr
    assert took < SLOWEST_S, took
