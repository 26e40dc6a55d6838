"""Each metric on signals with known answers."""

import math

import numpy as np
import pytest

from ibismc_sym.simulation import metrics as M

T = np.linspace(0.0, 10.0, 100001)  # 1e-4 s samples


def test_settling_time_of_an_exponential():
    # |e^-t| <= 0.02 from t = ln 50 on
    assert M.settling_time(T, np.exp(-T)) == pytest.approx(math.log(50.0), abs=1e-6)


def test_settling_time_relative_to_the_reference_and_band():
    y = 3.0 + 2.0 * np.exp(-2.0 * T)  # from 5 to r = 3, error 2 e^-2t
    assert M.settling_time(T, y, r=3.0) == pytest.approx(math.log(50.0) / 2.0, abs=1e-6)
    assert M.settling_time(T, y, r=3.0, band=0.05) == pytest.approx(math.log(20.0) / 2.0, abs=1e-6)


def test_settling_time_counts_the_last_exit_from_the_band():
    # a damped oscillation: the envelope e^-t/2 crosses 2% at 2 ln 50 but |cos| is below 1
    y = np.exp(-T / 2.0) * np.cos(2 * np.pi * T)
    ts = M.settling_time(T, y)
    assert ts < 2 * math.log(50.0)
    later = T >= ts + 1e-3
    assert np.all(np.abs(y[later]) <= 0.02 + 1e-12)
    before = (T < ts) & (T > ts - 0.3)
    assert np.any(np.abs(y[before]) > 0.02)


def test_settling_of_a_signal_that_starts_on_its_reference():
    """e0 = 0: the band is 2% of the largest error; y = t e^-t peaks at 1/e (t = 1)."""
    y = T * np.exp(-T)
    ts = M.settling_time(T, y)
    peak = 1.0 / math.e
    assert abs(ts * math.exp(-ts) - 0.02 * peak) < 1e-4 and ts > 1.0
    assert M.settling_time(T, np.zeros_like(T)) == 0.0


def test_not_settled_is_none():
    assert M.settling_time(T, np.exp(-T / 10.0)) is None  # 2% only at 39 s


def test_rise_time_from_90_to_10_percent_of_the_initial_error():
    # e/e0 = e^-t: 0.9 at ln(1/0.9), 0.1 at ln 10; rise = ln 9
    assert M.rise_time(T, np.exp(-T)) == pytest.approx(math.log(9.0), abs=1e-6)
    assert M.rise_time(T, -0.5 * np.exp(-T)) == pytest.approx(math.log(9.0), abs=1e-6)
    assert M.rise_time(T, np.ones_like(T)) is None


def test_peak_time_overshoot_and_undershoot():
    y = (1.0 - 4.0 * T) * np.exp(-T)  # minimum -4 e^-1.25 at t = 1.25, the largest |y|
    out = M.signal_metrics(T, y)
    assert out["peak_time"] == pytest.approx(1.25, abs=2e-4)
    assert out["undershoot"] == pytest.approx(-4.0 * math.exp(-1.25), rel=1e-7)
    assert out["overshoot"] == pytest.approx(1.0)
    # the start is the peak when the error only decays (the paper's pendulum peak time 0)
    assert M.peak_time(T, np.exp(-T)) == 0.0


def test_angles_in_degrees():
    y = math.pi / 4 * np.exp(-T)
    out = M.signal_metrics(T, y, scale=180.0 / math.pi)
    assert out["overshoot"] == pytest.approx(45.0)
    assert out["undershoot"] == pytest.approx(45.0 * math.exp(-10.0), rel=1e-6)
    assert out["iae"] == pytest.approx(45.0 * (1 - math.exp(-10.0)), rel=1e-6)


def test_iae_itae_and_final_error():
    out = M.signal_metrics(T, np.exp(-T))
    assert out["iae"] == pytest.approx(1.0 - math.exp(-10.0), rel=1e-7)
    assert out["itae"] == pytest.approx(1.0 - 11.0 * math.exp(-10.0), rel=1e-7)
    assert out["final_abs_error"] == pytest.approx(math.exp(-10.0))


def test_input_metrics():
    t = np.linspace(0.0, 1.0, 10001)
    out = M.input_metrics(np.sin(2 * np.pi * t))
    assert out["max_abs"] == pytest.approx(1.0, abs=1e-7)
    assert out["total_variation"] == pytest.approx(4.0, abs=1e-6)
    assert out["rms"] == pytest.approx(1 / math.sqrt(2), abs=1e-4)
    # chattering: +-a alternating has total variation 2 a per sample
    assert M.input_metrics([0.1, -0.1] * 50)["total_variation"] == pytest.approx(0.2 * 99)
