"""The batch engine against the scalar `simulate`: the same runs, the metrics recomputed from SimResult."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ibismc_sym.controllers.ibismc import make_controller
from ibismc_sym.core.cbuild import compiler_available
from ibismc_sym.core.interface import Status
from ibismc_sym.model.loading import load_model
from ibismc_sym.model.sensors import EstimatorSpec, Sensors, SignalSensor
from ibismc_sym.simulation import closed_loop as S
from ibismc_sym.simulation.batch import OUTCOMES, BatchEngine, BatchError, run_noise
from ibismc_sym.simulation.plant import ExtraAcceleration, Plant
from ibismc_sym.simulation.sensing import sensing_for
from ibismc_sym.synthesis.stages import synthesize

MODELS = Path(__file__).resolve().parent / "models"
BAND = np.array([0.1, 0.2, 0.05, 0.3])  # wide: short runs (the Python loop is slow) still settle some
RMS_AFTER = 0.5
needs_cc = pytest.mark.skipif(not compiler_available(), reason="no C compiler")


@pytest.fixture(scope="module")
def engines(cart_synthesis):
    out = {"numpy": BatchEngine(cart_synthesis, "numpy")}
    if compiler_available():
        out["c"] = BatchEngine(cart_synthesis, "c")
    return out


def _scenarios(engine: BatchEngine):
    """ok nominal; a controller fault (an integrator at a tiny state_limit, from a steep start); left
    the domain (a weak input limit); parameter error in the plant; extra and matched accelerations
    from t = 0.4 s."""
    names = engine.param_names
    P = np.tile(engine.default_params(), (5, 1))
    plant = np.tile(engine.runs().plant_params[0], (5, 1))
    q0 = np.tile(engine.runs().q0[0], (5, 1))
    q0[1, 2] = 1.1  # theta0 near the domain's edge: |b| falls below b_min (floored, not a fault) ...
    P[1, names.index("state_limit")] = 1e-3  # ... and an integrator reaches the bound: STATE_LIMIT
    P[2, names.index("u_limit")] = 3.0  # too weak to hold the pendulum up
    pn = list(engine.plant_param_names)
    plant[3, pn.index("m")] *= 1.2
    plant[3, pn.index("l")] *= 0.85
    return engine.runs(ctrl_params=P, plant_params=plant, q0=q0, duration=1.2,
                       accel_p1=[0, 0, 0, 0, 0.4], accel_p2=[0, 0, 0, 0, -1.5], accel_matched=[0, 0, 0, 0, 2.5],
                       accel_t_on=[0, 0, 0, 0, 0.4])


def _plant_for(engine, runs, i, kernel):
    extra = ExtraAcceleration(runs.accel_p1[i], runs.accel_p2[i], runs.accel_matched[i], runs.accel_t_on[i])
    return Plant(engine.synthesis, int(runs.substeps[i]), dict(zip(engine.plant_param_names, runs.plant_params[i])),
                 kernel=kernel, extra_acceleration=extra)


def _expected(res: S.SimResult, band, rms_after: float, h: float) -> dict:
    """The engine's metrics, from the samples of a SimResult (the diverged row carries no controller values)."""
    keep = res.ctrl_status != -1
    t, q, u, ref = res.t[keep], res.q[keep], res.u[keep], res.ref[keep]
    err = np.stack([q[:, 0] - ref[:, 0], q[:, 1] - ref[:, 1], q[:, 2], q[:, 3]], axis=1)
    settle = np.full(4, np.nan)
    for i in range(4):
        f = np.abs(err[:, i]) - band[i]
        out = np.flatnonzero(~(f <= 0))
        if res.status != S.RUN_OK or (out.size and out[-1] == len(t) - 1):
            continue
        if out.size == 0:
            settle[i] = t[0]
        else:
            j = out[-1]
            settle[i] = t[j] + (t[j + 1] - t[j]) * f[j] / (f[j] - f[j + 1])
    late = u[t >= rms_after]
    sat = (res.ctrl_status[:-1] & int(Status.SATURATED)) != 0
    return {
        "outcome": OUTCOMES.index(res.status), "end_time": res.end_time, "n_samples": len(res.t),
        "status": int(res.ctrl_status[-1]), "settling_time": settle,
        "itae": [np.trapezoid(t * np.abs(err[:, k]), t) for k in (0, 2)],
        "iae": [np.trapezoid(np.abs(err[:, k]), t) for k in (0, 2)],
        "u_tv": np.sum(np.abs(np.diff(u))), "u_peak": np.max(np.abs(u)),
        "u_rms": math.sqrt(np.mean(late ** 2)) if late.size else math.nan, "sat_time": h * np.count_nonzero(sat),
        "peak_error": np.max(np.abs(err), axis=0), "q_final": res.q[-1], "e1_final": res.e[-1, 0],
    }


def _compare(got, i: int, want: dict, tol: float = 1e-12) -> None:
    for key, value in want.items():
        g = np.asarray(getattr(got, key)[i], dtype=float)
        w = np.asarray(value, dtype=float)
        assert g.shape == w.shape, key
        assert np.allclose(g, w, rtol=tol, atol=tol, equal_nan=True), (key, g, w)


def _simulate(engine, runs, i, backend, tmp_path, kernel="auto"):
    params = dict(zip(engine.param_names, runs.ctrl_params[i]))
    ctrl = make_controller(engine.synthesis, backend, tmp_path / backend, params=params)
    return S.simulate(engine.synthesis, ctrl, duration=float(runs.duration[i]), period=float(runs.period[i]),
                      initial=dict(zip(engine.synthesis.model.state_names, runs.q0[i])),
                      plant=_plant_for(engine, runs, i, kernel))


@pytest.mark.slow
@pytest.mark.parametrize("path,backend,kernel", [pytest.param("c", "c", "c", marks=needs_cc),
                                                 ("numpy", "python", "python")])
def test_batch_equals_simulate_on_every_kind_of_run(engines, tmp_path, path, backend, kernel):
    engine = engines[path]
    runs = _scenarios(engine)
    got = engine.run(runs, settle_band=BAND, rms_after=RMS_AFTER)
    assert got.backend == path
    names = list(got.outcome_names)
    assert names[:3] == [S.RUN_OK, S.RUN_FAULT, S.RUN_LEFT_DOMAIN], names
    assert got.status[1] & int(Status.STATE_LIMIT) and got.left[2] == 2  # theta left
    settle = np.isfinite(got.settling_time)
    assert settle[0].any() and not settle[0].all() and not settle[1:3].any()
    results = [_simulate(engine, runs, i, backend, tmp_path, kernel) for i in range(len(runs))]
    for i, res in enumerate(results):
        _compare(got, i, _expected(res, BAND, RMS_AFTER, float(runs.period[i])))
    # parameter error and the extra accelerations change the run (they are not ignored)
    assert abs(got.itae[3, 0] - got.itae[0, 0]) > 1e-3 and abs(got.itae[4, 0] - got.itae[0, 0]) > 1e-3


def _baseline_scenarios(engine: BatchEngine):
    """ok nominal; left the domain (a weak input limit); parameter error; extra and matched accelerations
    from t = 0.4 s; a start far off."""
    names = engine.param_names
    P = np.tile(engine.default_params(), (5, 1))
    plant = np.tile(engine.runs().plant_params[0], (5, 1))
    q0 = np.tile(engine.runs().q0[0], (5, 1))
    P[1, names.index("u_limit")] = 3.0
    pn = list(engine.plant_param_names)
    plant[2, pn.index("m")] *= 1.2
    plant[2, pn.index("l")] *= 0.85
    q0[4] = [-0.4, 0.3, -0.6, 0.5]
    return engine.runs(ctrl_params=P, plant_params=plant, q0=q0, duration=1.2,
                       accel_p1=[0, 0, 0, 0.4, 0], accel_p2=[0, 0, 0, -1.5, 0], accel_matched=[0, 0, 0, 2.5, 0],
                       accel_t_on=[0, 0, 0, 0.4, 0])


@pytest.mark.parametrize("kind", ["lqr", "sosmc"])
@pytest.mark.slow
@pytest.mark.parametrize("path,backend,kernel", [pytest.param("c", "c", "c", marks=needs_cc),
                                                 ("numpy", "python", "python")])
def test_each_baseline_through_the_engine_is_the_scalar_simulate(cart_synthesis, kind, path, backend, kernel):
    from ibismc_sym.controllers import make_controller as make
    engine = BatchEngine(cart_synthesis, path, controller=kind)
    runs = _baseline_scenarios(engine)
    got = engine.run(runs, settle_band=BAND, rms_after=RMS_AFTER)
    assert got.backend == path and got.outcome_names[1] == S.RUN_LEFT_DOMAIN
    for i in range(len(runs)):
        ctrl = make(cart_synthesis, backend, params=dict(zip(engine.param_names, runs.ctrl_params[i])), kind=kind)
        res = S.simulate(cart_synthesis, ctrl, duration=float(runs.duration[i]), period=float(runs.period[i]),
                         initial=dict(zip(cart_synthesis.model.state_names, runs.q0[i])),
                         plant=_plant_for(engine, runs, i, kernel))
        want = _expected(res, BAND, RMS_AFTER, float(runs.period[i]))
        want.pop("e1_final")  # e1 of a baseline is its own error, not the IBISMC's
        _compare(got, i, want)
    assert np.all(np.isnan(got.b_margin)) and np.all(np.isinf(got.b_abs_min))  # no b, no singular set


@pytest.mark.parametrize("kind", ["ibismc", "lqr", "sosmc"])
def test_settled_means_inside_every_band_over_the_dwell_at_the_end(cart_synthesis, kind):
    from ibismc_sym.simulation.metrics import settle_dwell
    engine = BatchEngine(cart_synthesis, controller=kind)
    runs = engine.runs(duration=[3.0, 10.0])
    res = engine.run(runs, settle_band=[0.02, 0.05, 0.0175, 0.05])
    dwell = settle_dwell(runs.duration)
    assert np.allclose(dwell, [1.0, 1.0])
    latest = np.max(res.settling_time, axis=1)
    assert np.array_equal(res.settled, res.ok & (latest <= res.end_time - dwell))
    # a band entered 0.5 s before the end is not settled, one entered 2 s before is
    late = np.array([[0.0, 0.0, 0.0, 9.5], [0.0, 0.0, 0.0, 8.0]])
    import dataclasses
    fake = dataclasses.replace(res.take([1, 1]), settling_time=late)
    assert fake.settled.tolist() == [False, True]


@needs_cc
def test_the_c_path_matches_the_fused_c_loop_bit_for_bit(engines, tmp_path):
    engine = engines["c"]
    runs = _scenarios(engine).take([0, 4])
    got = engine.run(runs, settle_band=BAND)
    for i in range(2):
        res = _simulate(engine, runs, i, "c", tmp_path, "c")
        assert res.settings["loop"].startswith("C")
        assert got.q_final[i].tolist() == res.q[-1].tolist()
        assert got.u_peak[i] == np.max(np.abs(res.u))
    # and the nominal run against simulate as a user calls it (the model's own plant, no extras)
    ctrl = make_controller(engine.synthesis, "c", tmp_path / "plain")
    plain = S.simulate(engine.synthesis, ctrl, duration=float(runs.duration[0]))
    _compare(got, 0, _expected(plain, BAND, 0.5 * float(runs.duration[0]), float(runs.period[0])))


@pytest.mark.slow
def test_a_diverging_run_is_reported_as_simulate_reports_it(tmp_path):
    s = synthesize(load_model(str(MODELS / "sim_diverging.yaml")))
    engine = BatchEngine(s, "numpy")
    runs = engine.runs(n=1)
    got = engine.run(runs)
    res = S.simulate(s, make_controller(s, "python", tmp_path), plant=Plant(s, kernel="python"))
    assert res.status == S.RUN_DIVERGED and got.outcome_names[0] == S.RUN_DIVERGED
    assert got.status[0] == -1 and np.isnan(got.e1_final[0])
    _compare(got, 0, _expected(res, np.array([0.01] * 4), 5.0, float(runs.period[0])))
    if compiler_available():
        c = BatchEngine(s, "c").run(runs)
        for key in ("outcome", "end_time", "n_samples", "itae", "u_tv", "q_final"):
            assert np.allclose(getattr(c, key), getattr(got, key), rtol=1e-9, equal_nan=True), key


class _Measured:
    """A controller behind the sensor and estimator the engine models, written out here on its own
    (not the generated estimator): positions taken `delay` samples earlier, plus the run's noise,
    quantized half up; velocities by (tau v + y_k - y_(k-1)) / (tau + h) from v_0 = 0."""

    def __init__(self, inner, noise, tau, h, delay=0, resolution=(0.0, 0.0)):
        self.inner, self.noise, self.tau, self.h = inner, noise, tau, h
        self.delay, self.res = delay, np.array(resolution)
        self.k, self.past = 0, []
        self.b_seen: list[float] = []

    def _q(self, q):
        self.past.append((q[0], q[2]))
        y = np.array(self.past[max(0, self.k - self.delay)]) + self.noise[self.k]
        y = np.where(self.res > 0, np.floor(y / np.where(self.res > 0, self.res, 1) + 0.5) * self.res, y)
        self.v = np.zeros(2) if self.k == 0 else (self.tau * self.v + (y - self.y)) / (self.tau + self.h)
        self.y = y
        return (y[0], self.v[0], y[1], self.v[1])

    def reset(self, q, ref=None):
        self.k, self.past = 0, []
        self.first = self._q(q)
        return self.inner.reset(self.first, ref)

    def step(self, q, ref=None, dt=0.0):
        qm = self._q(q) if self.b_seen else self.first
        u = self.inner.step(qm, ref, dt)
        self.b_seen.append(self.inner.b)
        self.k += 1
        return u

    def __getattr__(self, item):
        return getattr(self.inner, item)


def _fd_sensing(synthesis, tau, delay=0, resolution=(0.0, 0.0)):
    names = synthesis.model.state_names
    signals = (SignalSensor(names[0], resolution[0]), SignalSensor(names[2], resolution[1]))
    return sensing_for(synthesis, Sensors(signals, delay, EstimatorSpec("filtered_difference", tau=tau)))


@pytest.mark.slow
@pytest.mark.parametrize("path,delay,resolution", [
    ("numpy", 0, (0.0, 0.0)),
    # a quantized signal is as exact as the arithmetic before it (1e-16 flips a count): C against C
    pytest.param("c", 3, (1e-3, 2 * math.pi / 4096), marks=needs_cc)])
def test_sensor_and_estimator_are_those_of_a_scalar_loop(cart_synthesis, tmp_path, path, delay, resolution):
    """The engine's sensed run against the chain written out by hand: the delay, the noise, the
    quantization and the filtered difference."""
    engine = BatchEngine(cart_synthesis, path, sensing=_fd_sensing(cart_synthesis, 0.02, delay, resolution))
    runs = engine.runs(n=1, duration=0.4, noise_std=[2e-3, 0.01], seed=7, sensed=True)
    got = engine.run(runs, settle_band=BAND, rms_after=0.2)
    noise = run_noise(runs, 0)
    h = float(runs.period[0])
    backend, kernel = ("python", "python") if path == "numpy" else ("c", "c")
    ctrl = _Measured(make_controller(engine.synthesis, backend, tmp_path), noise, 0.02, h, delay, resolution)
    res = S.simulate(engine.synthesis, ctrl, duration=0.4, plant=_plant_for(engine, runs, 0, kernel), sensed=False,
                     fused=False)
    _compare(got, 0, _expected(res, BAND, 0.2, h))
    assert np.isfinite(got.u_rms[0])
    assert np.isclose(got.b_abs_min[0], np.min(np.abs(ctrl.b_seen)), rtol=1e-12)
    # the noise is felt, and a run that is not sensed does not feel it
    quiet = engine.run(engine.runs(n=1, duration=0.4, sensed=True), settle_band=BAND, rms_after=0.2)
    assert abs(got.u_tv[0] - quiet.u_tv[0]) > 1.0
    exact, unsensed = (engine.run(engine.runs(n=1, duration=0.4, noise_std=std, seed=7, sensed=False),
                                  settle_band=BAND, rms_after=0.2) for std in ([0.0, 0.0], [2e-3, 0.01]))
    assert unsensed.u_tv[0] == exact.u_tv[0] != quiet.u_tv[0]


@pytest.mark.slow
@needs_cc
def test_c_and_numpy_paths_agree_with_noise_and_are_reproducible(engines):
    runs = engines["c"].runs(n=3, duration=1.0, noise_std=[[1e-3, 0.0], [1e-3, 0.017], [0.0, 0.0]],
                             seed=[1, 2, 3], sensed=[True, True, False])
    a = engines["c"].run(runs, chunk_size=1)
    b = engines["numpy"].run(runs)
    again = engines["c"].run(runs)
    for key in ("outcome", "end_time", "itae", "u_tv", "u_peak", "u_rms", "b_abs_min", "q_final", "sat_time"):
        assert np.allclose(getattr(a, key), getattr(b, key), rtol=1e-11, atol=1e-12, equal_nan=True), key
        assert np.array_equal(getattr(a, key), getattr(again, key), equal_nan=True), key
    parts = engines["c"].run(runs.take(slice(0, 2))), engines["c"].run(runs.take([2]))
    joined = type(a).concat(parts)
    assert np.array_equal(joined.u_tv, a.u_tv) and np.array_equal(joined.take([1]).q_final, a.q_final[[1]])
    other = engines["c"].run(engines["c"].runs(n=1, duration=1.0, noise_std=[1e-3, 0.017], seed=99, sensed=True))
    assert other.u_tv[0] != a.u_tv[1]


def test_runs_broadcast_and_cross(engines):
    e = engines["numpy"]
    r = e.runs(q0=np.zeros((3, 4)), period=0.002)
    assert len(r) == 3 and np.all(r.period == 0.002) and r.ctrl_params.shape == (3, len(e.param_names))
    assert np.allclose(r.plant_params[1], [e.synthesis.model.parameters[n] for n in e.plant_param_names])
    G = np.stack([e.default_params({"kappa1": v}) for v in (1.0, 2.0)])
    x = r.cross(G)
    assert len(x) == 6 and np.all(x.ctrl_params[:3, e.param_names.index("kappa1")] == 1.0)
    assert np.all(x.ctrl_params[3:, e.param_names.index("kappa1")] == 2.0)
    assert np.array_equal(x.q0[3:], r.q0)


@pytest.mark.parametrize("fields,match", [({"period": 0.0}, "period"), ({"substeps": 0}, "substeps"),
                                          ({"est_params": [np.inf, 10.0]}, "est_params"),
                                          ({"noise_std": [-1.0, 0.0]}, "noise_std"),
                                          ({"seed": -3}, "seed"), ({"q0": [0.0, np.nan, 0.0, 0.0]}, "q0")])
def test_invalid_runs_are_refused_clearly(engines, fields, match):
    e = engines["numpy"]
    with pytest.raises(BatchError, match=match):
        e.run(e.runs(n=1, **fields))


def test_unknown_names_are_refused(engines):
    e = engines["numpy"]
    with pytest.raises(BatchError, match="unknown run field"):
        e.runs(gains=1.0)
    with pytest.raises(BatchError, match="unknown controller parameter"):
        e.default_params({"kappa9": 1.0})
    with pytest.raises(BatchError, match="unknown batch backend"):
        BatchEngine(e.synthesis, "fortran")
