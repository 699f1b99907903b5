"""FMI 3.0's call sequence, cell by cell, for the three FMUs (target/fmu/fmi3/*.fmu): every
function the FMUs provide is called in every state an importer can bring a Co-Simulation
instance to (Instantiated, Initialization Mode, Step Mode, Terminated), and the FMU refuses it
with "Illegal call sequence" exactly where the state descriptions of FMI 3.0.2 (2.3 common
states, 4.2 Co-Simulation) do not list it. The table below is transcribed from the standard,
not from the FMU's sources.

Cells that differ from FMI 2.0 (FMI 2.0.4, table of section 4.2.4), for the same functions:
- Getters in Instantiated: allowed in 3.0 (they return start values, 2.3.2), not in 2.0.
- Terminate: 3.0 allows it in the super state Initialized (here Step Mode); 2.0 in
  stepComplete, stepFailed and stepCanceled.
- After a call that returns an error: 2.0 has a state Error (getters, FMU states, reset and free
  remain); 3.0 has none, the instance is in Terminated (2.3.1). These FMUs leave the instance
  where it was after a rejected call in both versions (a rejected call changes nothing), and
  only an internal error moves it: to Error in 2.0, to Terminated in 3.0.
- fmi3GetNumberOfVariableDependencies and fmi3GetVariableDependencies have no 2.0 counterpart;
  fmi2SetupExperiment has no 3.0 counterpart (its arguments moved to EnterInitializationMode).
- In Step Mode, 3.0 forbids the importer a getter after a setter without a step in between
  (4.2.1); the FMUs answer such a getter all the same, with the outputs of the new knowns.
"""

import ctypes
import shutil
import tempfile

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import fmi3Float64, fmi3FMUState

from conftest import FMU_PATH
from fmi3_support import ERROR, OK, Logged3

MODELS = ["PrnnAbc", "CartPole", "CartPoleRapier"]
STATES = ["Instantiated", "InitializationMode", "StepMode", "Terminated"]

# The standard's cells: the states in which each function may be called.
ALL = set(STATES)
ALLOWED = {
    "fmi3GetFloat64": ALL,
    "fmi3GetInt64": ALL,
    "fmi3SetFloat64": {"Instantiated", "InitializationMode", "StepMode"},
    "fmi3EnterInitializationMode": {"Instantiated"},
    "fmi3ExitInitializationMode": {"InitializationMode"},
    "fmi3DoStep": {"StepMode"},
    "fmi3Terminate": {"StepMode"},
    "fmi3GetNumberOfVariableDependencies": {"Instantiated", "InitializationMode", "StepMode"},
    "fmi3GetFMUState": ALL,
    "fmi3SetDebugLogging": ALL,
    "fmi3Reset": ALL,
}


class Fmu3:
    def __init__(self, model):
        self.path = str(FMU_PATH.parent / "fmi3" / f"{model}.fmu")
        self.md = read_model_description(self.path)
        self.dir = tempfile.mkdtemp(prefix=f"{model}-")
        extract(self.path, self.dir)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.vars = {v.name: v for v in self.md.modelVariables}


@pytest.fixture(scope="module", params=MODELS)
def fmu3(request):
    f = Fmu3(request.param)
    yield f
    shutil.rmtree(f.dir, ignore_errors=True)


def instance_in(fmu3, state):
    logged = Logged3(fmu3.md, fmu3.dir, f"table-{state}")
    s = logged.slave
    if state != "Instantiated":
        s.enterInitializationMode(startTime=0.0)
    if state in ("StepMode", "Terminated"):
        s.exitInitializationMode()
    if state == "Terminated":
        s.terminate()
    return logged


def a_real_input(fmu3):
    return next(v for v in fmu3.md.modelVariables
                if v.causality == "input" and v.type == "Float64")


def an_enumeration(fmu3):
    """An enumeration parameter (PrnnAbc's, the rapier plant's), else None (CartPole)."""
    return next((v for v in fmu3.md.modelVariables if v.type == "Enumeration"), None)


def call(fmu3, logged, name):
    lib, c = logged.lib, logged.c
    x = a_real_input(fmu3)
    m = ctypes.c_double(0.1)
    if name == "fmi3GetFloat64":
        v = next(v for v in fmu3.md.modelVariables if v.causality == "parameter")
        return lib.fmi3GetFloat64(c, (ctypes.c_uint * 1)(v.valueReference), 1,
                                  (fmi3Float64 * 1)(), 1)
    if name == "fmi3GetInt64":
        e = an_enumeration(fmu3)
        if e is None:
            return None
        return lib.fmi3GetInt64(c, (ctypes.c_uint * 1)(e.valueReference), 1,
                                (ctypes.c_int64 * 1)(), 1)
    if name == "fmi3SetFloat64":
        return lib.fmi3SetFloat64(c, (ctypes.c_uint * 1)(x.valueReference), 1,
                                  (fmi3Float64 * 1)(m.value), 1)
    if name == "fmi3EnterInitializationMode":
        return lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0)
    if name == "fmi3ExitInitializationMode":
        return lib.fmi3ExitInitializationMode(c)
    if name == "fmi3DoStep":
        b = [ctypes.c_bool() for _ in range(3)]
        t = ctypes.c_double()
        return lib.fmi3DoStep(c, 0.0, 1e-3, True, *(ctypes.byref(v) for v in b),
                              ctypes.byref(t))
    if name == "fmi3Terminate":
        return lib.fmi3Terminate(c)
    if name == "fmi3GetNumberOfVariableDependencies":
        y = next(v for v in fmu3.md.modelVariables if v.causality == "output")
        n = ctypes.c_size_t()
        return lib.fmi3GetNumberOfVariableDependencies(c, y.valueReference, ctypes.byref(n))
    if name == "fmi3GetFMUState":
        st = fmi3FMUState()
        status = lib.fmi3GetFMUState(c, ctypes.byref(st))
        if status == OK:
            assert lib.fmi3FreeFMUState(c, ctypes.byref(st)) == OK
        return status
    if name == "fmi3SetDebugLogging":
        return lib.fmi3SetDebugLogging(c, False, 0, None)
    if name == "fmi3Reset":
        return lib.fmi3Reset(c)
    raise AssertionError(name)


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("function", sorted(ALLOWED))
def test_each_cell_of_the_call_sequence_table_is_the_standards(fmu3, function, state):
    logged = instance_in(fmu3, state)
    try:
        status = call(fmu3, logged, function)
        if status is None:
            pytest.skip("the model has no enumeration")
        illegal = [m for m in logged.errors() if "Illegal call sequence" in m]
        if state in ALLOWED[function]:
            assert status == OK and not illegal, (status, logged.errors())
        else:
            assert status == ERROR, status
            assert illegal and function in illegal[-1] and state in illegal[-1], logged.errors()
    finally:
        logged.slave.freeInstance()


def test_getters_in_instantiated_return_start_values_and_values_set_since(fmu3):
    """Every input and parameter reads its start value from the modelDescription.xml before
    initialization, and a value set there reads back; outputs and time have no value yet and
    are refused with a message that names them."""
    logged = Logged3(fmu3.md, fmu3.dir, "starts")
    s = logged.slave
    try:
        for v in fmu3.md.modelVariables:
            if v.causality not in ("input", "parameter"):
                continue
            start = float(v.start)
            get = {"Float64": s.getFloat64, "Int32": s.getInt32}.get(v.type, s.getInt64)
            got = get([v.valueReference])[0]
            assert got == start, v.name
        x = a_real_input(fmu3)
        s.setFloat64([x.valueReference], [0.125])
        assert s.getFloat64([x.valueReference]) == [0.125]
        e = an_enumeration(fmu3)
        if e is not None:
            items = [int(i.value) for i in e.declaredType.items]
            other = next(i for i in items if i != int(e.start))
            s.setInt64([e.valueReference], [other])
            assert s.getInt64([e.valueReference]) == [other]
        refused = [v for v in fmu3.md.modelVariables
                   if v.causality in ("output", "independent") and v.type == "Float64"]
        assert refused
        for v in refused:
            n = len(logged.errors())
            status = logged.lib.fmi3GetFloat64(logged.c, (ctypes.c_uint * 1)(v.valueReference),
                                               1, (fmi3Float64 * 1)(), 1)
            assert status == ERROR, v.name
            assert v.name in logged.errors()[n] and "Initialization Mode" in logged.errors()[n]
        # The values set in Instantiated are the ones initialization starts from.
        s.enterInitializationMode(startTime=0.0)
        assert s.getFloat64([x.valueReference]) == [0.125]
    finally:
        s.freeInstance()
