"""The SSP closed loops target/ssp/ClosedLoop-{CartPole,CartPoleRapier}.ssp in other people's tools
(fmpy.ssp, libcosim through libcosimpy, ecos through ecospy) against the master's own SSP run
(`prnn-cosim ssp`).

Coupling of each, and what the comparison expects:
- master (`prnn-cosim ssp`): Jacobi; the connections are exchanged in initialization mode and at
  every communication point t before every component steps from t. The controller's u has direct
  feedthrough from x1, x2, so u read at t comes from the inputs set at t - h: one step of delay on
  controller -> plant.
- libcosim (fixed-step algorithm): the same Jacobi scheme with the exchange in initialization, so
  its trajectory equals the master's to rounding (1e-12).
- ecos (ecospy): the same Jacobi scheme with the exchange in initialization; it applies one named
  parameter set of the SSD (both components' bindings are the set "regulation"), so its
  trajectory equals the master's to rounding.
- fmpy.ssp: Jacobi too, but no exchange before the first step: every connected input is 0 over the
  first step (the controller sees x1 = 0, the plant u = 0), and a row stamped t holds the values
  after the step from t, i.e. at t + h. That is the master's run with --no-initial-exchange, one
  row later: equal to rounding.
"""

import pathlib
import shutil
import subprocess
import zipfile

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SSP_DIR = ROOT / "target" / "ssp"
PLANTS = ["CartPole", "CartPoleRapier"]
MASTER = ROOT / "target" / "release" / "prnn-cosim"
STOP, STEP = 10.0, 1e-3
N = round(STOP / STEP)
# Same scheme, same FMUs: rounding only. The rapier plant run in another process differs from the
# master's by up to 1.5e-11 rad/s in x2 (measured, libcosim), the analytic plant not at all.
TOL = {"CartPole": 1e-12, "CartPoleRapier": 1e-9}
# The controller's u: the law and, since rls_mode = informed is the default, the informed
# estimator turn that 1.5e-11 rad/s into up to 1.25e-9 N (measured, libcosim, near t = 5.6 s
# where u is about 1e-9 N; the disturbance RLS, the default before, stayed below 1e-9 N).
TOL_U = {"CartPole": 1e-12, "CartPoleRapier": 1e-8}


def ssp_path(plant):
    p = SSP_DIR / f"ClosedLoop-{plant}.ssp"
    if not p.exists():
        pytest.skip(f"{p} missing: run cargo xtask fmu")
    return p


def master_run(plant, tmp_path_factory, *flags):
    out = tmp_path_factory.mktemp("master")
    subprocess.run([str(MASTER), "ssp", str(ssp_path(plant)), "--out", str(out), *flags],
                   check=True, capture_output=True)
    csv = out / f"ClosedLoop-{plant}.csv"
    data = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")
    return data


@pytest.fixture(scope="module", params=PLANTS)
def plant(request):
    return request.param


def test_master_brings_the_pole_upright(plant, tmp_path_factory):
    m = master_run(plant, tmp_path_factory)
    assert len(m) == N + 1
    assert m["plant.x1"][0] == 0.2
    # The parameter bindings reached the FMUs: x1_0 = 0.2 rad, |u| <= 10 N.
    assert np.max(np.abs(m["controller.u"])) <= 10.0
    assert np.max(np.abs(m["controller.u"])) > 5.0
    assert np.all(np.abs(m["plant.x1"][m["time"] >= 5.0]) < 0.01)


def test_fmpy_ssp_with_the_two_lines(plant, tmp_path_factory):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd, find_components, ParameterSet, Parameter
    ssp = str(ssp_path(plant))
    # The two lines of docs/ssp.md:
    bindings = ParameterSet(parameters=[Parameter(name=f"{c.name}.{p.name}", value=p.value) for c in find_components(read_ssd(ssp).system) for b in c.parameterBindings for s in b.parameterValues for p in s.parameters])
    result = simulate_ssp(ssp, stop_time=10.0, step_size=1e-3, parameter_set=bindings)

    m = master_run(plant, tmp_path_factory, "--no-initial-exchange")
    # fmpy's clock adds h to a float, so `time < stop` allows one step more than N.
    assert len(result) in (N, N + 1)
    for name in ["plant.x1", "plant.x2", "plant.x2_dot", "controller.u"]:
        # fmpy's row k holds the values at t_(k+1).
        tol = TOL_U if name == "controller.u" else TOL
        np.testing.assert_allclose(result[name][:N], m[name][1:], rtol=0, atol=tol[plant],
                                   err_msg=name)
    assert np.all(np.abs(result["plant.x1"][result["time"] >= 5.0]) < 0.01)


def test_libcosim(plant, tmp_path_factory):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.ERROR)
    # libcosimpy 0.0.6 reads an unpacked SSP folder; without an explicit step size its SSP
    # loader crashes, so the annotation's 1 ms is passed in ns.
    unpacked = tmp_path_factory.mktemp("libcosim") / plant
    with zipfile.ZipFile(ssp_path(plant)) as z:
        z.extractall(unpacked)
    ex = CosimExecution.from_ssp_file(str(unpacked), step_size=int(round(STEP * 1e9)))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    p = ex.slave_index_from_instance_name("plant")
    c = ex.slave_index_from_instance_name("controller")
    pv = {v.name.decode(): v.reference for v in ex.slave_variables(p)}
    cv = {v.name.decode(): v.reference for v in ex.slave_variables(c)}
    rows = []
    for _ in range(N):
        ex.step()
        rows.append([obs.last_real_values(p, [pv["x1"]])[0], obs.last_real_values(p, [pv["x2"]])[0],
                     obs.last_real_values(c, [cv["u"]])[0]])
    rows = np.array(rows)
    shutil.rmtree(unpacked)
    m = master_run(plant, tmp_path_factory)
    for i, name in enumerate(["plant.x1", "plant.x2", "controller.u"]):
        # Row k after the k-th step: the master's point t_(k+1).
        tol = TOL_U if name == "controller.u" else TOL
        np.testing.assert_allclose(rows[:, i], m[name][1:], rtol=0, atol=tol[plant], err_msg=name)
    assert np.all(np.abs(rows[N // 2:, 0]) < 0.01)


@pytest.mark.parametrize("fmu_dir", ["fmu", "fmu/fmi3"])
def test_master_with_the_plant_fmu_equals_the_built_in_plant(fmu_dir, tmp_path):
    """`run --plant-fmu CartPole.fmu` couples like the built-in loop (plant outputs at t to the
    controller, its u at t to the plant, then both step) and the FMU integrates with the same RK4
    substeps and parameters: the trajectories agree to 1e-12."""
    scenario = ROOT / "scenarios" / "adaptation.toml"
    cart_pole = ROOT / "target" / fmu_dir / "CartPole.fmu"
    controller = ROOT / "target" / "fmu" / "PrnnAbc.fmu"
    for flags in (["--plant", "analytic"], ["--plant-fmu", str(cart_pole)]):
        subprocess.run([str(MASTER), "run", str(scenario), "--fmu", str(controller), "--out",
                        str(tmp_path), *flags], check=True, capture_output=True)
    built_in = np.genfromtxt(tmp_path / "adaptation-analytic.csv", delimiter=",", names=True,
                             deletechars="")
    fmu = np.genfromtxt(tmp_path / "adaptation-fmu-CartPole.csv", delimiter=",", names=True,
                        deletechars="")
    assert len(fmu) == len(built_in) > 1000
    for name in ["plant.x1", "plant.x2", "plant.xc", "plant.vc", "u"]:
        np.testing.assert_allclose(fmu[name], built_in[name], rtol=0, atol=1e-12, err_msg=name)
    assert np.max(np.abs(fmu["plant.x1"])) > 0.01


def test_ecos(plant, tmp_path_factory):
    from ecospy import EcosSimulation
    m = master_run(plant, tmp_path_factory)
    x1, x2 = [], []
    with EcosSimulation(step_size=STEP, ssp_path=str(ssp_path(plant))) as sim:
        sim.init(parameter_set="regulation")
        for _ in range(N + 1):
            x1.append(sim.get_real("plant::x1"))
            x2.append(sim.get_real("plant::x2"))
            sim.step()
    assert x1[0] == 0.2, "the parameter set reached the plant"
    np.testing.assert_allclose(x1, m["plant.x1"], rtol=0, atol=TOL[plant])
    np.testing.assert_allclose(x2, m["plant.x2"], rtol=0, atol=TOL[plant])
    assert np.all(np.abs(np.array(x1)[m["time"] >= 5.0]) < 0.01)


def mutated_ssp(tmp_path, plant, replace):
    """A copy of the shipped SSP file with its SystemStructure.ssd edited by `replace`."""
    import zipfile
    src, dst = ssp_path(plant), tmp_path / f"Edited-{plant}.ssp"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                text = data.decode()
                edited = replace(text)
                assert edited != text
                data = edited.encode()
            zout.writestr(item, data)
    return dst


X2 = ('<ssd:Connection startElement="plant" startConnector="x2" endElement="controller" '
      'endConnector="x2"/>')


@pytest.mark.parametrize("edit, words", [
    # Two sources for one input.
    (lambda t: t.replace(X2, X2 + X2.replace('startConnector="x2"', 'startConnector="x1"')),
     ["controller.x2 <- plant.x2 and plant.x1", "one source"]),
    # A reversed connection: from the controller's input to the plant's output.
    (lambda t: t.replace(X2, '<ssd:Connection startElement="controller" startConnector="x1" '
                             'endElement="plant" endConnector="x2"/>'),
     ["connection plant.x2 <- controller.x1", "controller.x1 is an input, not an output"]),
    # A connector the FMU does not have.
    (lambda t: t.replace(X2, X2.replace('endConnector="x2"', 'endConnector="x9"')),
     ["connection controller.x9 <- plant.x2", "controller has no variable x9"]),
])
def test_a_broken_connection_is_refused_before_anything_runs(tmp_path, edit, words):
    ssp = mutated_ssp(tmp_path, "CartPole", edit)
    out = tmp_path / "out"
    r = subprocess.run([str(MASTER), "ssp", str(ssp), "--out", str(out)], capture_output=True,
                       text=True)
    assert r.returncode != 0
    message = r.stderr.strip()
    assert len(message.splitlines()) == 1, message
    for w in words:
        assert w in message, message
    assert not out.exists()


def test_a_connection_between_different_units_is_refused(tmp_path):
    """The plant inside the SSP file declares x1 in deg instead of rad (its UnitDefinitions get
    a deg unit, so the FMU itself stays valid): the master converts no units, so it refuses the
    connection controller.x1 <- plant.x1, naming both units, before anything runs. The shipped
    file, whose units agree, runs (the tests above)."""
    import io
    import re
    import zipfile
    src, dst = ssp_path("CartPole"), tmp_path / "Units-CartPole.ssp"

    def deg_plant(fmu_bytes):
        out = io.BytesIO()
        with zipfile.ZipFile(io.BytesIO(fmu_bytes)) as zin, \
                zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                data = zin.read(item.filename)
                if item.filename == "modelDescription.xml":
                    text = data.decode()
                    edited = re.sub(r'(<ScalarVariable name="x1"[^>]*>\s*<Real unit=")rad(")',
                                    r"\1deg\2", text)
                    edited = edited.replace("<UnitDefinitions>",
                                            '<UnitDefinitions>\n    <Unit name="deg"><BaseUnit rad="1" '
                                            'factor="0.017453292519943295"/></Unit>', 1)
                    assert edited.count('unit="deg"') == 1
                    data = edited.encode()
                zout.writestr(item, data)
        return out.getvalue()

    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/CartPole.fmu":
                data = deg_plant(data)
            zout.writestr(item, data)
    out = tmp_path / "out"
    r = subprocess.run([str(MASTER), "ssp", str(dst), "--out", str(out)], capture_output=True,
                       text=True)
    assert r.returncode != 0
    message = r.stderr.strip()
    assert len(message.splitlines()) == 1, message
    assert "connection controller.x1 <- plant.x1" in message, message
    assert "plant.x1 is in deg, controller.x1 in rad" in message, message
    assert not out.exists()
