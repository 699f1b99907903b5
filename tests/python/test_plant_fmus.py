"""The plant FMUs CartPole and CartPoleRapier (FMI 2.0 and 3.0) with fmpy: the validator finds
nothing, simulate_fmu runs, CartPole equals an independent NumPy RK4 of eq. 1 of the paper,
CartPoleRapier agrees with CartPole as the plant-rapier README states, and PrnnAbc + CartPole
(and PrnnAbc + CartPoleRapier) coupled by fmpy's low-level API bring the pole upright."""

import pathlib
import shutil
import tempfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU = ROOT / "target" / "fmu"
PLANTS = ["CartPole", "CartPoleRapier"]
ALL = [FMU / f"{m}.fmu" for m in PLANTS] + [FMU / "fmi3" / f"{m}.fmu" for m in PLANTS]


@pytest.mark.parametrize("path", ALL, ids=lambda p: str(p.relative_to(FMU)))
def test_fmpy_validation_finds_nothing_and_simulate_fmu_runs(path):
    assert path.is_file(), f"{path} is missing: run `cargo xtask fmu` first"
    assert validate_fmu(str(path)) == []
    r = simulate_fmu(str(path), stop_time=0.5, output_interval=1e-3,
                     start_values={"x1_0": 0.1})
    assert r["x1"][0] == 0.1
    assert r["x1"][-1] > 0.15  # it falls


def test_fmi3_prnn_abc_validates_too_with_its_independent_time_variable():
    path = FMU / "fmi3" / "PrnnAbc.fmu"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert [v.name for v in md.modelVariables if v.causality == "independent"] == ["time"]


class Slave:
    """An FMI 2.0 slave of a packaged FMU, initialized with `start` values."""

    def __init__(self, path, start, name="s"):
        self.md = read_model_description(str(path))
        self.dir = tempfile.mkdtemp()
        extract(str(path), self.dir)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.s = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                           modelIdentifier=self.md.coSimulation.modelIdentifier,
                           instanceName=name)
        self.s.instantiate()
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        for k, v in start.items():
            if self.types[k] == "Real":
                self.s.setReal([self.vr[k]], [float(v)])
            else:
                self.s.setInteger([self.vr[k]], [int(v)])
        self.s.exitInitializationMode()

    def set(self, **values):
        self.s.setReal([self.vr[k] for k in values], list(values.values()))

    def get(self, *names):
        return self.s.getReal([self.vr[k] for k in names])

    def close(self):
        self.s.terminate()
        self.s.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def run_open_loop(path, start, force, steps, h=1e-3):
    """x1, x2, x2_dot, x, v at every communication point with u = force(t) held per step."""
    s = Slave(path, start)
    rows = []
    for k in range(steps):
        t = k * h
        s.set(u=force(t), d=0.0)
        rows.append(s.get("x1", "x2", "x2_dot", "x", "v"))
        s.s.doStep(t, h)
    rows.append(s.get("x1", "x2", "x2_dot", "x", "v"))
    s.close()
    return np.array(rows)


def eq1(x, u, g=9.8, mc=1.0, m=0.1, l=0.5, d=0.0):
    """Eq. 1 of the paper with docs/conventions.md's conventions: x1 from upright, counter-clockwise
    positive, u along +x on the cart, d entering x2'. State (x1, x2, x, v)."""
    x1, x2, _, v = x
    s, c = np.sin(x1), np.cos(x1)
    mt = mc + m
    den = l * (4.0 / 3.0 - m * c * c / mt)
    x2dot = (g * s - m * l * x2 * x2 * c * s / mt) / den + (c / mt) / den * u + d
    # The cart from the horizontal momentum (m_c + m) v - m l cos(x1) x2, whose rate is u (the
    # pole's centre of mass lies at x - l sin x1).
    a = (u + m * l * (x2dot * c - x2 * x2 * s)) / mt
    return np.array([x2, x2dot, v, a]), x2dot


def numpy_rk4(x0, force, steps, h=1e-3, substeps=4):
    x = np.array(x0, dtype=float)
    rows = []
    u_last = 0.0
    for k in range(steps + 1):
        rows.append([x[0], x[1], eq1(x, u_last)[1], x[2], x[3]])
        if k == steps:
            break
        u = force(k * h)
        dt = h / substeps
        for _ in range(substeps):
            f = lambda y: eq1(y, u)[0]
            k1 = f(x)
            k2 = f(x + dt / 2 * k1)
            k3 = f(x + dt / 2 * k2)
            k4 = f(x + dt * k3)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        u_last = u
    return np.array(rows)


@pytest.mark.parametrize("substeps", [4, 1])
@pytest.mark.parametrize("force", [lambda t: 0.0, lambda t: 2.0 * np.sin(5.0 * t)],
                         ids=["free-fall", "forced"])
def test_cart_pole_equals_an_independent_numpy_rk4_of_eq1(force, substeps):
    steps = 2000
    fmu = run_open_loop(FMU / "CartPole.fmu", {"x1_0": 0.1, "substeps": substeps}, force, steps)
    ref = numpy_rk4([0.1, 0.0, 0.0, 0.0], force, steps, substeps=substeps)
    # x2_dot is the model's x2' at the current state with the force of the last step.
    # Measured: 3e-14 at most (rounding). 1e-9 would not tell 4 substeps from 1 (4.9e-10 apart
    # in the forced case), so the bound is 1e-12, which 3 substeps against 4 already exceeds.
    assert np.max(np.abs(fmu - ref)) < 1e-12, np.max(np.abs(fmu - ref), axis=0)
    assert abs(fmu[-1, 0]) > 1.0  # the pole fell: the comparison covers large angles


def test_cart_pole_rapier_agrees_with_cart_pole_as_the_rapier_readme_states():
    # plant-rapier/README.md: 2 s of free fall from 0.1 rad at 1 ms with 4 substeps: 9.9e-4 rad
    # (the crate's tests pin at most 2e-3 rad); forced u = 2 sin 5t: 1.1e-3 rad.
    # The FMUs reproduce that table's default row (dt = 1 ms, 4 substeps).
    for force, readme in [(lambda t: 0.0, 9.855e-4), (lambda t: 2.0 * np.sin(5.0 * t), 1.135e-3)]:
        a = run_open_loop(FMU / "CartPole.fmu", {"x1_0": 0.1}, force, 2000)
        b = run_open_loop(FMU / "CartPoleRapier.fmu", {"x1_0": 0.1}, force, 2000)
        err = np.max(np.abs(a[:, 0] - b[:, 0]))
        assert err < 2e-3 and err == pytest.approx(readme, rel=1e-3), err


@pytest.mark.parametrize("plant_name", PLANTS)
def test_prnn_abc_and_a_plant_fmu_close_the_loop_in_python(plant_name):
    h = 1e-3
    plant = Slave(FMU / f"{plant_name}.fmu", {"x1_0": 0.2}, "plant")
    x1, x2, x2_dot = plant.get("x1", "x2", "x2_dot")
    ctrl = Slave(FMU / "PrnnAbc.fmu", {"u_min": -10.0, "u_max": 10.0, "x1": x1, "x2": x2},
                 "controller")
    us, angles = [], []
    for k in range(5000):
        t = k * h
        x1, x2, x2_dot = plant.get("x1", "x2", "x2_dot")
        ctrl.set(x1=x1, x2=x2, x2_dot=x2_dot)
        (u,) = ctrl.get("u")
        plant.set(u=u, d=0.0)
        us.append(u)
        angles.append(x1)
        ctrl.s.doStep(t, h)
        plant.s.doStep(t, h)
    plant.close()
    ctrl.close()
    assert max(abs(u) for u in us) <= 10.0
    assert abs(angles[-1]) < 1e-3 and max(abs(a) for a in angles[-1000:]) < 1e-3
