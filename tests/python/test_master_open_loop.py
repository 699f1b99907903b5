"""The co-simulation master (`xtask open-loop`) runs an FMU this project did not write: one
built here with pythonfmu, driven from a CSV file, against the values its equations give and
against fmpy driving the same FMU (continuous inputs interpolated, discrete ones held). FMUs of a
version or kind the master cannot run are refused with a one-line reason."""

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
            self.level = 0.0
            self.held = 0.0
            self.register_variable(Real("x", causality=Fmi2Causality.input))
            self.register_variable(Real("level", causality=Fmi2Causality.input,
                                        variability=Fmi2Variability.discrete))
            self.register_variable(Real("y", causality=Fmi2Causality.output))
            self.register_variable(Real("integral", causality=Fmi2Causality.output))
            self.register_variable(Real("held", causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.discrete))

        def do_step(self, current_time, step_size):
            self.integral += self.k * self.x * step_size
            self.y = self.k * self.x
            self.held = self.level
            return True
''')


def build_pythonfmu(tmp_path_factory, name, source):
    """Builds `name`.fmu from the pythonfmu slave class `source` in a fresh folder."""
    d = tmp_path_factory.mktemp(name)
    (d / f"{name}.py").write_text(source)
    exe = pathlib.Path(sys.executable).parent / "pythonfmu"
    subprocess.run([str(exe), "build", "-f", str(d / f"{name}.py"), "-d", str(d)], check=True,
                   capture_output=True)
    return d / f"{name}.fmu"


@pytest.fixture(scope="module")
def gain_fmu(tmp_path_factory):
    return build_pythonfmu(tmp_path_factory, "Gain", SLAVE)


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
    assert header == '"time","y","integral","held"'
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


def test_master_holds_discrete_inputs_and_interpolates_continuous_ones_as_fmpy_does(gain_fmu,
                                                                                  tmp_path):
    from fmpy import simulate_fmu
    inputs = tmp_path / "in.csv"
    inputs.write_text("time,x,level\n0,1,0\n1,3,10\n2,3,20\n")
    out = tmp_path / "out.csv"
    h = 0.1
    subprocess.run([str(XTASK), "open-loop", str(gain_fmu), "--input", str(inputs), "--output",
                    str(out), "--step-size", str(h), "--stop-time", "2"],
                   check=True, env=embedded_python_env(), capture_output=True)
    ours = np.loadtxt(out, delimiter=",", skiprows=1)
    # The discrete input steps at the rows (held, not ramped): 0 until t = 1, then 10.
    held = ours[:, 3]
    t = ours[:, 0]
    assert np.all(held[(t > 0) & (t <= 1.0 + 1e-9)] == 0.0)
    assert np.all(held[(t > 1.1 + 1e-9) & (t <= 2.0 + 1e-9)] == 10.0)
    # fmpy with the same input signal in the same process layout.
    signal = np.array([(0.0, 1.0, 0.0), (1.0, 3.0, 10.0), (2.0, 3.0, 20.0)],
                      dtype=[("time", np.float64), ("x", np.float64), ("level", np.float64)])
    code = (
        "import numpy as np, sys\n"
        "from fmpy import simulate_fmu\n"
        f"s = np.array({signal.tolist()!r}, dtype=[('time', 'f8'), ('x', 'f8'), ('level', 'f8')])\n"
        f"r = simulate_fmu({str(gain_fmu)!r}, stop_time=2.0, step_size={h}, output_interval={h}, input=s,"
        " output=['y', 'integral', 'held'])\n"
        "np.savetxt(sys.stdout, np.column_stack([r['time'], r['y'], r['integral'], r['held']]),"
        " delimiter=',')\n"
    )
    run = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                         env=embedded_python_env())
    theirs = np.loadtxt(run.stdout.splitlines(), delimiter=",")
    assert theirs.shape == ours.shape
    assert np.allclose(theirs, ours, rtol=1e-12, atol=1e-12), np.abs(theirs - ours).max(axis=0)


def fake_fmu(path, description):
    import zipfile
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", description)
    return path


@pytest.mark.parametrize("description, words", [
    ('<fmiModelDescription fmiVersion="1.0" modelName="Old" modelIdentifier="Old" guid="{x}" '
     'numberOfContinuousStates="0" numberOfEventIndicators="0"><ModelVariables/>'
     '</fmiModelDescription>', ["FMI 1.0 FMU", "runs FMI 2.0 and 3.0"]),
    ('<fmiModelDescription fmiVersion="2.0" modelName="Me" guid="{x}">'
     '<ModelExchange modelIdentifier="Me"/><ModelVariables/><ModelStructure/>'
     '</fmiModelDescription>', ["Model Exchange FMU", "Co-Simulation"]),
    ('<fmiModelDescription fmiVersion="3.0" modelName="Me3" instantiationToken="{x}">'
     '<ModelExchange modelIdentifier="Me3"/><ModelVariables/><ModelStructure/>'
     '</fmiModelDescription>', ["Model Exchange FMU", "Co-Simulation"]),
])
def test_master_refuses_an_fmu_it_cannot_run_in_one_line(tmp_path, description, words):
    fmu = fake_fmu(tmp_path / "x.fmu", description)
    inputs = tmp_path / "in.csv"
    inputs.write_text("time\n0\n")
    r = subprocess.run([str(XTASK), "open-loop", str(fmu), "--input", str(inputs), "--output",
                        str(tmp_path / "out.csv")], capture_output=True, text=True)
    assert r.returncode != 0
    message = r.stderr.strip()
    assert len(message.splitlines()) == 1, message
    for w in words:
        assert w in message, message
    assert "UnknownField" not in message and "XmlParse" not in message


FEEDTHROUGH = textwrap.dedent('''
    from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

    IN, OUT = Fmi2Causality.input, Fmi2Causality.output
    DISCRETE = Fmi2Variability.discrete


    class Feedthrough(Fmi2Slave):
        author = "prnn-abc tests"
        description = ("Every output equals its input at every instant (direct feedthrough of a "
                       "continuous Real, a discrete Real, an Integer and a Boolean), like the "
                       "Modelica Reference FMUs' Feedthrough")

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.c_in, self.d_in, self.i_in, self.b_in = 0.0, 0.0, 0, False
            self.register_variable(Real("c_in", causality=IN))
            self.register_variable(Real("d_in", causality=IN, variability=DISCRETE))
            self.register_variable(Integer("i_in", causality=IN, variability=DISCRETE))
            self.register_variable(Boolean("b_in", causality=IN, variability=DISCRETE))
            self.register_variable(Real("c_out", causality=OUT, getter=lambda: self.c_in))
            self.register_variable(Real("d_out", causality=OUT, variability=DISCRETE,
                                        getter=lambda: self.d_in))
            self.register_variable(Integer("i_out", causality=OUT, variability=DISCRETE,
                                           getter=lambda: self.i_in))
            self.register_variable(Boolean("b_out", causality=OUT, variability=DISCRETE,
                                           getter=lambda: self.b_in))

        def do_step(self, current_time, step_size):
            return True
''')

# Rows (time: continuous, discrete, integer, boolean), the discrete ones stepping at 1 s and 2 s.
FEED_ROWS = [(0.0, 0.0, 0.0, 0, 0), (1.0, 2.0, 3.0, 3, 1), (2.0, -1.0, 5.0, 5, 0)]
FEED_OUT = ["c_out", "d_out", "i_out", "b_out"]


@pytest.fixture(scope="module")
def feedthrough_fmu(tmp_path_factory):
    return build_pythonfmu(tmp_path_factory, "Feedthrough", FEEDTHROUGH)


def master_open_loop(fmu, rows_csv, tmp_path, *flags, env=None):
    out = tmp_path / "master.csv"
    subprocess.run([str(XTASK), "open-loop", str(fmu), "--input", str(rows_csv), "--output",
                    str(out), *flags], check=True, env=env, capture_output=True)
    with open(out) as f:
        header = [c.strip('"') for c in f.readline().strip().split(",")]
    return header, np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)


def fmpy_in_subprocess(fmu, rows, names, outputs, h, stop):
    """fmpy's simulate_fmu of a pythonfmu FMU, in a process with libpython preloaded."""
    dtype = [("time", "f8")] + [(n, "f8" if k < 2 else ("i4" if k == 2 else "?"))
                                for k, n in enumerate(names)]
    code = (
        "import numpy as np, sys\n"
        "from fmpy import simulate_fmu\n"
        f"s = np.array({rows!r}, dtype={dtype!r})\n"
        f"r = simulate_fmu({str(fmu)!r}, stop_time={stop}, step_size={h}, output_interval={h},"
        f" input=s, output={outputs!r})\n"
        "np.savetxt(sys.stdout, np.column_stack([r[n].astype(float) for n in r.dtype.names]),"
        " delimiter=',', fmt='%.17g')\n"
    )
    run = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                         env=embedded_python_env())
    return np.loadtxt(run.stdout.splitlines(), delimiter=",", ndmin=2)


def test_open_loop_records_direct_feedthrough_as_fmpy_does(feedthrough_fmu, tmp_path):
    """fmpy's order: the inputs of t are set, the step is taken, the outputs are recorded at
    t + h, where a feedthrough output still shows the input of t. The master's default order
    gives the same rows to the bit, for a continuous, a discrete Real, an Integer and a Boolean."""
    names = ["c_in", "d_in", "i_in", "b_in"]
    csv_path = tmp_path / "in.csv"
    csv_path.write_text("time," + ",".join(names) + "\n"
                        + "".join(",".join(map(str, r)) + "\n" for r in FEED_ROWS))
    h, stop = 0.1, 2.0
    header, ours = master_open_loop(feedthrough_fmu, csv_path, tmp_path, "--step-size", str(h),
                                    "--stop-time", str(stop), env=embedded_python_env())
    assert header == ["time"] + FEED_OUT
    theirs = fmpy_in_subprocess(feedthrough_fmu, FEED_ROWS, names, FEED_OUT, h, stop)
    assert theirs.shape == ours.shape == (21, 5)
    assert np.array_equal(theirs, ours), np.abs(theirs - ours).max(axis=0)
    # Independently of both importers: row n + 1 shows the inputs of t_n (row 0 those of t_0),
    # continuous ones interpolated, discrete ones held from the row at or before t_n.
    t = np.arange(21) * h
    applied = np.concatenate([[0.0], t[:-1]])
    assert np.allclose(ours[:, 0], t, rtol=0, atol=1e-12)
    assert np.allclose(ours[:, 1], np.interp(applied, [0, 1, 2], [0, 2, -1]), rtol=0, atol=1e-12)
    held = lambda col: np.array([[r[col] for r in FEED_ROWS if r[0] <= a + 1e-9][-1]
                                 for a in applied])
    for j, col in enumerate([2, 3, 4]):
        assert np.array_equal(ours[:, 2 + j], held(col)), FEED_OUT[1 + j]
    # At t = 1.0 the discrete outputs still show 0; they switch to 3 in the row of 1.1.
    k = 10
    assert ours[k, 2] == 0.0 and ours[k + 1, 2] == 3.0


def test_sampled_recording_pairs_each_row_with_the_inputs_of_its_own_time(feedthrough_fmu,
                                                                          tmp_path):
    names = ["c_in", "d_in", "i_in", "b_in"]
    csv_path = tmp_path / "in.csv"
    csv_path.write_text("time," + ",".join(names) + "\n"
                        + "".join(",".join(map(str, r)) + "\n" for r in FEED_ROWS))
    _, ours = master_open_loop(feedthrough_fmu, csv_path, tmp_path, "--step-size", "0.1",
                               "--stop-time", "2", "--recording", "sampled",
                               env=embedded_python_env())
    t = ours[:, 0]
    assert len(t) == 21
    assert np.allclose(ours[:, 1], np.interp(t, [0, 1, 2], [0, 2, -1]), rtol=0, atol=1e-12)
    assert ours[10, 2] == 3.0 and ours[9, 2] == 0.0 and ours[20, 2] == 5.0


@pytest.mark.parametrize("version", ["fmi2", "fmi3"])
def test_open_loop_of_the_controller_agrees_with_fmpy_in_both_versions(version, tmp_path):
    """PrnnAbc feeds its continuous inputs through to u: the master's open loop of its
    FMI-LS-REF input equals fmpy's run of the same file, every output to the bit."""
    import zipfile
    from fmpy import simulate_fmu
    from fmpy.util import read_csv
    fmu = ROOT / "target" / "fmu" / ("PrnnAbc.fmu" if version == "fmi2" else "fmi3/PrnnAbc.fmu")
    with zipfile.ZipFile(fmu) as z:
        inp = z.extract("extra/org.fmi-standard.fmi-ls-ref/PrnnAbc_in.csv", tmp_path)
    header, ours = master_open_loop(fmu, inp, tmp_path, "--step-size", "0.001",
                                    "--stop-time", "1")
    theirs = simulate_fmu(str(fmu), input=read_csv(inp), output=header[1:], step_size=1e-3,
                          output_interval=1e-3, stop_time=1.0)
    assert len(theirs) == len(ours) == 1001
    for j, name in enumerate(header):
        assert np.array_equal(np.asarray(theirs[name], float), ours[:, j]), name
