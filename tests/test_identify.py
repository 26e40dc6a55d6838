"""`ibismc-synth identify`: known parameters recovered from synthetic runs of a QUBE-class Furuta
pendulum and an IP02-class cart (made by tests/identify_data.py, an RK4 of the loader's sympy
expressions that the fit's CasADi graph does not share), within their intervals; the Furuta's
damping and back-EMF named as the combination they act through; the new model file; the
excitation signal; the command line end to end."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import sympy
from identify_data import synthetic_run, write_log

from ibismc_sym.analysis.identification import excitation, excitation_csv, fit_percent, identify
from ibismc_sym.analysis.identification.model_text import identified_text, interval_text, rounded_up
from ibismc_sym.analysis.identification.statistics import analyse, with_correlated_residuals
from ibismc_sym.cli import main
from ibismc_sym.model.loading import load_model, load_model_text

ROOT = Path(__file__).resolve().parent.parent
FURUTA = ROOT / "examples" / "identify" / "qube_furuta.yaml"
IP02 = ROOT / "examples" / "identify" / "ip02_cart.yaml"
ENCODER = 2 * math.pi / 2048
HANGING = (0.0, 0.0, math.pi, 0.0)


def _true(model, free, factor=1.15):
    values = dict(model.parameters)
    for n in free:
        values[n] *= factor
    return values


@pytest.fixture(scope="module")
def furuta():
    return load_model(FURUTA)


@pytest.fixture(scope="module")
def furuta_runs(furuta, tmp_path_factory):
    """Two noisy 4 s runs of a Furuta whose Dr, Dp, km, Jr are 15 % off the datasheet."""
    folder = tmp_path_factory.mktemp("furuta")
    true = _true(furuta, ("Dr", "Dp", "km", "Jr"))
    paths = []
    for i, (amp, seed) in enumerate([(3.0, 1), (2.0, 2)]):
        t, u, sig, _ = synthetic_run(furuta, true, HANGING, 4.0, 1000, amp, seed, {"theta": 5e-4, "alpha": 5e-4},
                                     {"theta": ENCODER, "alpha": ENCODER}, f0=0.3, f1=4.0)
        paths.append(write_log(folder / f"run{i}.csv", t, u, sig, "V"))
    return true, paths


@pytest.fixture(scope="module")
def furuta_fit(furuta, furuta_runs):
    return identify(furuta, furuta_runs[1], ["Dr", "Dp", "km", "Jr"])


def test_noise_free_runs_give_the_true_values(furuta, tmp_path):
    free = ("Dp", "Jr", "Rm")
    true = _true(furuta, free, 0.8)
    t, u, sig, _ = synthetic_run(furuta, true, HANGING, 3.0, 1000, 3.0, 3, {}, {}, f0=0.3, f1=4.0)
    path = write_log(tmp_path / "clean.csv", t, u, sig, "V")
    result = identify(furuta, [path], free, holdout=0.3)
    for p in result.parameters:
        assert p.identifiable
        assert p.value == pytest.approx(true[p.name], rel=1e-4)
        assert p.low <= true[p.name] <= p.high
    assert result.validation[0].worst > 99.9
    assert not result.statistics.undetermined


def test_noisy_runs_recover_the_identifiable_parameters_within_their_intervals(furuta_fit, furuta_runs):
    true, _ = furuta_runs
    fitted = {p.name: p for p in furuta_fit.parameters}
    for name in ("Dp", "Jr"):
        p = fitted[name]
        assert p.identifiable and p.low < true[name] < p.high, (name, p, true[name])
        assert p.datasheet == pytest.approx(true[name] / 1.15)
    # the noise under each encoder's quantizer (the likelihood of quantized readings: the sensors
    # section gives the step, and 5e-4 rad is a sixth of a count)
    assert furuta_fit.solver["quantized"] == {"theta": ENCODER, "alpha": ENCODER}
    for sigma in furuta_fit.sigma.values():
        assert sigma == pytest.approx(5e-4, rel=0.15)
    assert [f.held_out for f in furuta_fit.validation] == [True]
    assert furuta_fit.validation[0].worst > 95.0


def test_the_furuta_damping_and_back_emf_are_named_as_one_combination(furuta, furuta_fit, furuta_runs):
    true, _ = furuta_runs
    (direction,) = furuta_fit.statistics.undetermined
    assert set(direction.involved) == {"Dr", "km"}
    assert not furuta_fit.statistics.identifiable[list(furuta_fit.free).index("Dr")]
    (combo,) = furuta_fit.combinations
    Dr, km, kt, Rm = (furuta.symbol(n) for n in ("Dr", "km", "kt", "Rm"))
    assert sympy.simplify(combo.combination.expr - (Dr + kt * km / Rm)) == 0
    assert combo.combination.where == "the dtheta term of theta''"
    truth = true["Dr"] + true["kt"] * true["km"] / true["Rm"]
    assert combo.low < truth < combo.high
    # the fit moves the unidentifiable pair no further from the datasheet than it must
    z = np.log([furuta_fit.values[n] / furuta.parameters[n] for n in furuta_fit.free])
    assert abs(direction.vector @ z) < 1e-3 * np.linalg.norm(z)
    # the scenarios keep the file's uncertainty for them, and get the interval (or the floor) for the others
    assert furuta_fit.uncertainty["Dr"] == 0.5 and furuta_fit.uncertainty["km"] == 0.1
    assert furuta_fit.uncertainty["Dp"] == pytest.approx(max(furuta_fit.floor, 0.0), abs=0.02)


def test_the_ip02_cart_names_its_damping_and_back_emf(tmp_path):
    cart = load_model(IP02)
    free = ("Mc", "Beq", "km", "Bp")
    true = _true(cart, free)
    t, u, sig, states = synthetic_run(cart, true, HANGING, 4.0, 1000, 2.0, 5, {"x": 2e-5, "theta": 5e-4},
                                      {"x": 2.275e-5, "theta": 2 * math.pi / 4096}, f0=0.3, f1=5.0)
    assert np.abs(states[:, 0]).max() < 0.3  # on the track
    path = write_log(tmp_path / "cart.csv", t, u, {"x": sig["x"] * 1e3, "theta": sig["theta"]}, "V", units={"x": "mm"})
    result = identify(cart, [path], free)
    fitted = {p.name: p for p in result.parameters}
    for name in ("Mc", "Bp"):
        assert fitted[name].low < true[name] < fitted[name].high
    (combo,) = result.combinations
    assert set(combo.combination.parameters) == {"Beq", "km"}
    assert combo.combination.where == "the dx term of x''"
    value = float(combo.combination.expr.xreplace({cart.symbol(n): v for n, v in true.items()}))
    assert combo.low < value < combo.high
    assert result.validation[0].worst > 95.0


def test_fit_percent_is_the_compare_convention():
    y = np.array([[0.0, 1.0], [1.0, 3.0], [2.0, 5.0]])
    sim = y + np.array([[0.1, 0.0], [-0.1, 0.0], [0.0, 0.0]])
    fit = fit_percent(y, sim)
    assert fit[1] == 100.0
    assert fit[0] == pytest.approx(100 * (1 - math.sqrt(0.02) / math.sqrt(2.0)))
    assert fit_percent(y, np.full_like(y, np.nan))[0] == -np.inf


def test_the_new_model_file_keeps_everything_else(tmp_path):
    source = (ROOT / "examples" / "cart_pendulum_dc_motor.yaml").read_text()
    text = identified_text(source, "x.yaml", {"bc": 5.812345678, "Kt": 1e-5}, ["Identified: bc 5.81"],
                           {"bc": 0.0123, "Kt": 0.2})
    model = load_model_text(text, "x.yaml")
    assert model.parameters["bc"] == pytest.approx(5.81235) and model.parameters["Kt"] == 1e-5
    assert model.scenarios.uncertainty["bc"] == 0.013 and model.scenarios.uncertainty["Kt"] == 0.2
    old, new = source.splitlines(), text.splitlines()
    assert new[new.index("# Identified: bc 5.81") + 1].startswith("parameters: {Meq: 1.0731, m: 0.230")
    # every other line is as it was: the two lines of parameters and the first of uncertainty changed
    kept = [line for line in new if line != "# Identified: bc 5.81"]
    assert len(kept) == len(old)
    assert [i for i, (a, b) in enumerate(zip(kept, old)) if a != b] == [
        old.index(next(line for line in old if line.startswith("parameters:"))),
        old.index(next(line for line in old if line.lstrip().startswith("Kt: 7.68e-3"))),
        old.index(next(line for line in old if line.lstrip().startswith("uncertainty:")))]
    # a file without scenarios gets the section; a block mapping keeps its comments
    base = (ROOT / "tests" / "models" / "sim_cart_pendulum.yaml").read_text()
    text = identified_text(base, "y.yaml", {"m": 0.25}, [], {"m": 0.05, "M": 0.1})
    assert text.endswith("scenarios:\n  uncertainty: {m: 0.05, M: 0.1}   # set by ibismc-synth identify\n")
    assert load_model_text(text).parameters["m"] == 0.25
    pole = (ROOT / "examples" / "mujoco" / "cart_pole.yaml").read_text()
    text = identified_text(pole, "z.yaml", {"b_x": 0.125}, [], {"b_x": 0.05})
    assert "  b_x: 0.125   # joint damping\n" in text
    assert "uncertainty: {m_cart: 0.1, m_pole: 0.1, J_pole: 0.1, b_x: 0.05}   # relative" in text
    block = pole.replace("  uncertainty: {m_cart: 0.1, m_pole: 0.1, J_pole: 0.1}   # relative\n", "")
    text = identified_text(block, "z.yaml", {"b_x": 0.125}, [], {"b_x": 0.05})
    assert load_model_text(text).scenarios.uncertainty == {"b_x": 0.05}


def test_rounding_and_intervals_as_written():
    assert rounded_up(0.01234) == 0.013 and rounded_up(0.1) == 0.1 and rounded_up(0.099999) == 0.1
    assert interval_text(0.00026839, 0.00026842) == "[0.00026839, 0.00026842]"
    assert interval_text(1.0, 2.0) == "[1, 2]"


def test_excitation_signals():
    t, u = excitation("chirp", 10.0, 1000.0, 2.5, f0=0.2, f1=5.0)
    assert len(t) == 10001 and t[-1] == pytest.approx(10.0)
    assert abs(u[0]) < 1e-12 and abs(u[-1]) < 1e-12 and np.abs(u).max() == pytest.approx(2.5, rel=1e-3)
    # the sweep's instantaneous frequency: zero crossings are denser at the end
    crossings = np.nonzero(np.diff(np.sign(u)))[0]
    assert np.mean(np.diff(crossings[-10:])) < np.mean(np.diff(crossings[:5])) / 5
    # a free unit mass driven by it ends at rest where it started
    velocity = np.cumsum(u) * 1e-3
    assert abs(velocity[-1]) < 1e-9 and abs(np.sum(velocity) * 1e-3) < 1e-9
    t, u = excitation("prbs", 4.0, 1000.0, 1.0, f1=5.0, seed=3)
    assert set(np.round(u[1:-1], 12)) == {-1.0, 1.0}
    runs = np.diff(np.nonzero(np.diff(u[1:-1]))[0])
    assert runs.min() % 80 == 0  # each bit held 0.4 / f1 = 80 samples
    text = excitation_csv(t[:3], u[:3], "V", "a comment")
    assert text.splitlines()[:2] == ["# a comment", "t [s],V"]
    assert not np.array_equal(excitation("prbs", 4.0, 1000.0, 1.0, seed=4)[1], u)


@pytest.mark.slow
def test_the_command_line_end_to_end(furuta_runs, tmp_path, capsys):
    true, paths = furuta_runs
    out = tmp_path / "out"
    status = main(["identify", str(FURUTA), str(paths[0]), "--validate", str(paths[1]), "--free", "Dr,Dp,Jr",
                   "-o", str(out), "-q"])
    assert status == 0, capsys.readouterr().err
    folder = out / "qube_furuta"
    for name in ("identified.yaml", "identify.md", "identify.json"):
        assert (folder / name).is_file()
    assert len(list(folder.glob("identify_*.png"))) == 2
    model = load_model(folder / "identified.yaml")
    for name in ("Dp", "Jr"):  # Dr takes up the back-EMF's share too: km is off and not free
        assert model.parameters[name] == pytest.approx(true[name], rel=0.02)
        assert model.parameters[name] != load_model(FURUTA).parameters[name]
    report = (folder / "identify.md").read_text()
    assert "| Dp | 0.0005 |" in report and "held out" in report
    status = main(["identify", str(FURUTA), "--excite", "prbs", "--duration", "2", "--start", "alpha=3.14159",
                   "-o", str(out)])
    err = capsys.readouterr().err
    assert status == 0
    assert "predicted excursion" in err
    csv = (folder / "excitation_prbs.csv").read_text().splitlines()
    assert csv[3] == "t [s],V" and len(csv) == 4 + 2001


def test_correlated_residuals_widen_the_covariance():
    rng = np.random.default_rng(0)
    n = 20000
    J = np.column_stack([np.ones(n), np.sin(np.arange(n) / 500.0)])
    white = rng.normal(size=n)
    stats = analyse(J, ["a", "b"])
    same = with_correlated_residuals(stats, [(J, white)], lags=50)
    np.testing.assert_allclose(np.diag(same.covariance), np.diag(stats.covariance), rtol=0.1)
    # AR(1) with rho = 0.8: the variance of a mean grows by (1 + rho)/(1 - rho) = 9 (less Bartlett's taper)
    ar = np.empty(n)
    ar[0] = white[0]
    for t in range(1, n):
        ar[t] = 0.8 * ar[t - 1] + math.sqrt(1 - 0.64) * white[t]
    wide = with_correlated_residuals(stats, [(J, ar)], lags=50)
    ratio = wide.covariance[0, 0] / stats.covariance[0, 0]
    assert 7.0 < ratio < 10.0
    assert np.allclose(wide.std, np.sqrt(np.diag(wide.covariance)))
