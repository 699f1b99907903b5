"""Ctrl-C (SIGINT) and SIGTERM in `prnn-cosim demo` and `report --quick`: the program says
"interrupted", exits with status 130, removes the FMUs it unpacked into the temporary folder
(a private TMPDIR here, so that every leftover would show) and its output folder under
construction, and leaves an earlier output folder as it was."""

import os
import pathlib
import signal
import subprocess
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MASTER = ROOT / "target" / "release" / "prnn-cosim"
FMU = ROOT / "target" / "fmu" / "PrnnAbc.fmu"
FMU3 = ROOT / "target" / "fmu" / "fmi3" / "PrnnAbc.fmu"


@pytest.mark.parametrize("command,sig", [
    (["demo", "--fmu", str(FMU), "--fmu3", str(FMU3)], signal.SIGINT),
    (["report", "--quick", "--fmu", str(FMU)], signal.SIGTERM),
])
def test_an_interrupt_says_so_and_leaves_nothing_behind(tmp_path, command, sig):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "out"
    out.mkdir()
    (out / "earlier.txt").write_text("the earlier output")
    env = dict(os.environ, TMPDIR=str(tmp))
    p = subprocess.Popen([str(MASTER), *command, "--out", str(out)], cwd=ROOT, env=env,
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    # Wait until it is under way: its output folder started, its FMU unpacked (the demo then
    # runs for about a second more, the report for minutes).
    deadline = time.monotonic() + 60
    while not any(tmp.iterdir()) and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.1)
    assert p.poll() is None, "the command ended before it was interrupted"
    p.send_signal(sig)
    _, stderr = p.communicate(timeout=60)
    assert p.returncode == 130, stderr
    assert "interrupted" in stderr, stderr
    assert list(tmp.iterdir()) == [], "temporary folders were left"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["out", "tmp"], \
        "an output folder under construction was left"
    assert [x.name for x in out.iterdir()] == ["earlier.txt"]
