"""Batch runs on a real dask cluster give exactly the local result.

The test starts what docs/results.md says to start: a `dask scheduler` and a `dask worker` with two
worker processes (nanny-supervised, daemonic: a worker may not start children), then runs the
engine, `ibismc-synth robustness --scheduler` and `ibismc-synth tune --scheduler` against them,
and last kills one worker process in the middle of a sweep.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "tests" / "models"
distributed = pytest.importorskip("dask.distributed")
pytestmark = pytest.mark.slow
BIN = Path(sys.executable).parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _command(name: str) -> str:
    found = BIN / name
    return str(found) if found.exists() else (shutil.which(name) or name)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """`dask scheduler --port P` and `dask worker tcp://127.0.0.1:P --nworkers 2 --nthreads 1`, as processes."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    logs = tmp_path_factory.mktemp("dask")
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    procs = [subprocess.Popen([_command("dask"), "scheduler", "--port", str(port), "--dashboard-address", ":0"],
                              stdout=open(logs / "scheduler.log", "w"), stderr=subprocess.STDOUT, env=env)]
    time.sleep(1.0)
    procs.append(subprocess.Popen([_command("dask"), "worker", address, "--nworkers", "2", "--nthreads", "1",
                                   "--dashboard-address", ":0"],
                                  stdout=open(logs / "worker.log", "w"), stderr=subprocess.STDOUT, env=env))
    client = None
    try:
        client = distributed.Client(address, timeout=60)
        client.wait_for_workers(2, timeout=120)
        info = client.scheduler_info()["workers"]
        assert len(info) == 2 and all(w["nthreads"] == 1 for w in info.values())
        yield address
    finally:
        from ibismc_sym.simulation.distributed import close_clients
        close_clients()
        if client is not None:
            client.close()
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.mark.parametrize("controller", ["ibismc", "lqr"])
def test_the_cluster_gives_the_local_result(cluster, cart_synthesis, monkeypatch, controller):
    from ibismc_sym.model.scenarios import Scenarios
    from ibismc_sym.simulation import distributed as D
    from ibismc_sym.simulation.batch import BatchEngine
    from ibismc_sym.simulation.scenario_runs import settle_bands

    engine = BatchEngine(cart_synthesis, controller=controller)
    starts = np.array([[0.2, 0.0, a, 0.0] for a in np.linspace(-1.0, 1.0, 7)])
    runs = engine.runs(q0=starts, duration=2.0)
    bands = settle_bands(cart_synthesis, Scenarios())
    local = engine.run(runs, settle_band=bands)
    monkeypatch.setattr(D, "SHARD_RUNS", 3)  # several shards over both worker processes: the order is tested
    remote = D.run_on_cluster(cluster, engine, runs, bands)
    for name in ("outcome", "status", "end_time", "settling_time", "itae", "u_tv", "u_peak", "b_margin",
                 "q_final"):
        np.testing.assert_array_equal(getattr(remote, name), getattr(local, name), err_msg=name)
    assert remote.backend.startswith("dask")


def _synth(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([_command("ibismc-synth"), *args], capture_output=True, text=True, timeout=600)


def test_robustness_on_the_cluster_writes_the_local_report(cluster, tmp_path):
    model = str(MODELS / "sim_linear.yaml")
    # --no-cache: the remote run computes on the cluster, it does not read back the local run's chunks
    local = _synth("robustness", model, "-o", str(tmp_path / "local"), "--quick", "-q", "--no-cache")
    assert local.returncode == 0, local.stderr
    remote = _synth("robustness", model, "-o", str(tmp_path / "remote"), "--quick", "-q", "--no-cache",
                    "--scheduler", cluster)
    assert remote.returncode == 0, remote.stderr
    a = json.loads((tmp_path / "local" / "sim_linear" / "robustness.json").read_text())
    b = json.loads((tmp_path / "remote" / "sim_linear" / "robustness.json").read_text())
    assert a == b


def test_tune_on_the_cluster_succeeds(cluster, tmp_path):
    run = _synth("tune", str(MODELS / "sim_linear.yaml"), "-o", str(tmp_path), "--budget", "15", "--scheduler",
                 cluster)
    assert run.returncode == 0, run.stderr
    assert "internal error" not in run.stderr and "Traceback" not in run.stderr
    assert (tmp_path / "sim_linear" / "tuned.yaml").is_file()
    data = json.loads((tmp_path / "sim_linear" / "tune.json").read_text())
    assert data["evaluations"] > 0


def test_a_worker_killed_mid_sweep_loses_and_duplicates_nothing(cluster, cart_synthesis, tmp_path):
    """SIGKILL one of the two worker processes after the first shard's result: its task runs again on the other
    (or on the worker its nanny starts, which has no engine yet), every shard's result arrives once, and the
    sweep equals the local run.  Last in the file: the cluster's worker is a new one afterwards."""
    import signal

    from ibismc_sym.model.scenarios import Scenarios
    from ibismc_sym.simulation import distributed as D
    from ibismc_sym.simulation.batch import BatchEngine
    from ibismc_sym.simulation.batch_runs import EngineResult
    from ibismc_sym.simulation.scenario_runs import settle_bands
    from ibismc_sym.simulation.sweep_cache import run_sweep, sweep_cache

    address, client = cluster, D._client(cluster)  # the engine's own client: one client, one event loop
    client.wait_for_workers(2, timeout=120)
    engine = BatchEngine(cart_synthesis)
    starts = np.array([[p, 0.0, a, 0.0] for p in (-0.6, 0.0, 0.6) for a in np.linspace(-1.2, 1.2, 16)])
    runs = engine.runs(q0=starts)
    bands = settle_bands(cart_synthesis, Scenarios())
    local = engine.run(runs, settle_band=bands)
    assert 0 < np.mean(local.settled) < 1
    shards = [runs.take(slice(i, i + 4)) for i in range(0, len(runs), 4)]
    pids = client.run(os.getpid)  # worker address -> its process
    arrived: list[int] = []
    killed: dict = {}

    def kill_a_busy_worker(i: int, part: EngineResult) -> None:
        arrived.append(i)
        if not killed:
            busy = [w for w, keys in client.processing().items() if keys and w in pids]
            assert busy, "no worker is running a shard: the sweep ended before the kill"
            killed["worker"], killed["after"] = busy[0], len(arrived)
            os.kill(pids[busy[0]], signal.SIGKILL)
        killed["rerun"] = max(killed.get("rerun", 0), client.run_on_scheduler(
            lambda dask_scheduler: sum(ts.suspicious for k, ts in dask_scheduler.tasks.items()
                                       if str(k).startswith("ibismc-shard-"))))
    parts = D.run_shards(address, engine, shards, bands, on_done=kill_a_busy_worker)
    assert killed["after"] < len(shards) and killed["rerun"] >= 1  # mid-sweep, and a task ran again
    assert sorted(arrived) == list(range(len(shards)))  # each shard once
    remote = EngineResult.concat(parts)
    for name, value in local.to_arrays().items():
        np.testing.assert_array_equal(getattr(remote, name), value, err_msg=name)
    # the cached sweep on the same cluster, after the loss: the same result, every chunk stored
    with sweep_cache(tmp_path) as cache:
        cached = run_sweep(engine, runs, bands, address, chunk_runs=8)
        assert cache is not None and cache.stats.reused == 0 and len(list(tmp_path.rglob("*.npz"))) == 6
    np.testing.assert_array_equal(cached.settled, local.settled)
    np.testing.assert_array_equal(cached.settling_time, local.settling_time)
