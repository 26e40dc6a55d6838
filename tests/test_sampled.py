"""The sampled-data statement: the longest stable controller period at rest, checked against closed
forms, scipy's own discretization and the nonlinear sampled loop; the warning on a period too long."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import cont2discrete

from ibismc_sym.analysis.linearization import closed_loop_linearization, lqr_linearization
from ibismc_sym.analysis.linearization.sampled import (
    SampledLoop,
    ibismc_sampled_loop,
    largest_stable_period,
    lqr_sampled_loop,
    sampled_matrix,
    spectral_radius,
)
from ibismc_sym.analysis.linearization.sampled_decrease import sampled_decrease
from ibismc_sym.analysis.linearization.summary import sampled_dict, sampled_period_warning
from ibismc_sym.cli import main
from ibismc_sym.reports.synthesis_report import synthesis_dict
from ibismc_sym.simulation.batch import BatchEngine

ROOT = Path(__file__).resolve().parent.parent


def _pd(kp: float, kd: float) -> SampledLoop:
    """A double integrator x'' = u under u = -kp x - kd x' held over the period."""
    return SampledLoop(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([[-kp, -kd]]),
                       np.zeros((1, 0)), np.zeros((0, 2)), np.zeros((0, 0)))


@pytest.mark.parametrize("kp,kd", [(4.0, 1.0), (1.0, 4.0), (25.0, 3.0)])
def test_double_integrator_pd_has_its_closed_form_critical_period(kp, kd):
    # z^2 + (kp T^2/2 + kd T - 2) z + (1 - kd T + kp T^2/2): Jury's |a0| < 1 and P(-1) > 0 give
    # T < 2 kd / kp and T < 2 / kd
    want = min(2.0 * kd / kp, 2.0 / kd)
    got = largest_stable_period(lambda T: spectral_radius(_pd(kp, kd), T))
    assert got == pytest.approx(want, rel=2e-4)
    assert spectral_radius(_pd(kp, kd), 0.99 * want) < 1.0 < spectral_radius(_pd(kp, kd), 1.01 * want)


def test_the_sampled_matrix_is_scipys_zero_order_hold_and_forward_euler():
    rng = np.random.default_rng(3)
    loop = SampledLoop(rng.normal(size=(4, 4)), rng.normal(size=(4, 1)), rng.normal(size=(1, 4)),
                       rng.normal(size=(1, 2)), rng.normal(size=(2, 4)), rng.normal(size=(2, 2)))
    T = 0.013
    Ad, Bd, *_ = cont2discrete((loop.A, loop.B, np.eye(4), np.zeros((4, 1))), T, method="zoh")
    want = np.block([[Ad + Bd @ loop.Kq, Bd @ loop.Kc], [T * loop.Gq, np.eye(2) + T * loop.Gc]])
    assert np.allclose(sampled_matrix(loop, T), want, rtol=1e-12, atol=1e-13)
    assert np.allclose(sampled_matrix(loop, 1e-7, delta=True), loop.continuous(), rtol=1e-5, atol=1e-5)


def test_the_sampled_loops_tend_to_the_continuous_linearizations(cart_synthesis):
    ib, lq = ibismc_sampled_loop(cart_synthesis), lqr_sampled_loop(cart_synthesis)
    assert np.allclose(ib.continuous(), closed_loop_linearization(cart_synthesis).A, rtol=1e-12, atol=1e-10)
    assert np.allclose(lq.continuous(), lqr_linearization(cart_synthesis).A, rtol=1e-12, atol=1e-10)


@pytest.mark.parametrize("controller,make", [("ibismc", ibismc_sampled_loop), ("lqr", lqr_sampled_loop)])
def test_the_bisection_agrees_with_the_nonlinear_sampled_loop(cart_synthesis, controller, make):
    loop = make(cart_synthesis)
    T = largest_stable_period(lambda h: spectral_radius(loop, h))
    assert 1e-3 < T < 1.0
    engine = BatchEngine(cart_synthesis, "numpy", controller=controller,
                         with_disturbance=False)  # the nominal plant, as linearized
    start = 1e-3  # rad: small, the loop stays near its linearization
    q0 = np.array([[0.0, 0.0, start, 0.0]] * 2)
    got = engine.run(engine.runs(q0=q0, period=[0.9 * T, 1.1 * T], duration=10.0, sensed=False),
                     settle_band=np.ones(4), rms_after=5.0)
    assert np.max(np.abs(got.q_final[0])) < 0.05 * start  # 0.9 T*: decays
    assert got.outcome[1] != 0 or np.max(np.abs(got.q_final[1])) > 10.0 * start  # 1.1 T*: grows
    assert got.peak_error[1, 2] > 10.0 * start


def test_sampled_v_decreases_where_the_continuous_one_does_at_a_short_period(cart_synthesis):
    short = sampled_decrease(cart_synthesis, 1e-3)
    assert short["continuous_decrease"] > 0
    assert short["sampled_share"] == 1.0 and short["worst_ratio"] > 0.5
    long = sampled_decrease(cart_synthesis, 0.05)
    assert long["sampled_decrease"] < short["sampled_decrease"]  # the check can fail


def test_the_summary_states_the_rate_and_warns_only_when_the_period_is_too_long(cart_synthesis):
    d = sampled_dict(cart_synthesis)
    T = d["ibismc"]["largest_stable_period_s"]
    assert d["model_period_s"] == 1e-3 and d["warning"] == ""
    assert d["ibismc"]["rate_hz"] == pytest.approx(1.0 / T, rel=1e-3)
    assert d["ibismc"]["margin"]["1000 Hz"] > 0 and d["lqr"]["largest_stable_period_s"] > 0
    assert synthesis_dict(cart_synthesis)["sampled"] == d
    assert sampled_period_warning(0.5 * T, T) == ""
    assert str(round(1.2 * T, 4)) in sampled_period_warning(round(1.2 * T, 4), T)
    assert "not stable at any period" in sampled_period_warning(1e-3, 0.0)


def test_a_model_whose_period_is_too_long_is_warned(tmp_path, cart_synthesis, capsys):
    T = sampled_dict(cart_synthesis)["ibismc"]["largest_stable_period_s"]
    text = (ROOT / "examples" / "cart_pendulum.yaml").read_text()
    period = math.ceil(1.2 * T * 1000) / 1000
    assert "controller_period: 0.001" in text
    path = tmp_path / "slow_cart.yaml"
    path.write_text(text.replace("controller_period: 0.001", f"controller_period: {period}"))
    assert main([str(path), "-o", str(tmp_path / "out"), "--no-simulate"]) == 0
    said = capsys.readouterr()
    d = json.loads((tmp_path / "out" / "cart_pendulum" / "synthesis.json").read_text())["sampled"]
    assert d["model_period_s"] == period
    assert "not shorter than" in d["warning"] and f"{period:g} s" in d["warning"]
    assert d["ibismc"]["margin"][f"{1.0 / period:g} Hz"] < 0
    assert f"warning: {d['warning']}" in said.out + said.err
    derivation = (tmp_path / "out" / "cart_pendulum" / "derivation.md").read_text()
    assert f"> warning: {d['warning']}" in derivation and "the certificate claims nothing" in derivation
