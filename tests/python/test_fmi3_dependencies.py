"""FMI 3.0's output dependencies, found by perturbation the way an importer would see them, for
the three FMUs (target/fmu/fmi3/*.fmu).

FMI 3.0 (2.4.8, ModelStructure) counts inputs and parameters among the knowns at a
communication point, and a known that an output does not list means a partial derivative that
is identically zero. So at several communication points each input and each tunable parameter
is moved and put back, and every output that moves must list it (ModelStructure/Output and
fmi3GetVariableDependencies); and every input or tunable parameter an output lists must move
it at one of the points at least (nothing is declared that is not there). Fixed parameters
cannot move between steps: the one the law reads directly (g) is moved between two instances
whose hidden state is equal at the first communication point."""

import shutil
import tempfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave
from lxml import etree
import zipfile

from conftest import FMU_PATH

MODELS = ["PrnnAbc", "CartPole", "CartPoleRapier"]


class Fmu3:
    def __init__(self, model):
        self.model = model
        self.path = str(FMU_PATH.parent / "fmi3" / f"{model}.fmu")
        self.md = read_model_description(self.path)
        self.dir = tempfile.mkdtemp(prefix=f"{model}-deps-")
        extract(self.path, self.dir)
        self.by_name = {v.name: v for v in self.md.modelVariables}
        self.by_vr = {v.valueReference: v for v in self.md.modelVariables}
        with zipfile.ZipFile(self.path) as z:
            doc = etree.fromstring(z.read("modelDescription.xml"))
        self.structure = doc.find("ModelStructure")

    def declared(self, tag):
        """{output name: [known names]} of ModelStructure elements `tag`."""
        out = {}
        for e in self.structure:
            if e.tag == tag:
                deps = (e.get("dependencies") or "").split()
                out[self.by_vr[int(e.get("valueReference"))].name] = \
                    [self.by_vr[int(d)].name for d in deps]
        return out

    def slave(self, name):
        s = FMU3Slave(guid=self.md.guid, unzipDirectory=self.dir,
                      modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        s.instantiate()
        return s


@pytest.fixture(scope="module", params=MODELS)
def fmu3(request):
    f = Fmu3(request.param)
    yield f
    shutil.rmtree(f.dir, ignore_errors=True)


def real_outputs(f):
    return [v for v in f.md.modelVariables if v.causality == "output" and v.type == "Float64"]


def perturbable(f):
    """Every Float64 input and tunable parameter."""
    return [v for v in f.md.modelVariables if v.type == "Float64" and
            (v.causality == "input" or (v.causality == "parameter" and v.variability == "tunable"))]


def moved_value(v, value):
    """A nearby legal value: 5 % towards zero for a parameter (which keeps u_min < u_max), a
    small step for an input."""
    if v.causality == "input":
        return value + 0.01 * (1.0 + abs(value))
    new = 0.95 * value if value != 0.0 else 0.05
    lo = float(v.min) if v.min is not None else -np.inf
    hi = float(v.max) if v.max is not None else np.inf
    return new if lo <= new <= hi else 1.05 * value


# Communication points to probe: the inputs at each (name: value); for the controller the force
# saturates at u_max, at u_min, and stays inside the bound.
PROBES = {
    "PrnnAbc": [{"x1": 0.6, "x2": 0.5, "x1d": 0.1, "x1d_dot": 0.2, "x1d_ddot": 0.3},
                {"x1": -0.6, "x2": -0.5, "x1d": -0.1, "x1d_dot": 0.1, "x1d_ddot": -0.2},
                {"x1": 0.01, "x2": -0.02, "x1d": 0.005, "x1d_dot": 0.01, "x1d_ddot": 0.02}],
    "CartPole": [{"u": 3.0, "d": 0.5}, {"u": -2.0, "d": 0.0}],
    "CartPoleRapier": [{"u": 3.0, "d": 0.5}, {"u": -2.0, "d": 0.0}],
}


def test_every_known_that_moves_an_output_between_steps_is_declared(fmu3):
    outputs = real_outputs(fmu3)
    knowns = perturbable(fmu3)
    xml = fmu3.declared("Output")
    out_vrs = [v.valueReference for v in outputs]
    moved = {(y.name, k.name): False for y in outputs for k in knowns}
    # Each probe in an instance of its own, one step after initialization at its inputs (a
    # jump of the inputs between probes would be an acceleration the estimator learns from).
    for probe in PROBES[fmu3.model]:
        s = fmu3.slave("perturbation")
        try:
            vrs = [fmu3.by_name[n].valueReference for n in probe]
            s.enterInitializationMode(startTime=0.0)
            s.setFloat64(vrs, list(probe.values()))
            s.exitInitializationMode()
            s.setFloat64(vrs, list(probe.values()))
            s.doStep(0.0, 1e-3)
            for k in knowns:
                (value,) = s.getFloat64([k.valueReference])
                y0 = s.getFloat64(out_vrs)
                s.setFloat64([k.valueReference], [moved_value(k, value)])
                y1 = s.getFloat64(out_vrs)
                s.setFloat64([k.valueReference], [value])
                assert s.getFloat64(out_vrs) == y0, k.name
                for y, a, b in zip(outputs, y0, y1):
                    if a != b:
                        moved[(y.name, k.name)] = True
        finally:
            s.freeInstance()
    undeclared = sorted(f"{y} on {k}" for (y, k), m in moved.items() if m and k not in xml[y])
    assert not undeclared, undeclared
    # Nothing declared that cannot be seen: every listed input and tunable parameter moves its
    # output at one of the probes.
    names = {k.name for k in knowns}
    unseen = sorted(f"{y} on {k}" for y, deps in xml.items() for k in deps
                    if k in names and not moved[(y, k)])
    assert not unseen, unseen


def test_the_controllers_tunable_parameters_move_the_outputs_the_issue_found():
    """The cases that showed the short lists: c1 moves u, u_prnn, u_qp, S2 and V; c2, T and R
    move u, u_prnn and u_qp; the bounds move u and u_qp (not the raw network output)."""
    xml = Fmu3("PrnnAbc").declared("Output")
    for y in ["u", "u_prnn", "u_qp", "S2", "V"]:
        assert "c1" in xml[y], y
    for p in ["c2", "T", "R"]:
        for y in ["u", "u_prnn", "u_qp"]:
            assert p in xml[y], (y, p)
    for p in ["u_min", "u_max"]:
        assert p in xml["u"] and p in xml["u_qp"] and p not in xml["u_prnn"]
    assert "x2_dot" not in xml["u"]


def test_a_fixed_parameter_an_output_lists_moves_it_at_equal_hidden_state():
    f = Fmu3("PrnnAbc")
    xml = f.declared("Output")
    fixed = sorted({k for deps in xml.values() for k in deps
                    if f.by_name[k].causality == "parameter"
                    and f.by_name[k].variability == "fixed"})
    assert fixed == ["g"]
    outputs = real_outputs(f)
    out_vrs = [v.valueReference for v in outputs]
    inputs = {"x1": 0.1, "x2": 0.2}
    first = []
    for g in (9.81, 9.5):
        s = f.slave(f"g{g}")
        try:
            s.enterInitializationMode(startTime=0.0)
            # phi = 0 at the start, whatever g: the hidden state is the same in both instances.
            s.setInt64([f.by_name["phi_start"].valueReference], [0])
            s.setFloat64([f.by_name["g"].valueReference], [g])
            s.setFloat64([f.by_name[n].valueReference for n in inputs], list(inputs.values()))
            s.exitInitializationMode()
            first.append(s.getFloat64(out_vrs))
        finally:
            s.freeInstance()
    for y, a, b in zip(outputs, *first):
        assert (a != b) == ("g" in xml[y.name]), y.name


def test_the_dependency_functions_answer_what_the_xml_declares_before_and_after_init(fmu3):
    """Before fmi3ExitInitializationMode the initial dependencies (InitialUnknown: every input
    and parameter), afterwards the dependencies at a communication point (Output), all of kind
    fmi3Dependent on whole scalars."""
    import ctypes
    from fmi3_support import OK, Logged3
    outputs = fmu3.declared("Output")
    initial = fmu3.declared("InitialUnknown")
    knowns = sorted((v for v in fmu3.md.modelVariables
                     if v.causality in ("input", "parameter")), key=lambda v: v.valueReference)
    assert set(initial) == set(outputs)
    for y, deps in initial.items():
        assert deps == [v.name for v in knowns], y
    logged = Logged3(fmu3.md, fmu3.dir, "dependency-functions")
    lib, c = logged.lib, logged.c

    def answer(name):
        vr = fmu3.by_name[name].valueReference
        n = ctypes.c_size_t()
        assert lib.fmi3GetNumberOfVariableDependencies(c, vr, ctypes.byref(n)) == OK
        k = max(n.value, 1)
        e1, ind = (ctypes.c_size_t * k)(), (ctypes.c_uint * k)()
        e2, kinds = (ctypes.c_size_t * k)(), (ctypes.c_int * k)()
        assert lib.fmi3GetVariableDependencies(c, vr, e1, ind, e2, kinds, n.value) == OK
        assert list(e1[:n.value]) == list(e2[:n.value]) == [0] * n.value
        assert list(kinds[:n.value]) == [5] * n.value  # fmi3Dependent
        return [fmu3.by_vr[i].name for i in ind[:n.value]]

    try:
        for y, deps in initial.items():
            assert answer(y) == deps, y
        logged.slave.enterInitializationMode(startTime=0.0)
        for y, deps in initial.items():
            assert answer(y) == deps, y
        logged.slave.exitInitializationMode()
        for y, deps in outputs.items():
            assert answer(y) == deps, y
    finally:
        logged.slave.freeInstance()
