"""examples/cart_pendulum_quiet.yaml (from `ibismc-synth tune --low-noise`): gains as quiet as LQR
under the noisy sensor (issue 9's noise aim) that still settle at 100 Hz and 50 Hz; their region
of attraction and parameter error are measured by `ibismc-synth robustness` (docs/results.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def quiet(examples):
    return examples("cart_pendulum_quiet")


@pytest.mark.slow
def test_no_louder_than_lqr_on_the_same_noisy_run(quiet):
    from ibismc_sym.simulation.batch import BatchEngine
    from ibismc_sym.simulation.distributed import run_batch
    from ibismc_sym.simulation.scenario_runs import settle_bands
    m = quiet.model
    engine = BatchEngine(quiet)
    bands = settle_bands(quiet, m.scenarios)
    runs = engine.runs(noise_std=engine.sensing.noise_for(m.scenarios.noise), seed=1, sensed=True)
    ib = run_batch(engine, runs, bands, None)
    lqr_engine = BatchEngine(quiet, controller="lqr")
    lqr = run_batch(lqr_engine, lqr_engine.own(runs), bands, None)
    assert ib.settled[0] and lqr.settled[0]
    assert ib.u_rms[0] <= lqr.u_rms[0]
    # and it settles at the 100 Hz the robustness report holds it to
    slow = run_batch(engine, engine.runs(period=np.array([1e-2, 2e-2])), bands, None)
    assert slow.settled.all()


def test_velocity_gains_at_rest_are_lqrs(quiet):
    """Noise reaches u through du/dp1' and du/dp2' at rest: here no larger than LQR's |K|."""
    from ibismc_sym.codegen.casadi_export import functions
    from ibismc_sym.codegen.law import law_expressions
    from ibismc_sym.simulation.batch import BatchEngine
    from ibismc_sym.synthesis.lqr import lqr_design
    P = np.array(BatchEngine(quiet).runs().ctrl_params[0])
    J = np.array(functions(law_expressions(quiet))["du_dq"]([0.0] * 4, [0.0] * 3, 0.0, [0.0] * 5, P)).ravel()
    K = np.abs(lqr_design(quiet).K)
    assert abs(J[1]) <= K[1] and abs(J[3]) <= K[3]
    # the measure `tune --low-noise` ranks first says the same
    from ibismc_sym.analysis.robustness import position_noise
    from ibismc_sym.analysis.tuning import lqr_noise_gain, noise_gains
    from ibismc_sym.core.symbols import GAIN_NAMES
    std = position_noise(quiet)
    g = np.array([[quiet.model.gains[n] for n in GAIN_NAMES]])
    assert noise_gains(quiet, g, std)[0] <= lqr_noise_gain(quiet, std)
