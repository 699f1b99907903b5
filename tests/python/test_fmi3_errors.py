"""Every bad call of docs/robustness.md's table, translated to FMI 3.0: fmi3Error (or NULL from
an instantiate function) with a message through the fmi3LogMessageCallback, nothing changed, no
crash of the host process."""

import ctypes
import math

import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

from conftest import Logged
from fmi3_support import *  # noqa: F401,F403  (the fixtures)
from fmi3_support import ERROR, OK, f64, initialize3, vrs

c_bool = ctypes.c_bool
c_size = ctypes.c_size_t


def initialized(make_slave3, vr3, **kw):
    logged = make_slave3(**kw)
    initialize3(logged.slave, reals={vr3["x1"]: 0.1})
    return logged


def expect_error(logged, call, *words):
    """`call` raises fmpy's FMICallException with fmi3Error and logs a new error message holding
    every word; returns the message."""
    n = len(logged.messages)
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == ERROR
    return new_error(logged, n, *words)


def new_error(logged, n, *words):
    new = [m for s, _, m in logged.messages[n:] if s == ERROR]
    assert new, "no error message was logged"
    for w in words:
        assert w in new[-1], new[-1]
    return new[-1]


def expect_status(logged, status, *words):
    """For direct ctypes calls: `status` (already returned) is fmi3Error with a new message."""
    def check(n):
        assert status() == ERROR
        return new_error(logged, n, *words)
    return check(len(logged.messages))


def instantiate(logged, md3, name=b"direct", token=None, event_mode_used=False,
                early_return_allowed=False, resource_path=None, log=True, n_required=0):
    lib = logged.lib
    return lib.fmi3InstantiateCoSimulation(
        name, (token or md3.guid).encode(), resource_path, False, False, event_mode_used,
        early_return_allowed, None, n_required, None,
        logged.callback if log else fmi3LogMessageCallback(), fmi3IntermediateUpdateCallback())


def do_step(lib, c, t, h):
    flags = [c_bool(True), c_bool(True), c_bool(True)]
    last = ctypes.c_double(-1.0)
    status = lib.fmi3DoStep(c, t, h, True, *[ctypes.byref(f) for f in flags], ctypes.byref(last))
    return status, [f.value for f in flags], last.value


# --- call sequence -----------------------------------------------------------------------------

def test_do_step_before_initialization_is_an_illegal_call(make_slave3):
    logged = make_slave3()
    msg = expect_error(logged, lambda: logged.slave.doStep(0.0, 1e-3), "Illegal call sequence",
                       "fmi3DoStep", "not allowed in state Instantiated")
    assert msg


@pytest.mark.parametrize("case", ["step_in_instantiated", "exit_in_instantiated",
                                  "enter_twice", "terminate_in_init", "step_after_terminate",
                                  "set_after_terminate", "enter_after_exit"])
def test_calls_the_fmi3_state_machine_forbids(make_slave3, vr3, case):
    logged = make_slave3()
    s = logged.slave
    if case == "step_in_instantiated":
        # FMI 3.0 (4.2.1): fmi3DoStep only in Step Mode.
        expect_error(logged, lambda: s.doStep(0.0, 1e-3), "Illegal call sequence",
                     "fmi3DoStep", "Instantiated")
    elif case == "exit_in_instantiated":
        expect_error(logged, s.exitInitializationMode, "Illegal call sequence",
                     "fmi3ExitInitializationMode", "Instantiated")
    elif case == "enter_twice":
        s.enterInitializationMode(startTime=0.0)
        expect_error(logged, lambda: s.enterInitializationMode(startTime=0.0),
                     "Illegal call sequence", "fmi3EnterInitializationMode",
                     "InitializationMode")
    elif case == "terminate_in_init":
        s.enterInitializationMode(startTime=0.0)
        expect_error(logged, s.terminate, "Illegal call sequence", "fmi3Terminate")
    elif case == "enter_after_exit":
        initialize3(s)
        expect_error(logged, lambda: s.enterInitializationMode(startTime=0.0),
                     "Illegal call sequence", "StepMode")
    else:
        initialize3(s)
        s.doStep(0.0, 1e-3)
        s.terminate()
        if case == "step_after_terminate":
            expect_error(logged, lambda: s.doStep(1e-3, 1e-3), "Illegal call sequence",
                         "fmi3DoStep", "Terminated")
        else:
            expect_error(logged, lambda: s.setFloat64([vr3["x1"]], [0.2]),
                         "Illegal call sequence", "fmi3Set", "Terminated")
        # Getters stay allowed in Terminated; reset leads back to Instantiated.
        assert s.getFloat64([vr3["x1"]]) == [0.0]
        s.reset()
        initialize3(s)
        s.doStep(0.0, 1e-3)


# --- NULL and foreign instances ------------------------------------------------------------------

def test_null_and_garbage_instances_return_error_without_crashing(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    lib = logged.lib
    junk = (ctypes.c_char * 64)()
    buf = f64(0.0)
    for c in [None, ctypes.addressof(junk), 1, 0xDEADBEEF]:
        assert do_step(lib, c, 0.0, 1e-3)[0] == ERROR
        assert lib.fmi3GetFloat64(c, vrs(vr3["u"]), 1, buf, 1) == ERROR
        assert lib.fmi3SetFloat64(c, vrs(vr3["x1"]), 1, f64(0.7), 1) == ERROR
        lib.fmi3FreeInstance(c)
    # No logger is reachable through such a pointer; the live instance is untouched.
    assert logged.slave.getFloat64([vr3["x1"]]) == [0.1]


def test_a_freed_instance_handle_never_reaches_the_instance_that_follows(make_slave3, vr3):
    """Instantiate A, free A, instantiate B: the allocator may hand B A's memory, but A's handle
    stays dead and calls through it change nothing in B."""
    a = make_slave3()
    stale = a.c
    lib = a.lib
    # fmi3FreeInstance directly: fmpy's freeInstance would also unload the library.
    lib.fmi3FreeInstance(stale)
    b = initialized(make_slave3, vr3)
    assert lib.fmi3SetFloat64(stale, vrs(vr3["x1"]), 1, f64(0.7), 1) == ERROR
    assert do_step(lib, stale, 0.0, 1e-3)[0] == ERROR
    buf = f64(0.0)
    assert lib.fmi3GetFloat64(stale, vrs(vr3["x1"]), 1, buf, 1) == ERROR
    lib.fmi3FreeInstance(stale)  # a second free is ignored
    assert b.slave.getFloat64([vr3["x1"], vr3["S1"]]) == [0.1, 0.1]
    assert b.slave.doStep(0.0, 1e-3)[3] == 1e-3
    assert lib.fmi3SetFloat64(b.c, vrs(vr3["x1"]), 1, f64(0.7), 1) == OK


def test_hundreds_of_instances_alive_at_once_are_independent(make_slave3, md3, vr3):
    logged = make_slave3()
    lib = logged.lib
    n = 300
    handles = []
    try:
        for i in range(n):
            c = instantiate(logged, md3, name=f"many{i}".encode())
            assert c, logged.errors()[-1:]
            handles.append(c)
        assert len(set(handles)) == n
        for i, c in enumerate(handles):
            assert lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0) == OK
            x1 = 1e-3 * i
            assert lib.fmi3SetFloat64(c, vrs(vr3["x1"]), 1, f64(x1), 1) == OK
            assert lib.fmi3ExitInitializationMode(c) == OK
        for k in range(3):
            for c in handles:
                assert do_step(lib, c, k * 1e-3, 1e-3)[0] == OK
        for i, c in enumerate(handles):
            buf = f64(0.0, 0.0)
            assert lib.fmi3GetFloat64(c, vrs(vr3["x1"], vr3["S1"]), 2, buf, 2) == OK
            assert list(buf) == [1e-3 * i, 1e-3 * i]
    finally:
        for c in handles:
            lib.fmi3FreeInstance(c)
    assert not logged.errors()


# --- instantiation ------------------------------------------------------------------------------

def test_wrong_token_empty_name_and_event_mode_are_refused(make_slave3, md3):
    logged = make_slave3()
    n = len(logged.messages)
    assert instantiate(logged, md3, token="{00000000-0000-0000-0000-000000000000}") is None
    new_error(logged, n, "instantiationToken", "{00000000-0000-0000-0000-000000000000}")
    n = len(logged.messages)
    assert instantiate(logged, md3, name=b"") is None
    new_error(logged, n, "instanceName")
    n = len(logged.messages)
    assert instantiate(logged, md3, event_mode_used=True) is None
    new_error(logged, n, "eventModeUsed", "hasEventMode=false")
    n = len(logged.messages)
    assert instantiate(logged, md3, n_required=2) is None
    new_error(logged, n, "required intermediate variables")
    # Without a logger the refusal is still NULL (and no crash).
    assert instantiate(logged, md3, event_mode_used=True, log=False) is None


def test_event_mode_used_through_fmpy_fails_to_instantiate(md3, unzipdir3):
    with pytest.raises(Exception, match="Failed to instantiate"):
        from fmi3_support import Logged3
        Logged3(md3, unzipdir3, "events", eventModeUsed=True)


def test_null_resource_path_and_callbacks_and_early_return_are_accepted(make_slave3, md3, vr3):
    logged = make_slave3()
    lib = logged.lib
    for log in (True, False):
        c = instantiate(logged, md3, resource_path=None, early_return_allowed=True, log=log)
        assert c
        assert lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0) == OK
        assert lib.fmi3ExitInitializationMode(c) == OK
        status, flags, last = do_step(lib, c, 0.0, 1e-3)
        assert (status, flags, last) == (OK, [False, False, False], 1e-3)
        lib.fmi3FreeInstance(c)
    # A NULL token is refused.
    assert lib.fmi3InstantiateCoSimulation(b"x", None, None, False, False, False, False, None, 0,
                                           None, logged.callback,
                                           fmi3IntermediateUpdateCallback()) is None


def test_other_interfaces_cannot_be_instantiated(make_slave3, md3):
    logged = make_slave3()
    lib = logged.lib
    n = len(logged.messages)
    assert lib.fmi3InstantiateModelExchange(b"me", md3.guid.encode(), None, False, False, None,
                                            logged.callback) is None
    new_error(logged, n, "Model Exchange")
    n = len(logged.messages)
    assert lib.fmi3InstantiateScheduledExecution(b"se", md3.guid.encode(), None, False, False,
                                                 None, logged.callback, None, None,
                                                 None) is None
    new_error(logged, n, "Scheduled Execution")


# --- values -------------------------------------------------------------------------------------

def test_unknown_value_reference_is_rejected_with_its_number(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    s = logged.slave
    expect_error(logged, lambda: s.getFloat64([9999]), "9999")
    expect_error(logged, lambda: s.setFloat64([vr3["x1"], 777], [0.2, 0.3]), "777")
    assert s.getFloat64([vr3["x1"]]) == [0.1]
    # A value reference of another type: an Enumeration through Float64 and back.
    expect_error(logged, lambda: s.getFloat64([vr3["rls_mode"]]), str(vr3["rls_mode"]))
    expect_error(logged, lambda: s.getInt64([vr3["x1"]]), str(vr3["x1"]))
    # FMI 3.0 Enumerations are Int64, not Int32.
    expect_error(logged, lambda: s.getInt32([vr3["rls_mode"]]), str(vr3["rls_mode"]))
    expect_error(logged, lambda: s.setInt32([vr3["rls_mode"]], [0]), str(vr3["rls_mode"]))


@pytest.mark.parametrize("getter, setter", [
    ("getFloat32", "setFloat32"), ("getInt8", "setInt8"), ("getUInt8", "setUInt8"),
    ("getInt16", "setInt16"), ("getUInt16", "setUInt16"), ("getUInt32", "setUInt32"),
    ("getUInt64", "setUInt64"), ("getBoolean", "setBoolean"), ("getString", "setString"),
])
def test_types_without_variables_fail_for_any_reference_and_pass_for_none(make_slave3, vr3,
                                                                           getter, setter):
    logged = initialized(make_slave3, vr3)
    s = logged.slave
    expect_error(logged, lambda: getattr(s, getter)([vr3["x1"]]), str(vr3["x1"]))
    value = "a" if setter == "setString" else (True if setter == "setBoolean" else 1)
    expect_error(logged, lambda: getattr(s, setter)([vr3["x1"]], [value]), str(vr3["x1"]))
    assert getattr(s, getter)([]) == []
    getattr(s, setter)([], [])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_rejected_by_name_and_loses_nothing(make_slave3, vr3, bad):
    logged = initialized(make_slave3, vr3)
    s = logged.slave
    before = s.getFloat64([vr3["u"], vr3["x1"]])
    expect_error(logged, lambda: s.setFloat64([vr3["x1"]], [bad]), "x1", "finite")
    expect_error(logged, lambda: s.setFloat64([vr3["x2"], vr3["c1"]], [0.5, bad]), "c1")
    assert s.getFloat64([vr3["u"], vr3["x1"]]) == before
    assert s.getFloat64([vr3["x2"]]) == [0.0]
    s.doStep(0.0, 1e-3)


def test_null_arrays_with_a_nonzero_count_are_errors(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    lib, c = logged.lib, logged.c
    buf = f64(0.0, 0.0, 0.0)
    refs = vrs(0, 1, 3)
    expect_status(logged, lambda: lib.fmi3GetFloat64(c, None, 3, buf, 3),
                  "valueReferences is NULL but the count is 3")
    expect_status(logged, lambda: lib.fmi3GetFloat64(c, refs, 3, None, 3), "values is NULL")
    expect_status(logged, lambda: lib.fmi3SetFloat64(c, refs, 3, None, 3), "values is NULL")
    expect_status(logged, lambda: lib.fmi3SetInt64(c, None, 1, None, 1), "NULL")
    # A zero count with NULL arrays is a legal no-op.
    assert lib.fmi3GetFloat64(c, None, 0, None, 0) == OK
    assert lib.fmi3SetFloat64(c, None, 0, None, 0) == OK
    assert lib.fmi3GetInt64(c, None, 0, None, 0) == OK


def test_n_values_must_equal_n_value_references(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    lib, c = logged.lib, logged.c
    buf = f64(0.0, 0.0, 0.0)
    refs = vrs(vr3["x1"], vr3["x2"])
    expect_status(logged, lambda: lib.fmi3GetFloat64(c, refs, 2, buf, 3), "nValues = 3", "2")
    expect_status(logged, lambda: lib.fmi3SetFloat64(c, refs, 2, f64(0.5), 1), "nValues = 1")
    ints = (ctypes.c_int64 * 2)()
    expect_status(logged, lambda: lib.fmi3GetInt64(c, vrs(vr3["rls_mode"]), 1, ints, 2),
                  "nValues = 2")
    # Nothing was written or applied.
    assert list(buf) == [0.0, 0.0, 0.0]
    assert logged.slave.getFloat64([vr3["x1"], vr3["x2"]]) == [0.1, 0.0]


def test_outputs_cannot_be_set(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    expect_error(logged, lambda: logged.slave.setFloat64([vr3["u"]], [1.0]), "u", "output")


def test_huge_inputs_keep_outputs_finite_and_u_within_its_bounds(make_slave3, vr3):
    inputs = ["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot"]
    out = ["u", "u_prnn", "u_qp", "phi", "S1", "S2", "V", "theta1_hat", "theta2_hat",
           "theta3_hat", "d_hat"]
    for mode in range(5):
        for source in range(2):
            s = make_slave3().slave
            s.enterInitializationMode(startTime=0.0)
            s.setInt64([vr3["rls_mode"], vr3["acceleration_source"]], [mode, source])
            s.setFloat64([vr3["u_min"], vr3["u_max"]], [-7.0, 3.0])
            s.exitInitializationMode()
            for k, big in enumerate([1e300, -1e300, 1.7976931348623157e308, -1e300, 1e300,
                                     2.0, -0.9e308, 1e300]):
                s.setFloat64([vr3[n] for n in inputs],
                             [big * (-1) ** j for j in range(len(inputs))])
                values = s.getFloat64([vr3[n] for n in out])
                assert all(math.isfinite(v) for v in values), (mode, source, k, values)
                assert -7.0 <= values[0] <= 3.0
                s.doStep(k * 1e-3, 1e-3)


# --- parameters ---------------------------------------------------------------------------------

def test_fixed_parameters_cannot_be_set_after_initialization(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    s = logged.slave
    expect_error(logged, lambda: s.setFloat64([vr3["m_c"]], [2.0]), "m_c", "fixed")
    assert s.getFloat64([vr3["m_c"]]) == [1.0]
    expect_error(logged, lambda: s.setInt64([vr3["rls_mode"]], [0]), "rls_mode", "fixed")
    assert s.getInt64([vr3["rls_mode"]]) == [5]  # the default, informed


def test_bounds_that_cross_between_steps_are_rejected_and_moving_both_is_fine(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    s = logged.slave
    s.doStep(0.0, 1e-3)
    msg = expect_error(logged, lambda: s.setFloat64([vr3["u_min"]], [20.0]),
                       "invalid parameter u_min")
    assert "must be < u_max" in msg
    expect_error(logged, lambda: s.setFloat64([vr3["u_max"]], [-10.0]), "invalid parameter u_max")
    assert s.getFloat64([vr3["u_min"], vr3["u_max"]]) == [-10.0, 10.0]
    s.setFloat64([vr3["u_min"], vr3["u_max"]], [20.0, 30.0])
    assert 20.0 <= s.getFloat64([vr3["u"]])[0] <= 30.0


def test_invalid_parameters_fail_exit_of_initialization_which_can_then_be_repaired(make_slave3,
                                                                                  vr3):
    logged = make_slave3()
    s = logged.slave
    s.enterInitializationMode(startTime=0.0)
    s.setFloat64([vr3["u_min"], vr3["u_max"]], [5.0, 5.0])
    expect_error(logged, s.exitInitializationMode, "u_max", "u_min")
    s.setFloat64([vr3["u_min"]], [-5.0])
    s.exitInitializationMode()
    s.doStep(0.0, 1e-3)


def test_out_of_range_values_are_rejected_when_set(make_slave3, vr3):
    logged = make_slave3()
    s = logged.slave
    s.enterInitializationMode(startTime=0.0)
    expect_error(logged, lambda: s.setInt64([vr3["rls_mode"]], [7]), "rls_mode")
    expect_error(logged, lambda: s.setInt64([vr3["phi_start"]], [-1]), "phi_start")
    expect_error(logged, lambda: s.setInt64([vr3["acceleration_source"]], [2 ** 40]),
                 "acceleration_source")
    expect_error(logged, lambda: s.setInt64([vr3["force_source"]], [2]), "force_source")
    expect_error(logged, lambda: s.setFloat64([vr3["c1"]], [-1.0]), "invalid parameter c1 =")
    # The defaults: informed, warm, command.
    assert s.getInt64([vr3["rls_mode"], vr3["phi_start"], vr3["force_source"]]) == [5, 1, 0]
    assert s.getFloat64([vr3["c1"]]) == [5.0]


# --- steps --------------------------------------------------------------------------------------

def test_do_step_at_the_wrong_time_or_with_a_bad_step_changes_nothing(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    s = logged.slave
    s.doStep(0.0, 1e-3)
    before = s.getFloat64([vr3["phi"], vr3["u"], vr3["theta3_hat"]])
    expect_error(logged, lambda: s.doStep(0.5, 1e-3), "currentCommunicationPoint")
    expect_error(logged, lambda: s.doStep(0.0, 1e-3), "currentCommunicationPoint")
    expect_error(logged, lambda: s.doStep(math.nan, 1e-3), "currentCommunicationPoint")
    expect_error(logged, lambda: s.doStep(1e-3, 0.0), "communicationStepSize")
    expect_error(logged, lambda: s.doStep(1e-3, -1e-3), "communicationStepSize")
    expect_error(logged, lambda: s.doStep(1e-3, math.nan), "communicationStepSize")
    expect_error(logged, lambda: s.doStep(1e-3, math.inf), "communicationStepSize")
    assert s.getFloat64([vr3["phi"], vr3["u"], vr3["theta3_hat"]]) == before
    # The step that follows is the one the FMU would have made without the bad calls.
    assert s.doStep(1e-3, 2e-3) == (False, False, False, 3e-3)


def test_do_step_past_the_stop_time_is_rejected(make_slave3, vr3):
    logged = make_slave3()
    s = logged.slave
    initialize3(s, start_time=1.0, stop_time=1.002)
    expect_error(logged, lambda: s.doStep(0.0, 1e-3), "currentCommunicationPoint")
    s.doStep(1.0, 1e-3)
    expect_error(logged, lambda: s.doStep(1.001, 5e-3), "stopTime")
    assert s.doStep(1.001, 1e-3)[3] == pytest.approx(1.002, abs=1e-15)


def test_do_step_with_null_flag_pointers_is_an_error(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    lib, c = logged.lib, logged.c
    b = c_bool()
    last = ctypes.c_double()
    r = ctypes.byref
    expect_status(logged, lambda: lib.fmi3DoStep(c, 0.0, 1e-3, True, None, r(b), r(b), r(last)),
                  "eventHandlingNeeded")
    expect_status(logged, lambda: lib.fmi3DoStep(c, 0.0, 1e-3, True, r(b), r(b), r(b), None),
                  "lastSuccessfulTime")
    # Nothing stepped.
    assert do_step(lib, c, 0.0, 1e-3) == (OK, [False, False, False], 1e-3)


# --- FMU states ---------------------------------------------------------------------------------

def fmi2_blob(md, unzipdir, vr):
    logged = Logged(md, unzipdir, "fmi2")
    s = logged.slave
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([vr["x1"]], [0.1])
    s.exitInitializationMode()
    s.doStep(0.0, 1e-3)
    state = s.getFMUstate()
    blob = s.serializeFMUstate(state)
    s.freeFMUstate(state)
    return logged, blob


def test_garbage_truncated_corrupt_and_fmi2_blobs_are_rejected(make_slave3, vr3, md, unzipdir,
                                                               vr):
    logged = initialized(make_slave3, vr3)
    s = logged.slave
    s.doStep(0.0, 1e-3)
    state = s.getFMUState()
    blob = bytearray(s.serializeFMUState(state))
    before = s.getFloat64([vr3["phi"], vr3["theta3_hat"]])
    flipped = bytearray(blob)
    flipped[len(blob) // 2] ^= 0xFF
    other_version = bytearray(blob)
    other_version[8] += 1
    fmi2_logged, fmi2 = fmi2_blob(md, unzipdir, vr)
    for bad, word in [(blob[:-9], "checksum"), (blob[:10], ""), (flipped, "checksum"),
                      (other_version, "version"), (bytearray(b"garbage"), "magic"),
                      (bytearray(), "magic"), (bytearray(fmi2), "FMI 2.0")]:
        expect_error(logged, lambda: s.deserializeFMUState(bytes(bad)), word)
    assert s.getFloat64([vr3["phi"], vr3["theta3_hat"]]) == before
    # And the other way round: the FMI 2.0 FMU rejects the FMI 3.0 blob.
    with pytest.raises(FMICallException):
        fmi2_logged.slave.deSerializeFMUstate(bytes(blob))
    assert "FMI 3.0" in fmi2_logged.errors()[-1]
    fmi2_logged.slave.freeInstance()
    # The good blob still comes back.
    restored = s.deserializeFMUState(bytes(blob))
    s.setFMUState(restored)
    s.freeFMUState(restored)
    s.freeFMUState(state)


def test_serialize_into_a_buffer_too_small_is_an_error(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    s = logged.slave
    state = s.getFMUState()
    size = c_size()
    s.fmi3SerializedFMUStateSize(s.component, state, ctypes.byref(size))
    buf = (ctypes.c_uint8 * size.value)()
    n = len(logged.messages)
    with pytest.raises(FMICallException):
        s.fmi3SerializeFMUState(s.component, state, buf, size.value - 1)
    new_error(logged, n, f"buffer of {size.value - 1} bytes is too small",
              f"needs {size.value}")
    s.freeFMUState(state)


def test_a_freed_state_handle_never_reaches_the_state_that_follows(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    s = logged.slave
    first = s.getFMUState()
    stale = ctypes.c_void_p(first.value)
    s.freeFMUState(first)
    assert first.value is None  # fmi3FreeFMUState sets *FMUState = NULL
    s.doStep(0.0, 1e-3)
    second = s.getFMUState()
    expect_error(logged, lambda: s.setFMUState(stale), "FMUstate")
    expect_error(logged, lambda: s.serializeFMUState(stale), "FMUstate")
    expect_error(logged, lambda: s.freeFMUState(ctypes.c_void_p(stale.value)), "FMUstate")
    s.setFMUState(second)
    s.freeFMUState(second)


def test_a_state_of_another_instance_is_rejected(make_slave3, vr3):
    a, b = initialized(make_slave3, vr3), initialized(make_slave3, vr3)
    state = a.slave.getFMUState()
    expect_error(b, lambda: b.slave.setFMUState(state), "FMUstate")
    a.slave.freeFMUState(state)


# --- interfaces and capabilities the FMU does not provide ---------------------------------------

NOT_PROVIDED = {
    "fmi3EnterEventMode": ([], "event mode"),
    "fmi3EnterStepMode": ([], "Step Mode"),
    "fmi3EnterConfigurationMode": ([], "configuration mode"),
    "fmi3ExitConfigurationMode": ([], "configuration mode"),
    "fmi3GetDirectionalDerivative": ([None, 0, None, 0, None, 0, None, 0], "directional"),
    "fmi3GetAdjointDerivative": ([None, 0, None, 0, None, 0, None, 0], "adjoint"),
    "fmi3GetIntervalDecimal": ([None, 0, None, None], "clocks"),
    "fmi3GetIntervalFraction": ([None, 0, None, None, None], "clocks"),
    "fmi3GetShiftDecimal": ([None, 0, None], "clocks"),
    "fmi3GetShiftFraction": ([None, 0, None, None], "clocks"),
    "fmi3SetIntervalDecimal": ([None, 0, None], "clocks"),
    "fmi3SetIntervalFraction": ([None, 0, None, None], "clocks"),
    "fmi3SetShiftDecimal": ([None, 0, None], "clocks"),
    "fmi3SetShiftFraction": ([None, 0, None, None], "clocks"),
    "fmi3EvaluateDiscreteStates": ([], "discrete states"),
    "fmi3UpdateDiscreteStates": ([None] * 6, "event"),
    "fmi3EnterContinuousTimeMode": ([], "Model Exchange"),
    "fmi3CompletedIntegratorStep": ([True, None, None], "Model Exchange"),
    "fmi3SetTime": ([ctypes.c_double(0.0)], "Model Exchange"),
    "fmi3SetContinuousStates": ([None, 0], "Model Exchange"),
    "fmi3GetContinuousStateDerivatives": ([None, 0], "Model Exchange"),
    "fmi3GetEventIndicators": ([None, 0], "Model Exchange"),
    "fmi3GetContinuousStates": ([None, 0], "Model Exchange"),
    "fmi3GetNominalsOfContinuousStates": ([None, 0], "Model Exchange"),
    "fmi3GetNumberOfEventIndicators": ([None], "Model Exchange"),
    "fmi3GetNumberOfContinuousStates": ([None], "Model Exchange"),
    "fmi3GetOutputDerivatives": ([None, 0, None, None, 0], "output derivatives"),
    "fmi3ActivateModelPartition": ([0, ctypes.c_double(0.0)], "Scheduled Execution"),
}


@pytest.mark.parametrize("name", sorted(NOT_PROVIDED))
def test_functions_of_unprovided_interfaces_return_error_with_a_message(make_slave3, vr3, name):
    logged = initialized(make_slave3, vr3)
    args, word = NOT_PROVIDED[name]
    f = getattr(ctypes.CDLL(logged.slave.dll._name), name)
    f.restype = ctypes.c_int
    expect_status(logged, lambda: f(ctypes.c_void_p(logged.c), *args), name, word)
    # The instance carries on.
    assert logged.slave.doStep(0.0, 1e-3)[3] == 1e-3


def test_get_clock_and_binary_fail_for_a_reference(make_slave3, vr3):
    logged = initialized(make_slave3, vr3)
    s = logged.slave
    expect_error(logged, lambda: s.getClock([vr3["x1"]]), "Clock")
    expect_error(logged, lambda: s.getBinary([vr3["x1"]]), "Binary")


def test_debug_logging_reports_calls_and_rejects_unknown_categories(make_slave3, vr3):
    logged = make_slave3(logging_on=True)
    s = logged.slave
    s.enterInitializationMode(startTime=0.0)
    assert any("fmi3EnterInitializationMode" in m for _, c, m in logged.messages
               if c == "logCalls")
    expect_error(logged, lambda: s.setDebugLogging(True, ["noSuchCategory"]), "noSuchCategory")
    s.setDebugLogging(False, [])
    n = len(logged.messages)
    s.exitInitializationMode()
    assert len(logged.messages) == n


def test_messages_are_plain_text_not_printf_formats(make_slave3, vr3):
    """FMI 3.0's logMessage takes the message itself (no format string): a '%' in a value
    reaches the importer as one '%'."""
    logged = make_slave3()
    s = logged.slave
    s.enterInitializationMode(startTime=0.0)
    expect_error(logged, lambda: s.setDebugLogging(True, ["50%done"]), "50%done")
    assert "%%" not in logged.errors()[-1]


def test_bad_experiment_dependency_and_state_arguments(make_slave3, md3, vr3):
    logged = make_slave3()
    lib, c = logged.lib, logged.c
    # Before initialization u has its initial dependencies: every input and parameter.
    n_u = c_size()
    assert lib.fmi3GetNumberOfVariableDependencies(c, vr3["u"], ctypes.byref(n_u)) == OK
    n_u = n_u.value
    assert n_u == sum(v.causality in ("input", "parameter") for v in md3.modelVariables)
    cases = [
        (lambda: lib.fmi3EnterInitializationMode(c, False, 0.0, 1.0, True, 0.5), "stopTime"),
        (lambda: lib.fmi3EnterInitializationMode(c, False, 0.0, math.nan, False, 0.0),
         "startTime"),
        (lambda: lib.fmi3GetNumberOfVariableDependencies(c, vr3["u"], None), "nDependencies"),
        (lambda: lib.fmi3GetNumberOfVariableDependencies(c, 9999, ctypes.byref(c_size())),
         "9999"),
        (lambda: lib.fmi3GetVariableDependencies(c, vr3["u"], None, None, None, None, 2),
         "nDependencies = 2"),
        (lambda: lib.fmi3GetVariableDependencies(c, vr3["u"], None, None, None, None, n_u),
         f"is NULL but the count is {n_u}"),
        (lambda: lib.fmi3GetFMUState(c, None), "NULL"),
        (lambda: lib.fmi3SetFMUState(c, None), "NULL"),
    ]
    for call, word in cases:
        expect_status(logged, call, word)
    n = len(logged.messages)
    assert lib.fmi3InstantiateCoSimulation(None, md3.guid.encode(), None, False, False, False,
                                           False, None, 0, None, logged.callback,
                                           fmi3IntermediateUpdateCallback()) is None
    new_error(logged, n, "instanceName")
    # After all that the instance is still in Instantiated and initializes normally.
    assert lib.fmi3EnterInitializationMode(c, True, 1e-6, 0.0, False, 0.0) == OK
    assert logged.slave.getVersion() == "3.0"
