"""Batch runs on a real dask cluster give exactly the local result.

The test starts what docs/results.md says to start: a `dask scheduler` and a `dask worker` with two
worker processes (nanny-supervised, daemonic: a worker may not start children), then runs the
engine, `ibismc-synth robustness --scheduler` and `ibismc-synth tune --scheduler` against them.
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
    local = _synth("robustness", model, "-o", str(tmp_path / "local"), "--quick", "-q")
    assert local.returncode == 0, local.stderr
    remote = _synth("robustness", model, "-o", str(tmp_path / "remote"), "--quick", "-q", "--scheduler", cluster)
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
