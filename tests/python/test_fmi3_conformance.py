"""FMI 3.0 rules that FMI 2.0 does not have, and messages that name the function called:
exactly one independent variable (FMI 3.0, causality "independent"; for Co-Simulation its value
is the time reached), which fmpy's validator requires, so that read_model_description and
simulate_fmu accept the FMU with their default validation; and "Illegal call sequence" and
rejected values naming the getter or setter that was called (fmi3GetFloat64, fmi3SetInt64, ...),
as the FMI 2.0 FMU names fmi2DoStep."""

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu

from fmi3_support import *  # noqa: F401,F403  (the fixtures)
from fmi3_support import initialize3


def test_fmpy_validation_finds_no_problems(fmu3_path):
    assert validate_fmu(fmu3_path) == []


def test_model_description_reads_with_validation(fmu3_path):
    md = read_model_description(fmu3_path)
    assert md.fmiVersion == "3.0"


def test_simulate_fmu_runs_with_its_default_validation(fmu3_path):
    signal = np.array([(0.0, 0.1), (1.0, 0.1)], dtype=[("time", float), ("x1", float)])
    result = simulate_fmu(fmu3_path, stop_time=0.1, output_interval=0.01, input=signal,
                          start_values={"rls_mode": 0}, output=["S1"])
    assert np.all(result["S1"] == 0.1)


def test_the_independent_variable_exists_and_reads_the_fmus_time(make_slave3, md3):
    independent = [v for v in md3.modelVariables if v.causality == "independent"]
    assert len(independent) == 1
    (time,) = independent
    assert time.type == "Float64" and time.variability == "continuous"
    s = make_slave3().slave
    initialize3(s, start_time=0.5)
    assert s.getFloat64([time.valueReference]) == [0.5]
    s.doStep(0.5, 1e-3)
    assert s.getFloat64([time.valueReference]) == [0.5 + 1e-3]


@pytest.mark.parametrize("call, name", [
    (lambda s, vr: s.setFloat64([vr["x1"]], [0.1]), "fmi3SetFloat64"),
    (lambda s, vr: s.setInt64([vr["rls_mode"]], [0]), "fmi3SetInt64"),
])
def test_an_illegal_call_names_the_function_that_was_called(make_slave3, vr3, call, name):
    logged = make_slave3()
    initialize3(logged.slave)
    logged.slave.terminate()
    with pytest.raises(FMICallException):
        call(logged.slave, vr3)
    assert f"Illegal call sequence: {name} is not allowed in state Terminated" in \
        logged.errors()[-1]


def test_a_rejected_value_names_the_setter_that_was_called(make_slave3, vr3):
    logged = make_slave3()
    initialize3(logged.slave)
    with pytest.raises(FMICallException):
        logged.slave.setFloat64([vr3["x1"]], [float("nan")])
    assert logged.errors()[-1].startswith("fmi3SetFloat64: x1 = NaN rejected"), \
        logged.errors()[-1]
