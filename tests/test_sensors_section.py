"""The model file's `sensors` section: what it reads into a Sensors, and each problem at its line and column."""

from __future__ import annotations

import math
import pathlib

import pytest

from ibismc_sym.core.errors import ModelError
from ibismc_sym.model.loading import load_model_text
from ibismc_sym.model.sensors import EstimatorSpec, Sensors, SignalSensor

BASE = (pathlib.Path(__file__).resolve().parent / "models" / "paper_cart_pendulum.yaml").read_text(encoding="utf-8")


def with_sensors(section: str, text: str = BASE) -> str:
    return text.rstrip("\n") + "\n" + section.strip("\n") + "\n"


def problems(section: str, text: str = BASE) -> list:
    with pytest.raises(ModelError) as info:
        load_model_text(with_sensors(section, text), "m.yaml")
    return info.value.problems


def located(section: str, fragment: str, text: str = BASE) -> tuple[int, int, str]:
    """The (line, column) of the one problem whose message has `fragment`, as a line of the section."""
    found = [p for p in problems(section, text) if fragment in p.message]
    assert len(found) == 1, [str(p) for p in problems(section, text)]
    first = len(text.rstrip("\n").splitlines()) + 1
    return found[0].line - first, found[0].column, found[0].where


def test_without_the_section_the_law_reads_the_exact_state():
    assert load_model_text(BASE).sensors is None


def test_an_empty_section_measures_both_positions_exactly_with_a_filtered_difference():
    sensors = load_model_text(with_sensors("sensors: {}")).sensors
    assert sensors == Sensors((SignalSensor("x"), SignalSensor("theta")), 0, EstimatorSpec("filtered_difference"))


def test_encoders_a_tachometer_a_delay_and_each_estimator_are_read():
    sensors = load_model_text(with_sensors("""
sensors:
  measured:
    theta: {counts_per_rev: 4096}
    x: {per_count: 2.275e-5, noise: 1e-4}
    dx: {noise: 0.01}
  delay: 1
  estimator: {kind: kalman, process_noise: {x: 0.5, theta: 2}, measurement_noise: {theta: 0.002}}
""")).sensors
    # q order (x, dx, theta), whatever the file's order
    assert sensors.names == ("x", "dx", "theta")
    x, dx, theta = sensors.signals
    assert (x.resolution, x.noise) == (2.275e-5, 1e-4)
    assert (dx.resolution, dx.noise) == (0.0, 0.01)
    assert theta.resolution == 2 * math.pi / 4096 and theta.noise == 0.0
    assert sensors.delay == 1
    assert sensors.estimator == EstimatorSpec("kalman", process_noise={"x": 0.5, "theta": 2.0},
                                              measurement_noise={"theta": 0.002})
    levant = load_model_text(with_sensors("sensors: {estimator: {kind: levant, lipschitz: {x: 40, theta: 300}}}"))
    assert levant.sensors.estimator == EstimatorSpec("levant", lipschitz={"x": 40.0, "theta": 300.0})
    poles = load_model_text(with_sensors("sensors: {estimator: {kind: luenberger, poles: [-20, -25, -30+5j, -30-5j]}}"))
    assert poles.sensors.estimator.poles == (-20, -25, complex(-30, 5), complex(-30, -5))
    tau = load_model_text(with_sensors("sensors: {estimator: {kind: filtered_difference, tau: 0.004}}"))
    assert tau.sensors.estimator.tau == 0.004


@pytest.mark.parametrize("section, fragment, at, where", [
    ("sensors:\n  measured: {thta: {}}", "'thta' is not a coordinate or velocity (did you mean 'theta'?)",
     (1, 14), "sensors.measured.thta"),
    ("sensors:\n  measured: {x: {per_count: 1e-4, counts_per_rev: 4096}}", "either counts_per_rev or per_count",
     (1, 18), "sensors.measured.x.per_count"),
    ("sensors:\n  measured: {x: {counts_per_rev: 40.5}}", "whole number of counts", (1, 34),
     "sensors.measured.x.counts_per_rev"),
    ("sensors:\n  measured: {x: {per_count: -1}}", "must be positive", (1, 29), "sensors.measured.x.per_count"),
    ("sensors:\n  measured: {x: {nois: 1}}", "unknown key 'nois'", (1, 18), "sensors.measured.x.nois"),
    ("sensors:\n  measured: {}", "measure at least one signal", (1, 13), "sensors.measured"),
    ("sensors:\n  delay: 9", "from 0 to 8", (1, 10), "sensors.delay"),
    ("sensors:\n  estimator: {kind: kalmann}", "got 'kalmann' (did you mean 'kalman'?)", (1, 21),
     "sensors.estimator.kind"),
    ("sensors:\n  estimator: {kind: levant, tau: 0.1}", "tau is not a setting of levant", (1, 29),
     "sensors.estimator.tau"),
    ("sensors:\n  estimator: {kind: kalman, process_noise: {x: 1}}", "unknown acceleration on theta", (1, 44),
     "sensors.estimator.process_noise"),
    ("sensors:\n  estimator: {kind: kalman}", "unknown acceleration on x and theta", (1, 14),
     "sensors.estimator.process_noise"),
    ("sensors:\n  estimator: {kind: kalman, process_noise: {x: 1, theta: 1, y: 1}}", "'y' is not a coordinate",
     (1, 61), "sensors.estimator.process_noise.y"),
    ("sensors:\n  estimator: {kind: luenberger, poles: [-1, -2, -3]}", "expected four poles", (1, 40),
     "sensors.estimator.poles"),
    ("sensors:\n  estimator: {kind: luenberger, poles: [-1, -2, -3+1j, -3+2j]}", "conjugate pairs", (1, 40),
     "sensors.estimator.poles"),
    ("sensors:\n  estimator: {kind: luenberger, poles: [-1, -2, 3, -4]}", "negative real part", (1, 49),
     "sensors.estimator.poles[2]"),
    ("sensors:\n  estimator: {kind: luenberger, poles: [-1, -2, __import__, -4]}", "dunder names are refused", (1, 49),
     "sensors.estimator.poles[2]"),
    ("sensors:\n  measured: {theta: {}}", "differentiates the measured positions: measure x (or dx)", (1, 13),
     "sensors.measured"),
    ("sensors:\n  estimator: {kind: levant, lipschitz: {theta: 10, x: 1, dx: 3}}", "'dx' is not a measured coord",
     (1, 58), "sensors.estimator.lipschitz.dx"),
])
def test_each_problem_is_located(section, fragment, at, where):
    line, column, found_where = located(section, fragment)
    assert (line, column) == at and found_where == where


def test_a_noise_is_stated_in_one_place():
    text = BASE.replace("simulation:", "scenarios:\n  noise: {x: 0.001}\nsimulation:", 1)
    assert "scenarios:\n  noise" in text
    line, column, where = located("sensors: {}", "give each signal's noise there", text)
    assert where == "scenarios.noise"


def test_every_problem_of_the_section_is_reported_at_once():
    found = problems("""
sensors:
  measured:
    x: {per_count: 2.275e-5, counts_per_rev: 3}
    thta: {counts_per_rev: 4096.5}
  delay: 9
  estimator: {kind: kalmann}
""")
    assert len(found) == 5, [str(p) for p in found]
