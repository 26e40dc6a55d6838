"""The robust gain search: its objective's order, reproducibility, improvement from bad gains,
and the files `tune` writes (tuned.yaml keeps the model file's comments)."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ibismc_sym.analysis.tuning import Evaluation, Objective, tune
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.model.loading import load_model
from ibismc_sym.model.scenarios import Scenarios

ROOT = Path(__file__).resolve().parents[1]
SMALL = Scenarios(count=1, draws=0, duration=4.0)  # model start + 4 corners + 1 random: 6 runs


@pytest.fixture(scope="module")
def cart(cart_synthesis):
    return cart_synthesis


def _ev(**kw):
    base = dict(settled=np.array([0.5]), worst_settle=np.array([3.0]), median_settle=np.array([2.0]),
                itae=np.array([1.0]), margin=np.array([100.0]), tv=np.array([100.0]), peak=np.array([50.0]),
                J=np.zeros(1))
    base.update({k: np.array([v]) for k, v in kw.items()})
    return Evaluation(**base)


def test_objective_ranks_settled_share_before_everything_else():
    obj = Objective()
    more_settled = _ev(settled=0.6, worst_settle=20.0, median_settle=20.0, itae=1e3, margin=0.01, tv=1e5,
                       peak=1e3)
    faster = _ev(settled=0.5, worst_settle=0.1, median_settle=0.1, itae=0.0, margin=1e3, tv=0.0, peak=0.0)
    assert obj(more_settled, 10.0, 100.0)[0] < obj(faster, 10.0, 100.0)[0]


def test_objective_prefers_shorter_worst_settling_then_margin_then_effort():
    obj = Objective()
    J = lambda e: obj(e, 10.0, 100.0)[0]  # noqa: E731
    assert J(_ev(worst_settle=2.0)) < J(_ev(worst_settle=3.0, tv=0.0, peak=0.0, margin=1e3))
    assert J(_ev(margin=100.0)) < J(_ev(margin=1.0, tv=0.0, peak=0.0))
    assert J(_ev(tv=10.0)) < J(_ev(tv=1000.0))


@pytest.mark.slow
def test_search_is_reproducible_and_turns_bad_gains_into_settling_ones(cart):
    bad = {**cart.model.gains, "kappa1": 0.01, "kappa2": 0.01, "kappa3": 0.3, "kappa4": 0.2}
    runs = [tune(cart, SMALL, budget_s=600.0, seed=3, population=12, max_evaluations=72, init=[bad])
            for _ in range(2)]
    assert runs[0].gains == runs[1].gains
    r = runs[0]
    assert r.after["J"] <= r.before["J"]
    assert r.after["settled"] >= r.before["settled"]
    assert r.evaluations <= 72 + 3  # and the written gains judged again
    # `after` is what the written (rounded) gains do, not what the search's unrounded ones did
    assert all(v == float(f"{v:.5g}") for v in r.gains.values())
    # the bad set itself does not settle: the search found better
    from ibismc_sym.analysis.tuning import Evaluator
    ev = Evaluator(cart, SMALL)
    e = ev(np.array([[bad[n] for n in GAIN_NAMES], [r.gains[n] for n in GAIN_NAMES]]))
    assert e.settled[0] < e.settled[1] or e.J[1] < e.J[0]


class _CountingEvaluator:
    """Stands in for Evaluator in `tune`: J is a smooth function of the gains, nothing is simulated."""

    def __init__(self, synthesis, scenarios, backend="auto", scheduler=None, low_noise=False):
        self.evaluations = 0
        self.calls: list[int] = []
        self.set = SimpleNamespace(runs=[None])

    def __call__(self, gains):
        gains = np.atleast_2d(np.asarray(gains, dtype=float))
        self.evaluations += len(gains)
        self.calls.append(len(gains))
        zeros = np.zeros(len(gains))
        return Evaluation(settled=zeros, worst_settle=zeros, median_settle=zeros, itae=zeros, margin=zeros,
                          tv=zeros, peak=zeros, J=np.sum(np.log10(gains) ** 2, axis=1))


@pytest.mark.parametrize("max_evaluations", [30, 40, 49, 72, 100])
def test_search_does_every_step_that_fits_max_evaluations_and_none_that_does_not(monkeypatch, max_evaluations):
    """The differential evolution stops (through scipy's callback) before the first generation that
    would pass max_evaluations, the one right after its initial population too."""
    from ibismc_sym.analysis.tuning import search
    made: list[_CountingEvaluator] = []

    def evaluator(*args, **kwargs) -> _CountingEvaluator:
        made.append(_CountingEvaluator(*args, **kwargs))
        return made[-1]
    monkeypatch.setattr(search, "Evaluator", evaluator)  # where tune looks it up
    synthesis = SimpleNamespace(model=SimpleNamespace(gains={n: 1.0 for n in GAIN_NAMES}))
    population = 12
    r = tune(synthesis, Scenarios(), budget_s=600.0, seed=0, population=population, max_evaluations=max_evaluations)
    # the model file's gains, then every step of `population` that fits: two random steps, then the
    # evolution's initial population (12 of the 25 evaluated so far) and its generations
    want = [1]
    while sum(want) + population <= max_evaluations:
        want.append(population)
    want.append(1)  # the best, judged again as tuned.yaml writes it (rounded)
    assert made[0].calls == want and r.evaluations == sum(want)


def test_tune_outputs_keep_the_model_file_and_its_comments(cart, tmp_path):
    from ibismc_sym.analysis.tuning import TuneResult
    from ibismc_sym.reports.tune_report import write_tune_outputs
    gains = {n: float(cart.model.gains[n]) * 1.5 for n in GAIN_NAMES}
    row = {"settled": 1.0, "worst_settle": 3.0, "median_settle": 2.0, "itae": 1.0, "margin": 50.0, "tv": 300.0,
           "peak": 100.0, "J": 1.0}
    result = TuneResult(gains, row, row, [{"elapsed_s": 1.0, "evaluations": 1, **row}], 1, 1.0, 6)
    files = write_tune_outputs(cart, result, tmp_path, argparse.Namespace(budget=10.0, seed=0))
    assert all(f.exists() for f in files)
    original = (ROOT / "examples" / "cart_pendulum.yaml").read_text()
    tuned = (tmp_path / "tuned.yaml").read_text()
    comments = [line.strip() for line in original.splitlines() if line.strip().startswith("#")]
    assert comments and all(c in tuned for c in comments)
    m = load_model(str(tmp_path / "tuned.yaml"))
    assert m.parameters == cart.model.parameters and m.dynamics_source == cart.model.dynamics_source \
        if hasattr(m, "dynamics_source") else m.parameters == cart.model.parameters
    for n in GAIN_NAMES:
        assert m.gains[n] == pytest.approx(gains[n], rel=1e-4)
    assert "| scenarios settled [%] |" in (tmp_path / "tune.md").read_text()


def test_integral_time_constants_are_those_of_the_generated_codes_linearization(cart):
    from ibismc_sym.analysis.linearization import closed_loop_linearization
    from ibismc_sym.analysis.tuning import integral_time_constants
    shipped = [cart.model.gains[n] for n in GAIN_NAMES]
    faster = [*shipped[:5], 0.3, 0.2, 0.5, shipped[8]]
    tau = integral_time_constants(cart, np.array([shipped, faster]))
    for g, t in zip((shipped, faster), tau):
        lin = closed_loop_linearization(cart, dict(zip(GAIN_NAMES, g)))
        assert t == pytest.approx(lin.slowest_time_constant, rel=1e-9)
    assert tau[1] < tau[0] / 100  # larger etas: integral action that acts


def test_a_disturbance_runs_from_rest_and_is_judged_at_its_disturbed_equilibrium(cart):
    """The pendulum tilts to hold a constant disturbance (p2 leaves its band for good): the run
    settles when its velocities settle and e1 = x1 - r returns within a twentieth of p1's band."""
    from ibismc_sym.analysis.tuning import E1_BAND_FRACTION, scenario_settled
    from ibismc_sym.model.scenarios import Disturbance
    from ibismc_sym.simulation.batch import BatchEngine
    from ibismc_sym.simulation.batch_runs import EngineResult, empty_result
    from ibismc_sym.simulation.scenario_runs import scenario_runs
    sc = Scenarios(count=0, draws=0, disturbances=(Disturbance("actuated", 0.5),))
    s = scenario_runs(BatchEngine(cart), cart, sc)
    row = int(np.flatnonzero(s.kind == "disturbance")[0])
    np.testing.assert_array_equal(s.runs.q0[row], [0.0, 0.0, 0.0, 0.0])
    assert np.any(s.runs.q0[s.kind == "start"] != 0.0)
    bands = np.array([0.02, 0.05, 0.0175, 0.05])
    nan = np.nan
    # four runs of the disturbed scenario: tilted at rest with e1 ~ 0; e1 still 5 mm off;
    # a velocity that never settles; a run that left the domain
    ts = np.array([[nan, 3.0, nan, 2.0], [nan, 3.0, nan, 2.0], [nan, nan, nan, 2.0], [1.0, 1.0, 1.0, 1.0]])
    fields = empty_result(4)
    fields.update(outcome=np.array([0, 0, 0, 2], np.intc), settling_time=ts, end_time=np.full(4, 10.0),
                  e1_final=E1_BAND_FRACTION * bands[0] * np.array([0.5, 5.0, 0.1, 0.0]), u_rms=np.zeros(4))
    result = EngineResult(**fields, b_margin=np.full(4, np.nan))
    settled, latest = scenario_settled(result, 4, 1, bands, 100.0, disturbed=np.array([True]))
    assert settled[:, 0].tolist() == [True, False, False, False]
    assert latest[0, 0] == 3.0  # the velocities' settling time
    # the same runs judged as an undisturbed scenario: the tilted pendulum is not settled
    plain, _ = scenario_settled(result, 4, 1, bands, 100.0, disturbed=np.array([False]))
    assert plain[:, 0].tolist() == [False, False, False, False]


def test_a_noisy_scenario_settles_only_as_quiet_as_lqr_on_the_same_run(cart):
    """The noise bound is LQR's RMS u on the same noisy run (same draw, same velocity estimator),
    capped at NOISE_RMS_FRACTION of the input scale; a candidate between the two is not settled."""
    from types import SimpleNamespace

    from ibismc_sym.analysis.tuning import NOISE_RMS_FRACTION, noise_limits, scenario_settled
    from ibismc_sym.simulation.batch import BatchEngine
    from ibismc_sym.simulation.scenario_runs import scenario_runs
    sc = Scenarios(count=0, draws=0, noise={"x": 1e-3, "theta": 1.745e-3})
    s = scenario_runs(BatchEngine(cart), cart, sc)
    noisy = s.kind == "noise"
    assert noisy.sum() == 1
    bands = np.array([0.02, 0.05, 0.0175, 0.05])
    limits = noise_limits(cart, s.runs, bands, 100.0, noisy)
    assert np.all(np.isinf(limits[~noisy]))
    engine = BatchEngine(cart, controller="lqr")
    lqr = engine.run(engine.own(s.runs.take(np.flatnonzero(noisy))), settle_band=bands)
    assert lqr.settled[0] and 0 < lqr.u_rms[0] < NOISE_RMS_FRACTION * 100.0
    assert limits[noisy][0] == pytest.approx(lqr.u_rms[0], rel=1e-12)
    # with a looser LQR the cap applies: a tenth of the input scale
    assert noise_limits(cart, s.runs, bands, 1.0, noisy)[noisy][0] == pytest.approx(NOISE_RMS_FRACTION)
    S = len(s.runs)
    row = int(np.flatnonzero(noisy)[0])
    rms = np.zeros((3, S))
    cap = NOISE_RMS_FRACTION * 100.0
    rms[:, row] = [0.5 * limits[row], 0.5 * (limits[row] + cap), 0.99 * cap]  # quiet; louder than LQR, twice
    result = SimpleNamespace(settled=np.ones(3 * S, bool), settling_time=np.ones((3 * S, 4)),
                             ok=np.ones(3 * S, bool), e1_final=np.zeros(3 * S), u_rms=rms.ravel())
    settled, _ = scenario_settled(result, 3, S, bands, 100.0, noisy=noisy, noise_limit=limits)
    assert settled[:, row].tolist() == [True, False, False]
    # without the LQR bound the old criterion (a tenth of the input scale) passes the third
    loose, _ = scenario_settled(result, 3, S, bands, 100.0, noisy=noisy)
    assert loose[:, row].tolist() == [True, True, True]


def _sympy_velocity_gains(s) -> tuple[float, float]:
    """du/dp1', du/dp2' at the equilibrium from the design's sympy expressions (no CasADi, no CSE):
    sign(sigma) is held constant, its derivative being 0 away from sigma = 0."""
    import sympy

    from ibismc_sym.core.symbols import CHI, ETA, KAPPA, U_SYM, R, X, Z
    m, d, rf = s.model, s.design, s.regular_form
    u = sympy.sympify(rf.physical_input).xreplace({U_SYM: d.U}).xreplace(dict(zip(X, rf.q_to_x)))
    u = u.replace(lambda e: isinstance(e, sympy.sign), lambda e: sympy.Symbol("held_sign"))
    values = {**{q: 0 for q in m.state_symbols}, **{c: 0 for c in CHI}, Z: 0, **{r: 0 for r in R[:5]},
              **dict(zip(m.parameter_symbols, m.parameters.values())), sympy.Symbol("held_sign"): 0,
              **{k: m.gains[str(k)] for k in (*KAPPA, *ETA)}}
    return tuple(float(sympy.diff(u, m.state_symbols[i]).subs(values)) for i in (1, 3))


def test_noise_gain_is_the_laws_velocity_gains_weighted_by_the_noise(cart):
    from ibismc_sym.analysis.tuning import noise_gains
    k1, k2 = _sympy_velocity_gains(cart)
    g = np.array([[cart.model.gains[n] for n in GAIN_NAMES]])
    std = (1e-3, 2e-3)
    assert noise_gains(cart, g, std)[0] == pytest.approx(np.hypot(k1 * std[0], k2 * std[1]), rel=1e-9)
    # a second gain set in the same call is evaluated with its own gains
    g2 = np.vstack([g, g * 2.0])
    out = noise_gains(cart, g2, std)
    assert out[0] == pytest.approx(noise_gains(cart, g, std)[0], rel=1e-12) and out[1] != pytest.approx(out[0])


def test_lqr_noise_gain_is_the_same_measure_of_K(cart):
    from ibismc_sym.analysis.tuning import lqr_noise_gain
    from ibismc_sym.synthesis.lqr import lqr_design
    K = lqr_design(cart).K
    assert lqr_noise_gain(cart, (1e-3, 2e-3)) == pytest.approx(np.hypot(K[1] * 1e-3, K[3] * 2e-3), rel=1e-12)


@pytest.mark.slow
def test_noise_gain_predicts_the_rms_of_u_under_noise(examples):
    """The measure ranks as the simulation does: the robust gains' RMS u under the report's noisy
    sensor is about 3x LQR's, the quiet gains' below it, and their noise gains say the same."""
    from ibismc_sym.analysis.robustness import noise_sensor, position_noise
    from ibismc_sym.analysis.tuning import lqr_noise_gain, noise_gains
    from ibismc_sym.simulation.batch import BatchEngine
    from ibismc_sym.simulation.scenario_runs import settle_bands
    from ibismc_sym.synthesis import conditions
    for name in ("cart_pendulum_robust", "cart_pendulum_quiet"):
        s = examples(name)
        std = position_noise(s)
        engine = BatchEngine(s)
        runs = engine.runs(q0=np.array(conditions.initial_state(s), dtype=float),
                           noise_std=engine.sensing.noise_for(noise_sensor(s)), seed=1, sensed=True)
        bands = settle_bands(s, s.model.scenarios)
        lqr = BatchEngine(s, controller="lqr")
        rms = (float(engine.run(runs, settle_band=bands).u_rms[0])
               / float(lqr.run(lqr.own(runs), settle_band=bands).u_rms[0]))
        gain = noise_gains(s, np.array([[s.model.gains[n] for n in GAIN_NAMES]]), std)[0] / lqr_noise_gain(s, std)
        assert gain == pytest.approx(rms, rel=0.15), name


def test_low_noise_ranks_the_noise_constraint_before_the_settled_share():
    obj = Objective()
    J = lambda e: obj(e, 10.0, 100.0)[0]  # noqa: E731
    quiet = _ev(settled=0.2, noise_ratio=0.9)
    loud = _ev(settled=1.0, worst_settle=0.1, median_settle=0.1, noise_ratio=1.01)
    assert J(quiet) < J(loud)
    # below the cap the noise gain does not count: the settled share ranks again
    assert J(_ev(settled=1.0, noise_ratio=0.99)) < J(_ev(settled=0.9, noise_ratio=0.5))


def test_low_noise_evaluator_reports_the_ratio_and_refuses_without_lqr(cart, monkeypatch):
    from ibismc_sym.analysis.tuning import Evaluator, TuningError, lqr_noise_gain, noise_gains
    from ibismc_sym.analysis.tuning import noise as tuning_noise
    from ibismc_sym.synthesis import lqr
    ev = Evaluator(cart, SMALL, low_noise=True)
    g = np.array([[cart.model.gains[n] for n in GAIN_NAMES]])
    e = ev(g)
    assert e.noise_ratio[0] == pytest.approx(noise_gains(cart, g, ev.noise_std)[0]
                                             / lqr_noise_gain(cart, ev.noise_std), rel=1e-12)
    assert Evaluator(cart, SMALL)(g).noise_ratio is None
    # --low-noise 0.8: the ratio is over 0.8 x LQR's, so the same gains stand 1/0.8 as high against it
    assert Evaluator(cart, SMALL, low_noise=0.8)(g).noise_ratio[0] == pytest.approx(e.noise_ratio[0] / 0.8, rel=1e-12)

    def no_lqr(*a, **k):
        raise lqr.LQRError("not stabilizable")
    monkeypatch.setattr(tuning_noise, "lqr_design", no_lqr)  # where lqr_noise_gain looks it up
    with pytest.raises(TuningError, match="LQR baseline"):
        Evaluator(cart, SMALL, low_noise=True)


class _WorseEvaluator(_CountingEvaluator):
    """J is smallest at the start's gains (all 1): every other gain set scores worse."""


def test_a_budget_that_finds_nothing_better_returns_the_start_saying_so(monkeypatch):
    from ibismc_sym.analysis.tuning import search
    monkeypatch.setattr(search, "Evaluator", _WorseEvaluator)
    synthesis = SimpleNamespace(model=SimpleNamespace(gains={n: 1.0 for n in GAIN_NAMES}))
    r = tune(synthesis, Scenarios(), budget_s=600.0, seed=0, population=8, max_evaluations=40)
    assert r.evaluations > 1  # it searched
    assert not r.improved and r.gains == {n: 1.0 for n in GAIN_NAMES} and r.after == r.before
    assert "returned the start" in r.message


def test_better_gains_that_settle_nothing_are_not_called_a_working_controller(monkeypatch):
    """A search whose best still settles no scenario (a hopeless start, say a wheel listed first) says so
    beside its "better" objective: the message alone read as a success."""
    from ibismc_sym.analysis.tuning import search
    monkeypatch.setattr(search, "Evaluator", _CountingEvaluator)  # J falls towards gains of 1, nothing settles
    synthesis = SimpleNamespace(model=SimpleNamespace(gains={n: 50.0 for n in GAIN_NAMES}))
    r = tune(synthesis, Scenarios(), budget_s=600.0, seed=0, population=8, max_evaluations=40)
    assert r.improved and "returned better gains" in r.message
    assert [w for w in r.warnings if w.startswith("no scenario settles with the tuned gains (")]


@pytest.mark.slow
def test_a_tiny_budget_returns_the_start_and_warns_with_the_budget_it_suggests(cart):
    r = tune(cart, SMALL, budget_s=0.01, seed=0)
    assert not r.improved and r.gains == {n: float(cart.model.gains[n]) for n in GAIN_NAMES}
    assert "returned the start" in r.message and r.after["J"] == r.before["J"]
    assert len(r.warnings) == 1 and f"--budget {r.suggested_budget_s:g}" in r.warnings[0]
    # the suggestion is the measured cost of one gain set times the evaluations a search needs
    from ibismc_sym.analysis.tuning.search import SEARCH_STEPS
    assert r.suggested_budget_s >= r.evaluation_s * 32 * SEARCH_STEPS > 0.01


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tune_never_hands_back_a_worse_objective_than_the_starts(cart, seed):
    from ibismc_sym.analysis.tuning import Evaluator
    # a poor start: the search can move either way, and must not hand back worse
    start = {**cart.model.gains, "kappa1": 0.05, "kappa3": 2.0, "eta4": 0.5}
    s = dataclasses.replace(cart, model=dataclasses.replace(cart.model, gains=start))
    r = tune(s, SMALL, budget_s=600.0, seed=seed, population=6, max_evaluations=19)
    ev = Evaluator(s, SMALL)  # scored again, independently of the search's own bookkeeping
    e = ev(np.array([[start[n] for n in GAIN_NAMES], [r.gains[n] for n in GAIN_NAMES]]))
    assert e.J[1] <= e.J[0]
    assert r.after["J"] <= r.before["J"] and (r.improved == (r.after["J"] < r.before["J"]))
    assert r.improved or r.gains == start
