"""The co-simulation master (`xtask open-loop`) runs an FMU this project did not write: one
built here with pythonfmu, driven from a CSV file, against the values its equations give."""

import csv
import os
import pathlib
import subprocess
import sys
import sysconfig
import textwrap

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
XTASK = ROOT / "target" / "release" / "xtask"

SLAVE = textwrap.dedent('''
    from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


    class Gain(Fmi2Slave):
        author = "prnn-abc tests"
        description = "y = k x at the end of each step; integral accumulates k x h"

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.k = 2.0
            self.x = 0.0
            self.y = 0.0
            self.integral = 0.0
            self.register_variable(Real("k", causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
            self.register_variable(Real("x", causality=Fmi2Causality.input))
            self.register_variable(Real("y", causality=Fmi2Causality.output))
            self.register_variable(Real("integral", causality=Fmi2Causality.output))

        def do_step(self, current_time, step_size):
            self.integral += self.k * self.x * step_size
            self.y = self.k * self.x
            return True
''')


@pytest.fixture(scope="module")
def gain_fmu(tmp_path_factory):
    d = tmp_path_factory.mktemp("pythonfmu")
    (d / "Gain.py").write_text(SLAVE)
    exe = pathlib.Path(sys.executable).parent / "pythonfmu"
    subprocess.run([str(exe), "build", "-f", str(d / "Gain.py"), "-d", str(d)], check=True,
                   capture_output=True)
    return d / "Gain.fmu"


def embedded_python_env():
    """pythonfmu's binary expects libpython in the process and its package on the path."""
    env = dict(os.environ)
    lib = os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY"))
    env["LD_PRELOAD"] = lib
    env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
    return env


def test_master_runs_a_pythonfmu_fmu_from_a_csv_file(gain_fmu, tmp_path):
    assert XTASK.is_file(), "build the tools first (cargo xtask fmu builds them)"
    inputs = tmp_path / "in.csv"
    inputs.write_text("time,x\n0,1\n1,3\n2,3\n")
    out = tmp_path / "out.csv"
    h, k = 0.1, 3.0
    subprocess.run([str(XTASK), "open-loop", str(gain_fmu), "--input", str(inputs), "--output",
                    str(out), "--step-size", str(h), "--stop-time", "2", "--start", f"k={k}"],
                   check=True, env=embedded_python_env(), capture_output=True)
    with open(out) as f:
        header = f.readline().strip()
    assert header == '"time","y","integral"'
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    t = data[:, 0]
    assert len(t) == 21 and np.allclose(t, np.arange(21) * h)
    # Inputs are interpolated linearly and held over each step: x(t) = 1 + 2t up to 1 s, then 3.
    x = np.interp(t, [0, 1, 2], [1, 3, 3])
    y_expected = np.concatenate([[0.0], k * x[:-1]])
    integral_expected = np.concatenate([[0.0], np.cumsum(k * x[:-1] * h)])
    assert np.allclose(data[:, 1], y_expected, rtol=1e-12, atol=1e-12)
    assert np.allclose(data[:, 2], integral_expected, rtol=1e-12, atol=1e-12)


def test_master_names_an_unknown_input_column(gain_fmu, tmp_path):
    inputs = tmp_path / "in.csv"
    inputs.write_text("time,z\n0,1\n1,3\n")
    r = subprocess.run([str(XTASK), "open-loop", str(gain_fmu), "--input", str(inputs),
                        "--output", str(tmp_path / "out.csv")], env=embedded_python_env(),
                       capture_output=True, text=True)
    assert r.returncode != 0
    assert "z" in r.stderr
