"""The README's "Your own plant, from a blank file", run as written: its YAML block saved as the
file it names, its shell block's commands run one by one with the installed `ibismc-synth`, and
what the section says of the results checked on what the commands wrote.  The two mistakes it
quotes are made on the same file and must be told as quoted."""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SECTION = "## Your own plant, from a blank file"


def walkthrough() -> tuple[str, list[str], list[str]]:
    """The section's YAML, its commands and the error lines it quotes."""
    text = (ROOT / "README.md").read_text()
    start = text.index(SECTION)
    section = text[start:text.index("\n## ", start + len(SECTION))]
    (yaml,) = re.findall(r"```yaml\n(.*?)```", section, re.S)
    (shell,) = re.findall(r"```sh\n(.*?)```", section, re.S)
    commands = [line for line in shell.splitlines() if line.strip() and not line.startswith("#")]
    quoted = [line.strip() for line in section.splitlines() if re.match(r"    cartpole\.yaml:\d+:\d+: ", line)]
    return yaml, commands, quoted


def _run(command: str, cwd: Path) -> subprocess.CompletedProcess:
    argv = shlex.split(command)
    assert argv[0] == "ibismc-synth", f"the walk-through runs ibismc-synth only, not {argv[0]!r}"
    exe = shutil.which("ibismc-synth", path=str(Path(sys.executable).parent)) or "ibismc-synth"
    return subprocess.run([exe, *argv[1:]], cwd=cwd, capture_output=True, text=True, timeout=600)


def test_the_section_is_whole():
    yaml, commands, quoted = walkthrough()
    assert "gains" not in yaml and "design" not in yaml, "the walk-through's file gives no gains"
    assert [shlex.split(c)[1] for c in commands] == ["simulate", "tune", "simulate", "firmware"]
    assert len(quoted) == 2


def test_the_quoted_mistakes_are_told_as_quoted(tmp_path):
    yaml, _, quoted = walkthrough()
    mistakes = [yaml.replace("*cos(theta)*dx", "*cos(thta)*dx"),
                yaml.replace("initial: {theta: 15 deg}", "initial: {theta: 15}")]
    for wrong, line in zip(mistakes, quoted):
        assert wrong != yaml
        (tmp_path / "cartpole.yaml").write_text(wrong)
        proc = _run("ibismc-synth cartpole.yaml -q -o out", tmp_path)
        assert proc.returncode == 2 and proc.stderr.strip() == line, proc.stderr


@pytest.mark.slow
def test_the_walkthrough_runs_as_written(tmp_path):
    if shutil.which("arm-none-eabi-gcc") is None or shutil.which("qemu-system-arm") is None:
        pytest.skip("the firmware step needs arm-none-eabi-gcc and qemu-system-arm (.ci/run installs them)")
    yaml, commands, _ = walkthrough()
    (tmp_path / "cartpole.yaml").write_text(yaml)
    out = tmp_path / "out" / "cartpole"
    seen = {}
    for command in commands:
        proc = _run(command, tmp_path)
        assert proc.returncode == 0, f"{command}: exit {proc.returncode}\n{proc.stderr}"
        step = shlex.split(command)[1]
        if step == "simulate":
            synthesis = json.loads((out / "synthesis.json").read_text())
            metrics = json.loads((out / "metrics.json").read_text())
            seen.setdefault("simulate", []).append((synthesis["gains"]["source"], metrics))
        elif step == "tune":
            seen["tune"] = json.loads((out / "tune.json").read_text())
        assert (out / "tuned.yaml").is_file() or step == "simulate", "a later run keeps the tuned file it reads"
    (first, proposed_run), (second, tuned_run) = seen["simulate"]
    assert (first, second) == ("proposed", "file")  # no gains in the file, then tuned.yaml's
    assert proposed_run["controllers"]["ibismc"]["settled"], "the proposed gains settle from the file's start"
    assert tuned_run["controllers"]["ibismc"]["settled"], "the tuned gains settle from the file's start"
    tune = seen["tune"]
    assert tune["start"] == "proposed"
    assert tune["after"]["settled"] >= tune["before"]["settled"]  # never worse than it started
    assert tune["after"]["J"] <= tune["before"]["J"]
    assert "## Instructions per step" in (out / "firmware.md").read_text()
    assert (out / "cartpole.fmu").is_file()
