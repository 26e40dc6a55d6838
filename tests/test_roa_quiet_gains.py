"""examples/cart_pendulum_roa_quiet.yaml (`tune --objective roa --low-noise 0.95`): the law's noise
gain at rest within the allowance, and, independently, the simulated RMS u through the
comparison's noisy sensor no higher than LQR's on the same run (docs/comparisons.md)."""

from __future__ import annotations

import numpy as np
import pytest

from ibismc_sym.analysis.robustness import noise_sensor, position_noise
from ibismc_sym.analysis.tuning import lqr_noise_gain, noise_gains
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.scenario_runs import settle_bands
from ibismc_sym.synthesis import conditions


@pytest.fixture(scope="module")
def roa_quiet(examples):
    return examples("cart_pendulum_roa_quiet")


def test_the_noise_gain_is_within_the_allowance(roa_quiet, examples):
    std = position_noise(roa_quiet)
    g = np.array([[roa_quiet.model.gains[n] for n in GAIN_NAMES]])
    assert noise_gains(roa_quiet, g, std)[0] <= 0.95 * lqr_noise_gain(roa_quiet, std)
    # the roa-tuned gains without the constraint are over three times LQR's
    loud = examples("cart_pendulum_roa")
    gl = np.array([[loud.model.gains[n] for n in GAIN_NAMES]])
    assert noise_gains(loud, gl, std)[0] > 3 * lqr_noise_gain(loud, std)


def test_no_louder_than_lqr_through_the_comparisons_sensor(roa_quiet, cart_synthesis):
    s = cart_synthesis  # the comparison's plant, sensor and start; the tuned file's gains
    engine, lqr = BatchEngine(roa_quiet), BatchEngine(s, controller="lqr")
    bands = settle_bands(s, s.model.scenarios)
    q0 = np.array(conditions.initial_state(s), dtype=float)
    runs = engine.runs(q0=q0, noise_std=engine.sensing.noise_for(noise_sensor(s)), seed=1, sensed=True)
    ib, base = engine.run(runs, settle_band=bands), lqr.run(lqr.own(runs), settle_band=bands)
    assert ib.settled[0] and base.settled[0]
    assert ib.u_rms[0] <= base.u_rms[0]
