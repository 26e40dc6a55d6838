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


def test_overshoot_and_undershoot_in_percent_of_the_step():
    """y from 1 to r = 0: (1 - 4 t) e^-t goes past 0 to -4 e^-1.25 at t = 1.25 (an overshoot of
    4 e^-1.25 = 114.6 % of the step of 1) and never above its start (no undershoot)."""
    y = (1.0 - 4.0 * T) * np.exp(-T)
    out = M.signal_metrics(T, y)
    assert out["overshoot_percent"] == pytest.approx(100 * 4.0 * math.exp(-1.25), rel=1e-7)
    assert out["undershoot_percent"] == 0.0
    assert out["min_value"] == pytest.approx(-4.0 * math.exp(-1.25), rel=1e-7)
    assert out["max_value"] == pytest.approx(1.0) and out["max_value_time"] == 0.0
    # Peak: the largest |y - y(0)|, 1 + 4 e^-1.25, at 1.25 s (step_info's Peak of y - y(0))
    assert out["peak"] == pytest.approx(1.0 + 4.0 * math.exp(-1.25), rel=1e-7)
    assert out["peak_time"] == pytest.approx(1.25, abs=2e-4)
    # a response that first moves away from the reference: 3 e^-t - 2 e^-2t from 1 rises to 9/8
    y = 3.0 * np.exp(-T) - 2.0 * np.exp(-2.0 * T)
    out = M.signal_metrics(T, y)
    assert out["undershoot_percent"] == pytest.approx(12.5, rel=1e-6) and out["overshoot_percent"] == 0.0
    # a signal that starts on its reference has no step: no percentages
    assert M.step_percentages(T * np.exp(-T), 0.0, 0.0) == (None, None)
    assert M.peak_time(T, np.exp(-T)) == 0.0


def test_step_metrics_agree_with_python_control_step_info():
    """The regulation run as python-control's step response: w = y - y(0) goes from 0 to r - y(0).
    Its step_info (no interpolation: within a sample of ours) must agree with our metrics."""
    control = pytest.importorskip("control")
    t = np.linspace(0.0, 10.0, 20001)
    for y0, r, y in ((0.2, 0.0, 0.2 * np.exp(-0.8 * t) * (np.cos(2.0 * t) + 0.1 * np.sin(2.0 * t))),
                     (-1.0, 2.0, 2.0 - 3.0 * np.exp(-t) * (1.0 - 1.5 * t)),
                     (45.0, 0.0, 45.0 * (1.0 + 0.6 * t) * np.exp(-1.5 * t) * np.cos(1.1 * t))):
        ours = M.signal_metrics(t, y, r)
        ref = control.step_info(y - y0, t, final_output=r - y0)
        h = t[1] - t[0]
        assert ours["overshoot_percent"] == pytest.approx(ref["Overshoot"], rel=1e-9, abs=1e-9)
        assert ours["undershoot_percent"] == pytest.approx(ref["Undershoot"], rel=1e-9, abs=1e-9)
        assert ours["peak"] == pytest.approx(ref["Peak"], rel=1e-12) and ours["peak_time"] == ref["PeakTime"]
        assert abs(ours["rise_time"] - ref["RiseTime"]) <= 2 * h
        assert abs(ours["settling_time"] - ref["SettlingTime"]) <= h


def test_angles_in_degrees():
    y = math.pi / 4 * np.exp(-T)
    out = M.signal_metrics(T, y, scale=180.0 / math.pi)
    assert out["max_value"] == pytest.approx(45.0) and out["peak"] == pytest.approx(45.0 * (1 - math.exp(-10.0)))
    assert out["min_value"] == pytest.approx(45.0 * math.exp(-10.0), rel=1e-6)
    assert out["overshoot_percent"] == 0.0 and out["undershoot_percent"] == 0.0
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
