"""Fixtures for the FMI 3.0 FMU (target/fmu/fmi3/PrnnAbc.fmu): its path, model description, value
references, an unpacked copy, slaves (fmpy FMU3Slave) with a capturing logger, and typed ctypes
access to the binary's functions for calls that fmpy cannot make (NULL arrays, stale handles).

The test modules import the fixtures by name (`from fmi3_support import ...`), so conftest.py
holds the FMI 2.0 ones only."""

import ctypes
import os
import pathlib
import shutil
import tempfile

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import (
    FMU3Slave,
    fmi3Boolean,
    fmi3Float64,
    fmi3FMUState,
    fmi3Instance,
    fmi3InstanceEnvironment,
    fmi3Int64,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
    fmi3Status,
    fmi3String,
    fmi3ValueReference,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU3_PATH = pathlib.Path(
    os.environ.get("PRNN_ABC_FMU3", ROOT / "target" / "fmu" / "fmi3" / "PrnnAbc.fmu"))
LIBRARY = "binaries/x86_64-linux/PrnnAbc.so"

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


@pytest.fixture(scope="session")
def fmu3_path():
    assert FMU3_PATH.is_file(), f"{FMU3_PATH} is missing: run `cargo xtask fmu` first"
    return str(FMU3_PATH)


@pytest.fixture(scope="session")
def md3(fmu3_path):
    return read_model_description(fmu3_path)


@pytest.fixture(scope="session")
def vr3(md3):
    """Value reference by variable name."""
    return {v.name: v.valueReference for v in md3.modelVariables}


@pytest.fixture(scope="session")
def unzipdir3(fmu3_path):
    d = tempfile.mkdtemp(prefix="prnnabc3-")
    extract(fmu3_path, d)
    yield d
    shutil.rmtree(d, ignore_errors=True)


def declare(lib):
    """Typed prototypes (fmi3FunctionTypes.h) of the functions the tests call through ctypes."""
    p = ctypes.POINTER
    vrs = p(fmi3ValueReference)
    protos = {
        "fmi3InstantiateCoSimulation": (fmi3Instance, [
            fmi3String, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean, fmi3Boolean,
            fmi3Boolean, vrs, ctypes.c_size_t, fmi3InstanceEnvironment, fmi3LogMessageCallback,
            fmi3IntermediateUpdateCallback]),
        "fmi3InstantiateModelExchange": (fmi3Instance, [
            fmi3String, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean,
            fmi3InstanceEnvironment, fmi3LogMessageCallback]),
        "fmi3InstantiateScheduledExecution": (fmi3Instance, [
            fmi3String, fmi3String, fmi3String, fmi3Boolean, fmi3Boolean,
            fmi3InstanceEnvironment, fmi3LogMessageCallback, ctypes.c_void_p, ctypes.c_void_p,
            ctypes.c_void_p]),
        "fmi3FreeInstance": (None, [fmi3Instance]),
        "fmi3GetFloat64": (fmi3Status, [fmi3Instance, vrs, ctypes.c_size_t, p(fmi3Float64),
                                        ctypes.c_size_t]),
        "fmi3SetFloat64": (fmi3Status, [fmi3Instance, vrs, ctypes.c_size_t, p(fmi3Float64),
                                        ctypes.c_size_t]),
        "fmi3GetInt64": (fmi3Status, [fmi3Instance, vrs, ctypes.c_size_t, p(fmi3Int64),
                                      ctypes.c_size_t]),
        "fmi3SetInt64": (fmi3Status, [fmi3Instance, vrs, ctypes.c_size_t, p(fmi3Int64),
                                      ctypes.c_size_t]),
        "fmi3DoStep": (fmi3Status, [fmi3Instance, fmi3Float64, fmi3Float64, fmi3Boolean,
                                    p(fmi3Boolean), p(fmi3Boolean), p(fmi3Boolean),
                                    p(fmi3Float64)]),
        "fmi3GetNumberOfVariableDependencies": (fmi3Status, [fmi3Instance, fmi3ValueReference,
                                                             p(ctypes.c_size_t)]),
        "fmi3GetVariableDependencies": (fmi3Status, [
            fmi3Instance, fmi3ValueReference, p(ctypes.c_size_t), p(fmi3ValueReference),
            p(ctypes.c_size_t), p(ctypes.c_int), ctypes.c_size_t]),
        "fmi3SetFMUState": (fmi3Status, [fmi3Instance, fmi3FMUState]),
        "fmi3GetFMUState": (fmi3Status, [fmi3Instance, p(fmi3FMUState)]),
        "fmi3EnterInitializationMode": (fmi3Status, [fmi3Instance, fmi3Boolean, fmi3Float64,
                                                     fmi3Float64, fmi3Boolean, fmi3Float64]),
        "fmi3ExitInitializationMode": (fmi3Status, [fmi3Instance]),
        "fmi3Terminate": (fmi3Status, [fmi3Instance]),
        "fmi3Reset": (fmi3Status, [fmi3Instance]),
        "fmi3SetDebugLogging": (fmi3Status, [fmi3Instance, fmi3Boolean, ctypes.c_size_t,
                                             p(fmi3String)]),
        "fmi3FreeFMUState": (fmi3Status, [fmi3Instance, p(fmi3FMUState)]),
    }
    for name, (restype, argtypes) in protos.items():
        f = getattr(lib, name)
        f.restype = restype
        f.argtypes = argtypes
    return lib


_libraries = {}


def library(unzipdir, identifier="PrnnAbc"):
    """The binary of model `identifier`, loaded once more under its own ctypes handle with typed
    prototypes, so that fmpy's function objects keep fmpy's prototypes (and the library stays
    loaded while fmpy frees its handles)."""
    path = os.path.join(unzipdir, "binaries", "x86_64-linux", f"{identifier}.so")
    if path not in _libraries:
        _libraries[path] = declare(ctypes.CDLL(path))
    return _libraries[path]


def f64(*values):
    return (fmi3Float64 * len(values))(*values)


def vrs(*refs):
    return (fmi3ValueReference * len(refs))(*refs)


class Logged3:
    """An FMI 3.0 slave and the messages its FMU logged, as (status, category, message)."""

    def __init__(self, md, unzipdir, name, logging_on=False, **instantiate_args):
        self.messages = []

        def log_message(env, status, category, message):
            self.messages.append((status, (category or b"").decode(),
                                  (message or b"").decode("utf-8", "replace")))

        self.log_message = log_message
        self.slave = FMU3Slave(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.lib = library(unzipdir, md.coSimulation.modelIdentifier)
        self.slave.instantiate(loggingOn=logging_on, logMessage=log_message, **instantiate_args)
        # The C callback fmpy made; kept for direct calls of the instantiate functions.
        self.callback = self.slave.logMessage

    @property
    def c(self):
        return self.slave.component

    def errors(self):
        return [m for s, _, m in self.messages if s >= ERROR]


@pytest.fixture
def make_slave3(md3, unzipdir3):
    made = []

    def make(name="inst", logging_on=False, **instantiate_args):
        s = Logged3(md3, unzipdir3, f"{name}{len(made)}", logging_on, **instantiate_args)
        made.append(s)
        return s

    yield make
    for s in made:
        try:
            s.slave.freeInstance()
        except Exception:
            pass


def initialize3(slave, start_time=0.0, stop_time=None, reals=None, enums=None):
    """Instantiated -> Initialization Mode (with the given start values) -> Step Mode."""
    slave.enterInitializationMode(startTime=start_time, stopTime=stop_time)
    if enums:
        slave.setInt64(list(enums), list(enums.values()))
    if reals:
        slave.setFloat64(list(reals), list(reals.values()))
    slave.exitInitializationMode()
