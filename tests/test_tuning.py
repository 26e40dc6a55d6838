"""The batched closed loop agrees with the scalar one; the search is reproducible."""

from pathlib import Path

import numpy as np
import pytest

from ibismc_sym import simulate as S
from ibismc_sym import tuning as TU
from ibismc_sym.metrics import input_metrics, settling_time
from ibismc_sym.model import GAIN_NAMES, load_model
from ibismc_sym.simreport import PUBLISHED_GAINS
from ibismc_sym.synthesis import synthesize

MODELS = Path(__file__).resolve().parent / "models"


@pytest.fixture(scope="module")
def cart():
    return synthesize(load_model(str(MODELS / "sim_cart_pendulum.yaml")))


def test_batch_agrees_with_the_scalar_simulation(cart):
    shipped = dict(cart.model.gains)
    other = {**shipped, "kappa3": shipped["kappa3"] * 0.8, "eta4": 2.0}
    sets = [shipped, other, PUBLISHED_GAINS]
    G = np.array([[g[n] for n in GAIN_NAMES] for g in sets])
    duration = 4.0
    batch = TU.BatchSimulator(cart, duration=duration, substeps=4).run(G)
    assert list(batch.alive) == [True, True, False]
    for i, g in enumerate(sets[:2]):
        res = S.simulate(cart, S.SympyController(cart, g), duration=duration)
        assert res.status == "ok"
        assert batch.tv[i] == pytest.approx(input_metrics(res.u)["total_variation"], rel=1e-9)
        assert batch.peak[i] == pytest.approx(np.max(np.abs(res.u)), rel=1e-12)
        assert batch.final_err[i, 0] == pytest.approx(abs(res.q[-1, 0]), rel=1e-6, abs=1e-12)
        ts = settling_time(res.t, res.q[:, 2])
        # the batch records the last sample outside the band (no interpolation)
        assert batch.settle[i, 1] == pytest.approx(ts, abs=1.5e-3)
    pub = S.simulate(cart, S.SympyController(cart, PUBLISHED_GAINS), duration=duration)
    assert pub.status != "ok" and batch.t_end[2] < 1.0


def test_objective_ranks_dead_candidates_last():
    r = TU.BatchResult(gains=np.zeros((3, 9)), alive=np.array([True, False, False]),
                       t_end=np.array([10.0, 5.0, 1.0]), settle=np.array([[9.0, 9.0], [np.nan] * 2, [np.nan] * 2]),
                       tv=np.array([1e5, 0, 0]), peak=np.array([100.0, 0, 0]), final_err=np.zeros((3, 2)))
    J = TU.Objective()(r, 10.0)
    assert J[0] < J[1] < J[2]


def test_search_is_reproducible_with_a_seed(cart):
    kw = dict(seed=3, n_random=40, de_popsize=2, de_maxiter=1, duration=1.0, log=lambda m: None)
    a = TU.tune(cart, **kw)
    b = TU.tune(cart, **kw)
    assert a.gains == b.gains and a.objective == b.objective
    assert a.evaluations > 40
    assert all(TU.DEFAULT_BOUNDS[n][0] <= v <= TU.DEFAULT_BOUNDS[n][1] * (1 + 1e-12) for n, v in a.gains.items())
