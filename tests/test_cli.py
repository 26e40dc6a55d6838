"""The command line: outputs, exit statuses, hostile model files."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import pytest
import sympy
from synth_models import CART, ROOT, variant

from ibismc_sym import __version__
from ibismc_sym.cli import COMMANDS, MAIN, main
from ibismc_sym.core.errors import EXIT_MEANINGS


@pytest.fixture(scope="module")
def cart_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    assert main([str(ROOT / "examples" / "cart_pendulum.yaml"), "-o", str(out), "--quiet", "--no-simulate"]) == 0
    return out / "cart_pendulum"


def write(tmp_path, text, name="model.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "ibismc_sym.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.slow
def test_synthesis_json_has_every_section(cart_out):
    data = json.loads((cart_out / "synthesis.json").read_text())
    assert data["model"]["name"] == "cart_pendulum"
    assert set(data["regular_form"]) >= {"G", "H1", "H2", "G2", "delta2"}
    assert [a["id"] for a in data["assumptions"]] == ["A2", "A3", "A4", "A5"]
    assert {a["status"] for a in data["assumptions"]} <= {"pass", "warn", "fail"}
    assert set(data["design"]) >= {"case", "x2_star", "x3_star", "x4_star", "sigma", "U"}
    assert all(c["holds"] for c in data["certificate"]) and len(data["certificate"]) == 6
    assert all(set(c) == {"identity", "holds", "method", "max_residual"} for c in data["certificate"])
    assert 0 < data["operation_counts"]["U"] <= 200
    assert "timings_s" not in data  # run to run they differ: timings.json holds them
    timings = json.loads((cart_out / "timings.json").read_text())
    assert list(timings["stages_s"]) == ["regular form", "assumptions", "design", "certificate"]


def test_expressions_in_json_are_sympy_parsable_in_x_and_parameters(cart_out):
    data = json.loads((cart_out / "synthesis.json").read_text())
    allowed = {"x1", "x2", "x3", "x4", "m", "M", "l", "g"}
    for key in ("G", "H1", "H2", "G2", "delta2"):
        # our own output, not user input: sympify is fine here
        expr = sympy.sympify(data["regular_form"][key], locals={n: sympy.Symbol(n) for n in allowed})
        assert {str(s) for s in expr.free_symbols} <= allowed, key
    H1 = sympy.sympify(data["regular_form"]["H1"], locals={n: sympy.Symbol(n) for n in allowed})
    g, l, x3, x4 = (sympy.Symbol(n) for n in ("g", "l", "x3", "x4"))
    assert sympy.simplify(H1 - sympy.tan(x3) * (g + 4 * l * x4**2 / (3 * sympy.cos(x3)))) == 0


def test_derivation_md_cites_the_paper(cart_out):
    text = (cart_out / "derivation.md").read_text()
    for piece in ("eq. 3-4", "(42", "$$H_1 =", "| A5 |", "Certificate", "\\operatorname{atanh}"):
        assert piece in text, piece


def test_version_and_help(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and __version__ in capsys.readouterr().out
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    out = capsys.readouterr().out
    assert e.value.code == 0 and "exit statuses:" in out
    # every command, with its one line
    listing = out.split("commands:\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert [line.split()[0] for line in listing] == ["MODEL.yaml", *COMMANDS]
    for line, c in zip(listing[1:], COMMANDS.values()):
        assert line.split(None, 1)[1] == c.summary


def _help(capsys, *argv) -> str:
    with pytest.raises(SystemExit) as e:
        main([*argv, "--help"])
    assert e.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("name", ["", *COMMANDS])
def test_every_commands_help_reads_the_same_way(capsys, name):
    """usage, "ibismc-synth NAME: summary.", the description, "Writes ...", the options, then the exit
    statuses as EXIT_MEANINGS' table, one a line."""
    out = _help(capsys, *([name] if name else []))
    prog = f"ibismc-synth {name}".strip()
    c = COMMANDS.get(name, MAIN)
    paragraphs = out.split("\n\n")
    assert paragraphs[0].startswith("usage: ")
    assert " ".join(paragraphs[1].split()) == f"{prog}: {c.summary}."
    assert " ".join(paragraphs[3].split()).startswith("Writes ")
    statuses = out.split("exit statuses:\n", 1)[1].splitlines()
    assert [line.split(None, 1) for line in statuses[:len(EXIT_MEANINGS)]] == \
        [[str(int(s)), m] for s, m in EXIT_MEANINGS.items()]
    assert "-q, --quiet" in out and "--version" in out


@pytest.mark.parametrize("argv,expected", [
    (["simulat", "x.yaml"], "unknown command 'simulat' (did you mean 'simulate'?)"),
    (["robustnes", "x.yaml"], "unknown command 'robustnes' (did you mean 'robustness'?)"),
    (["README.md"], "'README.md' is neither a command (simulate, tune, robustness, firmware, import, identify) nor a "
                    "model file (YAML, named *.yaml or *.yml)"),
    (["tune", "x.yaml", "--budjet", "3"], "unrecognized arguments: --budjet 3 (did you mean '--budget'?)"),
])
def test_a_mistyped_command_or_option_is_told_with_what_was_meant(capsys, argv, expected):
    with pytest.raises(SystemExit) as e:
        main(argv)
    err = capsys.readouterr().err
    assert e.value.code == 2 and expected in err, err
    assert "Traceback" not in err and "invalid YAML" not in err


@pytest.mark.slow
def test_invalid_model_exit_2_located_and_nothing_written(tmp_path):
    path = write(tmp_path, variant(CART, ("M11: -m*g*cos(theta)", "M11: -m*g*cos(thetaa)")))
    out = tmp_path / "out"
    proc = run_cli(path, "-o", out)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    line = next(l for l in proc.stderr.splitlines() if "thetaa" in l)
    assert line.startswith(f"{path}:10:") and "dynamics.M11: unknown name 'thetaa' (did you mean 'theta'?)" in line
    assert not out.exists()


@pytest.mark.parametrize("payload", [
    "__import__('os').system('touch PWNED')",
    "theta.__class__",
    "().__class__.__bases__[0].__subclasses__()",
    "(lambda: 1)()",
    "[theta for theta in (1, 2)]",
    "m[0]",
    "__builtins__",
    "open('PWNED', 'w')",
    "exec('1')",
])
def test_injection_is_refused_without_side_effect(tmp_path, monkeypatch, payload):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, variant(CART, ("M12: 4/(3*Xi)", f'M12: "{payload}"')))
    assert main([str(path), "-o", str(tmp_path / "out"), "-q"]) == 2
    assert not (tmp_path / "PWNED").exists()
    assert not (tmp_path / "out").exists()


def test_huge_power_is_refused_at_once(tmp_path, capsys):
    path = write(tmp_path, variant(CART, ("M12: 4/(3*Xi)", "M12: 9**9**9**9")))
    start = time.perf_counter()
    assert main([str(path), "-o", str(tmp_path / "out"), "-q"]) == 2
    assert time.perf_counter() - start < 5.0  # refusal, not evaluation: a real 9**9**9**9 never ends
    assert "dynamics.M12" in capsys.readouterr().err


@pytest.mark.slow
def test_assumption_failure_exit_3_names_it(tmp_path):
    path = write(tmp_path, variant(CART, ("theta: [-1.2, 1.2]", "theta: [-2, 2]")))
    proc = run_cli(path, "-o", tmp_path / "out", "-q")
    assert proc.returncode == 3
    assert "assumption A5 fails" in proc.stderr and "pi/2" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()


def test_regular_form_failure_exit_3(tmp_path, capsys):
    path = write(tmp_path, variant(CART, ("M12: 4/(3*Xi)", "M12: 4*dx/(3*Xi)")))
    assert main([str(path), "-o", str(tmp_path / "out"), "-q"]) == 3
    assert "no regular form" in capsys.readouterr().err


@pytest.mark.slow
def test_certificate_failure_exit_4(tmp_path, monkeypatch, capsys):
    from test_synthesis import paper_eq42

    from ibismc_sym.synthesis import design
    monkeypatch.setattr(design, "virtual_velocity", paper_eq42)
    assert main([str(ROOT / "examples" / "cart_pendulum.yaml"), "-o", str(tmp_path / "out"), "-q"]) == 4
    assert "certificate fails: e3'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_missing_file_exit_2(tmp_path, capsys):
    assert main([str(tmp_path / "nope.yaml"), "-q"]) == 2
    assert "nope.yaml" in capsys.readouterr().err


@pytest.mark.slow
def test_quiet_prints_nothing_on_success(tmp_path):
    proc = run_cli(ROOT / "examples" / "cart_pendulum.yaml", "-o", tmp_path / "out", "-q", "--no-simulate")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and proc.stderr == ""


def test_the_basic_command_does_not_import_the_other_commands_modules():
    """Each command's own module (tuning, identification, robustness, the MJCF importer) is imported
    when that command runs, not by every `ibismc-synth FILE`; its function is still reachable by
    the name it had in ibismc_sym.cli."""
    own = ("ibismc_sym.cli.tune_command", "ibismc_sym.cli.identify_command", "ibismc_sym.cli.robustness_command",
           "ibismc_sym.cli.firmware_command", "ibismc_sym.cli.import_command",
           "ibismc_sym.analysis.identification", "ibismc_sym.analysis.tuning", "ibismc_sym.model.importers.mjcf")
    probe = ("import json, sys; import ibismc_sym.cli as cli; before = sorted(sys.modules); "
             "name = cli.run_identify.__name__; print(json.dumps([before, name, sorted(sys.modules)]))")
    before, name, after = json.loads(subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                                                    check=True, timeout=120).stdout)
    assert not set(own) & set(before)
    assert name == "run_identify"
    assert {"ibismc_sym.cli.identify_command", "ibismc_sym.analysis.identification"} <= set(after)
