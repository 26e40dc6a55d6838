"""The likelihood of a quantized reading (analysis.identification.quantized): its value against a
direct computation with scipy's normal distribution, its derivatives, the noise level it estimates,
and a fit of a coarse, barely dithered encoder's log, less biased by it than least squares."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import log_ndtr, ndtr

from ibismc_sym.analysis.identification.quantized import loss_terms, noise_level, on_grid


def test_the_loss_is_minus_the_log_of_the_cells_probability():
    e = np.array([-60.0, -9.0, -5.2, -4.8, -2.0, -0.4, 0.0, 1e-9, 0.7, 3.0, 4.9, 5.1, 7.5, 25.0])
    for w in (0.1, 0.6, 1.5, 3.1, 12.0):
        value, slope, curvature = loss_terms(e, w)
        # P(y | h) = Phi(e + w) - Phi(e - w), by the tails where they are small (symmetric in e)
        v = np.abs(e)
        direct = -(log_ndtr(w - v) + np.log1p(-np.exp(log_ndtr(-w - v) - log_ndtr(w - v))))
        np.testing.assert_allclose(value, direct, rtol=1e-10, atol=1e-12)
        near = np.abs(e) < 6
        np.testing.assert_allclose(value[near], -np.log(ndtr(e[near] + w) - ndtr(e[near] - w)), rtol=1e-9, atol=1e-15)
        h = 1e-5
        numeric = (loss_terms(e + h, w)[0] - loss_terms(e - h, w)[0]) / (2 * h)
        np.testing.assert_allclose(slope, numeric, rtol=1e-5, atol=1e-6)
        assert np.all(curvature >= 0)  # -log P is convex in h
    # w = 0 is least squares
    value, slope, curvature = loss_terms(np.array([-2.0, 0.5]), 0.0)
    np.testing.assert_allclose(value, [2.0, 0.125])
    np.testing.assert_allclose(slope, [-2.0, 0.5])
    np.testing.assert_allclose(curvature, [1.0, 1.0])


def test_the_noise_under_the_quantizer_is_estimated():
    rng = np.random.default_rng(4)
    q, s = 0.01, 0.0017
    h = np.cumsum(rng.normal(0.0, 0.003, 40000))  # a position that crosses many counts
    y = q * np.round((h + rng.normal(0.0, s, h.size)) / q)
    assert on_grid([y, y + 3 * q], q) and not on_grid([y + 0.3 * q * rng.random(y.size)], q)
    found = noise_level([y - h], q, start=q)
    assert found == pytest.approx(s, rel=0.05)
    # least squares would see the quantization's q/sqrt(12) as well
    assert math.hypot(s, q / math.sqrt(12)) > 1.8 * s


@pytest.mark.slow
def test_a_coarse_encoders_log_is_fitted_closer_by_its_likelihood(tmp_path):
    """256 counts a turn dithered by a tenth of a count: the quantization error follows the swing,
    and least squares, which takes it for white noise, is further off than the exact likelihood."""
    from pathlib import Path

    from identify_data import synthetic_run, write_log

    from ibismc_sym.analysis.identification import identify
    from ibismc_sym.model.loading import load_model

    source = Path(__file__).resolve().parent.parent / "examples" / "identify" / "qube_furuta.yaml"
    coarse = tmp_path / "qube_furuta.yaml"
    coarse.write_text(source.read_text().replace("counts_per_rev: 2048", "counts_per_rev: 256"))
    model = load_model(coarse)
    true = {**model.parameters, "Dp": 1.15 * model.parameters["Dp"], "Jr": 1.15 * model.parameters["Jr"]}
    q = 2 * math.pi / 256
    t, u, sig, _ = synthetic_run(model, true, (0.0, 0.0, math.pi, 0.0), 3.0, 1000, 3.0, 1,
                                 {"theta": 0.1 * q, "alpha": 0.1 * q}, {"theta": q, "alpha": q}, f0=0.3, f1=4.0)
    log = write_log(tmp_path / "run.csv", t, u, sig, "V")
    exact = identify(model, [log], ["Dp", "Jr"], holdout=0.0)
    squares = identify(model, [log], ["Dp", "Jr"], holdout=0.0, quantized=False)
    assert exact.solver["quantized"] == {"alpha": q, "theta": q} and squares.solver["quantized"] == {}
    for name, sigma in exact.sigma.items():
        assert sigma == pytest.approx(0.1 * q, rel=0.15), name  # the noise under the quantizer
    dp = {r.solver["quantized"] != {}: {p.name: p for p in r.parameters}["Dp"] for r in (exact, squares)}
    assert abs(dp[True].value / true["Dp"] - 1) < 0.6 * abs(dp[False].value / true["Dp"] - 1)
    assert dp[True].low < true["Dp"] < dp[True].high
    assert dp[True].relative_sd < 0.7 * dp[False].relative_sd  # the likelihood uses what the counts say
