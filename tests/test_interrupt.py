"""Ctrl-C and SIGTERM in the middle of a run: exit 130 / 143, nothing new left behind, a previous
good result whole; and the generated Python Controller refuses what is not a state."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # end to end: a real process, signalled while it runs

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "examples" / "cart_pendulum.yaml"


def _files(folder: Path) -> dict[Path, bytes]:
    return {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize("sig,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_mid_run_leaves_nothing_new(tmp_path, sig, status):
    out = tmp_path / "out"
    good = out / "cart_pendulum"
    good.mkdir(parents=True)
    (good / "synthesis.json").write_text("{\"earlier\": \"result\"}\n")
    before = _files(out)
    proc = subprocess.Popen([sys.executable, "-m", "ibismc_sym.cli", str(MODEL), "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # wait until it is writing: the staging folder exists
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not any(p.name.startswith(".cart_pendulum.staging-") for p in out.iterdir()):
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == status, err
    assert "Traceback" not in err and "nothing was written" in err
    assert _files(out) == before
    assert sorted(p.name for p in out.iterdir()) == ["cart_pendulum"]


def test_generated_controller_refuses_what_is_not_a_state(cart_py):
    c = cart_py.Controller()
    for bad in (None, "1234", True, b"1234", ["1", "2", "3", "4"], [True, 0.0, 0.0, 0.0]):
        with pytest.raises(TypeError):
            c.step(bad)
        with pytest.raises(TypeError):
            c.reset(bad)
    with pytest.raises(ValueError):
        c.step([0.0, 0.0, 0.0])
    assert c.reset([0.1, 0.0, 0.2, 0.0]) == c.status
    assert c.reset([float("nan"), 0.0, 0.0, 0.0]) == c.status == cart_py.STATUS_NONFINITE_INPUT


def test_an_interrupt_swallowed_inside_the_run_still_stops_it(tmp_path):
    """A library's bare except can eat the KeyboardInterrupt a signal raises: the staged
    output must still refuse to commit, and the interrupt reaches the caller."""
    import os

    from ibismc_sym.pipeline import Terminated, staged_output
    for sig, exc in ((signal.SIGINT, KeyboardInterrupt), (signal.SIGTERM, Terminated)):
        with pytest.raises(exc):
            with staged_output(tmp_path, "m") as folder:
                (folder / "result.txt").write_text("half done")
                try:
                    os.kill(os.getpid(), sig)
                    time.sleep(1.0)  # the handler runs here and raises
                except BaseException:  # noqa: B036 -- what sympy's bare excepts do
                    pass
        assert sorted(p.name for p in tmp_path.iterdir()) == []
