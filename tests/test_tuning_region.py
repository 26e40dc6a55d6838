"""`tune --objective roa|mixed`: the region grid's share is what the robustness map counts, the
search never hands back a worse share than its start's, --grow-box's box holds, and the options'
bad values are usage errors."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pytest

from ibismc_sym.analysis.robustness import classify, roa_limits, roa_starts
from ibismc_sym.analysis.tuning import Evaluation, Evaluator, tune
from ibismc_sym.analysis.tuning.region import MIXED_START_WEIGHT, grow_box, region_grid, region_objective
from ibismc_sym.cli import COMMANDS, _parser, main
from ibismc_sym.core.symbols import GAIN_NAMES
from ibismc_sym.simulation.batch import BatchEngine
from ibismc_sym.simulation.scenario_runs import settle_bands

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "tests" / "models" / "sim_linear.yaml"


@pytest.fixture(scope="module")
def linear():
    from ibismc_sym.model.loading import load_model
    from ibismc_sym.synthesis.stages import synthesize
    return synthesize(load_model(str(MODEL)))


def _gains(s) -> np.ndarray:
    return np.array([[s.model.gains[n] for n in GAIN_NAMES]])


def _on_map_grid(s) -> Evaluator:
    """The roa objective on the robustness map's box and quick grid, without parameter draws."""
    return Evaluator(s, dataclasses.replace(s.model.scenarios, draws=0), kind="roa", grid=(9, 11), box=roa_limits(s))


def test_the_share_is_the_settled_share_of_the_maps_grid(linear):
    """Counted here from the map's own starts (roa_starts) through a plain batch run, the map's way."""
    ev = _on_map_grid(linear)
    share = ev(_gains(linear)).region[0]
    _, _, starts = roa_starts(linear, quick=True)
    np.testing.assert_allclose(ev.region.starts, starts)
    engine = BatchEngine(linear)
    r = engine.run(engine.runs(q0=starts), settle_band=settle_bands(linear, linear.model.scenarios))
    assert share == pytest.approx(np.mean(classify(r.outcome, r.status, r.settled) == 0))
    assert 0.0 < share < 1.0  # a share that can tell a wrong count


def test_a_start_is_held_only_when_every_draw_of_it_settles(linear):
    scen = dataclasses.replace(linear.model.scenarios, draws=2, uncertainty={"g": 0.5})
    ev = Evaluator(linear, scen, kind="roa", grid=(3, 4))
    g = ev.region
    assert g.draws == 2 and len(g.plant) == 12 * 3
    e = ev(_gains(linear))
    result = ev.engine.run(ev.set.runs.cross(ev.params(_gains(linear))), settle_band=ev.bands)
    ok = classify(result.outcome, result.status, result.settled) == 0
    by_start = [ok[i] and ok[12 + 2 * i] and ok[12 + 2 * i + 1] for i in range(12)]
    assert e.region[0] == pytest.approx(np.mean(by_start))


def test_with_rates_a_start_is_held_only_when_it_settles_at_every_rate(linear):
    """--roa-rates 1000,20: each start at both rates, held where both settle; each rate measured alone here."""
    scen = dataclasses.replace(linear.model.scenarios, draws=0)
    gains = np.array([[HOLDING[n] for n in GAIN_NAMES]])
    both = Evaluator(linear, scen, kind="roa", grid=(3, 4), rates=(1000.0, 20.0))
    assert both.region.periods == (0.001, 0.05) and len(both.set.runs) == 24
    alone = []
    for rate in (1000.0, 20.0):
        engine = BatchEngine(linear)
        r = engine.run(engine.runs(q0=both.region.starts, period=1.0 / rate, duration=both.duration,
                                   ctrl_params=both.params(gains)[0]), settle_band=both.bands)
        alone.append(classify(r.outcome, r.status, r.settled) == 0)
    assert alone[0].all() and not alone[1].any()  # held at 1 kHz, lost at 20 Hz: the rates are told apart
    assert both(gains).region[0] == pytest.approx(np.mean(alone[0] & alone[1]))
    assert Evaluator(linear, scen, kind="roa", grid=(3, 4))(gains).region[0] == 1.0  # the model's own rate alone
    assert both.region.describe(linear.model.state_names)["rates_hz"] == [1000.0, 20.0]


def test_roa_ranks_by_the_share_alone_and_mixed_by_the_share_first():
    def ev(region, median, J):
        one = np.array([1.0])
        return Evaluation(settled=one, worst_settle=one, median_settle=np.array([median]), itae=one, margin=one,
                          tv=one, peak=one, J=np.array([J]), region=np.array([region]))
    n = 99
    # one start more outweighs any median settling time (roa) and any scenario objective (mixed)
    assert region_objective("roa", ev(50 / n, 20.0, 0.0), n, 10.0) < region_objective("roa", ev(49 / n, 0.0, 0.0),
                                                                                       n, 10.0)
    assert region_objective("mixed", ev(50 / n, 0.0, 0.9 * MIXED_START_WEIGHT), n, 10.0) < \
        region_objective("mixed", ev(49 / n, 0.0, 0.0), n, 10.0)
    # on the same share: the shorter median settling time, the smaller scenario objective
    assert region_objective("roa", ev(0.5, 1.0, 0.0), n, 10.0) < region_objective("roa", ev(0.5, 2.0, 0.0), n, 10.0)
    assert region_objective("mixed", ev(0.5, 0.0, 1.0), n, 10.0) < region_objective("mixed", ev(0.5, 0.0, 2.0), n,
                                                                                    10.0)


def test_grow_box_stops_at_the_first_box_that_does_not_hold():
    from types import SimpleNamespace
    base = SimpleNamespace(box=((-1.0, 1.0), (-2.0, 2.0)))
    seen = []

    def share_of(box):
        seen.append(box)
        return 1.0 if box[0][1] <= 1.35 else 0.5
    out = grow_box(share_of, lambda box: box, base, 1.0, 0.9, ((-np.inf, np.inf), (-2.5, 2.5)))
    assert out["largest_held"]["scale"] == pytest.approx(1.3)
    assert out["steps"][-1]["share"] < 0.9 and out["stopped"] == "the share fell below 0.9"
    assert seen[-1][1] == (-2.5, 2.5)  # p2 clipped to its limits while p1 grows on
    # a box that does not hold shrinks until one does
    out = grow_box(share_of, lambda box: box, SimpleNamespace(box=((-2.0, 2.0), (0.0, 1.0))), 0.5, 0.9,
                   ((-np.inf, np.inf), (-np.inf, np.inf)))
    assert out["largest_held"]["scale"] == pytest.approx(0.6) and out["largest_held"]["box"][0] == [-1.2, 1.2]


def test_the_search_never_hands_back_a_smaller_share_than_its_start(linear):
    start = {**linear.model.gains, "kappa1": 0.05, "kappa3": 0.5}
    s = dataclasses.replace(linear, model=dataclasses.replace(linear.model, gains=start))
    r = tune(s, budget_s=600.0, seed=1, population=6, max_evaluations=19, objective="roa", grid=(3, 4))
    ev = Evaluator(s, s.model.scenarios, kind="roa", grid=(3, 4))  # scored again, independently
    e = ev(np.array([[start[n] for n in GAIN_NAMES], [r.gains[n] for n in GAIN_NAMES]]))
    assert e.J[1] <= e.J[0] and e.region[1] >= e.region[0]
    assert r.region["share_before"] == pytest.approx(e.region[0]) and r.region["share_after"] == pytest.approx(
        e.region[1])
    assert r.improved or r.gains == start


# gains a short roa tune of sim_linear found: every start of its 3 x 4 grid held
HOLDING = {"kappa1": 8.9181, "kappa2": 6.9138, "kappa3": 10.027, "kappa4": 25.362, "kappa5": 0.87005,
           "eta1": 0.017834, "eta2": 0.005557, "eta3": 0.014137, "eta4": 7.3406}


def test_grow_box_reports_the_largest_box_that_holds_and_the_next_does_not(linear):
    r = tune(linear, budget_s=600.0, seed=0, population=6, max_evaluations=7, objective="roa", grid=(3, 4),
             grow=0.75, init=[HOLDING])
    grown = r.region["grow"]
    held = grown["largest_held"]
    assert r.region["share_after"] >= 0.75 and held is not None and held["scale"] >= 1.0
    scen = linear.model.scenarios
    ev = Evaluator(linear, scen, kind="roa", grid=(3, 4))
    tuned = np.array([[r.gains[n] for n in GAIN_NAMES]])

    def share(box):  # measured again, on a grid built here
        return ev.region_share(tuned, region_grid(linear, scen, ev.engine, (3, 4), box))[0]
    assert share(tuple(tuple(b) for b in held["box"])) == pytest.approx(held["share"])
    if grown["stopped"] == "the share fell below 0.75":  # the next step's box does not hold
        nxt = grown["steps"][-1]
        assert nxt["scale"] == pytest.approx(held["scale"] + 0.1) and share(tuple(tuple(b) for b in nxt["box"])) < 0.75
    assert ev.lqr_share(region_grid(linear, scen, ev.engine, (3, 4), tuple(tuple(b) for b in held["box"]))) == \
        pytest.approx(grown["lqr_share"])


@pytest.mark.slow
def test_tune_roa_writes_the_grid_the_shares_and_lqrs_and_a_grown_box_that_holds(tmp_path, linear):
    assert main(["tune", str(MODEL), "-o", str(tmp_path), "--budget", "6", "--objective", "roa", "--grid", "3x4",
                 "--grow-box", "0.75", "-q"]) == 0
    folder = tmp_path / "sim_linear"
    data = json.loads((folder / "tune.json").read_text())
    r = data["region"]
    assert data["objective"] == "roa" and data["command"].endswith("--objective roa --grid 3x4 --grow-box 0.75")
    assert r["grid"]["shape"] == [3, 4] and r["share_after"] >= r["share_before"]
    tuned = np.array([[data["gains_after"][n] for n in GAIN_NAMES]])
    scen = linear.model.scenarios
    ev = Evaluator(linear, scen, kind="roa", grid=(3, 4))
    assert ev(tuned).region[0] == pytest.approx(r["share_after"])
    assert ev.lqr_share(ev.region) == pytest.approx(r["lqr_share"])
    grown = r["grow"]
    held = grown["largest_held"]
    # the budget decides how far the search gets: a box held, measured again here, or none and every
    # box tried below the threshold
    if held is None:
        assert all(step["share"] < 0.75 for step in grown["steps"])
    else:
        box = tuple(tuple(b) for b in held["box"])
        assert ev.region_share(tuned, region_grid(linear, scen, ev.engine, (3, 4), box))[0] >= 0.75
    text = (folder / "tune.md").read_text()
    assert "## Region of attraction" in text and "LQR (design.lqr, the same limit)" in text
    assert ("The largest box held" in text) == (held is not None)
    # mixed, without --grow-box: the share ranks first, the scenarios' measures are still reported
    assert main(["tune", str(MODEL), "-o", str(tmp_path), "--budget", "3", "--objective", "mixed", "--grid", "3x3",
                 "-q"]) == 0
    data = json.loads((folder / "tune.json").read_text())
    assert data["objective"] == "mixed" and "grow" not in data["region"]
    assert data["region"]["share_after"] >= data["region"]["share_before"]
    assert data["scenarios"] == len(Evaluator(linear, scen).set.runs)  # the scenarios, not the grid's runs
    assert "then by the scenarios as below" in (folder / "tune.md").read_text()


@pytest.mark.slow
def test_the_share_equals_the_robustness_reports_on_its_grid(linear):
    from ibismc_sym.analysis.robustness_tests import robustness_tests
    roa = robustness_tests(linear, quick=True).data["tests"]["region_of_attraction"]
    ev = _on_map_grid(linear)
    assert ev(_gains(linear)).region[0] == pytest.approx(roa["ibismc_settled_share"])
    assert ev.lqr_share(ev.region) == pytest.approx(roa["lqr_settled_share"])


@pytest.mark.parametrize("argv,expected", [
    (["--objective", "best"], "--objective best: choose one of scenarios, roa, mixed"),
    (["--objective", "roa", "--grid", "9by11"], "give the points in p1 and p2 as N1xN2"),
    (["--objective", "roa", "--grid", "1x11"], "at least 2 points"),
    (["--objective", "roa", "--grid", "1000x1000"], "at most 10000"),
    (["--objective", "roa", "--grow-box", "1.5"], "a number in (0, 1]"),
    (["--objective", "roa", "--grow-box", "most"], "a number in (0, 1]"),
    (["--grid", "9x11"], "--grid is for the region grid: give --objective roa or mixed"),
    (["--grow-box", "0.9"], "--grow-box is for the region grid"),
    (["--objective", "roa", "--roa-rates", "1000,fast"], "give controller rates in Hz"),
    (["--objective", "roa", "--roa-rates", "1000,-100"], "give controller rates in Hz"),
    (["--roa-rates", "100"], "--roa-rates is for the region grid"),
    (["--map-box"], "--map-box is for the region grid: give --objective roa or mixed"),
    (["--low-noise", "0"], "--low-noise 0: the ratio to the LQR baseline's noise gain must be a positive number"),
    (["--low-noise", "-0.5"], "must be a positive number"),
    (["--low-noise", "nan"], "must be a positive number"),
])
def test_bad_region_options_are_usage_errors(tmp_path, capsys, argv, expected):
    assert main(["tune", str(MODEL), "-o", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err
    assert not (tmp_path / "sim_linear").exists()


def test_docs_cli_names_every_tune_option():
    text = (ROOT / "docs" / "cli.md").read_text()
    usage = re.search(r"^ +ibismc-synth tune .*$", text, re.M)
    assert usage is not None
    options = [o for a in _parser(COMMANDS["tune"], "ibismc-synth tune")._actions for o in a.option_strings
               if o.startswith("--") and o not in ("--help", "--version", "--quiet", "--outdir")]
    assert {"--objective", "--grid", "--grow-box"} <= set(options)
    for o in options:
        assert o in usage.group(0), o
        assert o in text.replace(usage.group(0), ""), o  # described in the text, not only listed


@pytest.mark.slow
def test_the_roa_objective_on_a_dask_scheduler_is_the_local_one(linear):
    distributed = pytest.importorskip("dask.distributed")
    from ibismc_sym.simulation.distributed import close_clients
    gains = np.vstack([_gains(linear), [[HOLDING[n] for n in GAIN_NAMES]]])
    local = Evaluator(linear, linear.model.scenarios, kind="mixed", grid=(3, 4))
    want, want_lqr = local(gains), local.lqr_share(local.region)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster:
        try:
            remote = Evaluator(linear, linear.model.scenarios, kind="mixed", grid=(3, 4),
                               scheduler=cluster.scheduler_address)
            got = remote(gains)
            assert remote.lqr_share(remote.region) == want_lqr
        finally:
            close_clients()
    np.testing.assert_array_equal(got.region, want.region)
    np.testing.assert_array_equal(got.J, want.J)
    assert want.region[1] > want.region[0]  # two gain sets the share tells apart


@pytest.mark.parametrize("argv, cap", [([], None), (["--low-noise"], 1.0), (["--low-noise", "0.95"], 0.95)])
def test_low_noise_takes_an_optional_ratio_to_lqrs_noise_gain(argv, cap):
    args = _parser(COMMANDS["tune"], "ibismc-synth tune").parse_args(["m.yaml", *argv])
    assert args.low_noise == cap


def test_the_map_box_is_the_grid_the_search_ranks_on(linear):
    """`tune --map-box`: the region grid over the robustness map's box, not the scenario box."""
    r = tune(linear, budget_s=600.0, seed=0, population=4, max_evaluations=4, objective="roa", grid=(3, 4),
             box=roa_limits(linear))
    names = linear.model.state_names
    (a, b), (c, d) = roa_limits(linear)
    assert r.region["grid"]["box"] == {names[0]: [a, b], names[2]: [c, d]}
    plain = tune(linear, budget_s=600.0, seed=0, population=4, max_evaluations=4, objective="roa", grid=(3, 4))
    assert plain.region["grid"]["box"] != r.region["grid"]["box"]
    # the share is the map's own count on that grid (an Evaluator on the same box scores it again)
    ev = Evaluator(linear, linear.model.scenarios, kind="roa", grid=(3, 4), box=roa_limits(linear))
    assert r.region["share_after"] == pytest.approx(ev(np.array([[r.gains[n] for n in GAIN_NAMES]])).region[0])
