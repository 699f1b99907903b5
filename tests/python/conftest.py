"""Shared fixtures: the packaged FMU, its model description and slaves with a capturing logger."""

import ctypes
import os
import pathlib
import shutil
import tempfile

import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]
FMU_PATH = pathlib.Path(os.environ.get("PRNN_ABC_FMU", ROOT / "target" / "fmu" / "PrnnAbc.fmu"))

_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p
_libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
_libc.free.argtypes = [ctypes.c_void_p]


@pytest.fixture(scope="session")
def fmu_path():
    assert FMU_PATH.is_file(), f"{FMU_PATH} is missing: run `cargo xtask fmu` first"
    return str(FMU_PATH)


@pytest.fixture(scope="session")
def md(fmu_path):
    return read_model_description(fmu_path)


@pytest.fixture(scope="session")
def vr(md):
    """Value reference by variable name."""
    return {v.name: v.valueReference for v in md.modelVariables}


@pytest.fixture(scope="session")
def unzipdir(fmu_path):
    d = tempfile.mkdtemp(prefix="prnnabc-")
    extract(fmu_path, d)
    yield d
    shutil.rmtree(d, ignore_errors=True)


class Logged:
    """A slave and the messages its FMU logged, as (status, category, message)."""

    def __init__(self, md, unzipdir, name, logging_on=False):
        self.messages = []

        def logger(env, instance, status, category, message):
            text = message.decode("utf-8", "replace").replace("%%", "%")
            self.messages.append((status, category.decode(), text))

        self._logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = self._logger
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        self.slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.slave.instantiate(callbacks=self.callbacks, loggingOn=logging_on)

    def errors(self):
        return [m for s, _, m in self.messages if s >= 3]


@pytest.fixture
def make_slave(md, unzipdir):
    made = []

    def make(name="inst", logging_on=False):
        s = Logged(md, unzipdir, f"{name}{len(made)}", logging_on)
        made.append(s)
        return s

    yield make
    for s in made:
        try:
            s.slave.freeInstance()
        except Exception:
            pass
