"""Illegal calls and bad arguments return fmi2Error with a logged message, change nothing, and
never crash the host process."""

import ctypes
import math

import pytest
from fmpy.fmi1 import FMICallException

ERROR = 3


def initialized(make_slave, vr):
    logged = make_slave()
    s = logged.slave
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([vr["x1"]], [0.1])
    s.exitInitializationMode()
    return logged


def expect_error(logged, call, *words):
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status == ERROR
    errors = logged.errors()
    assert errors, "no message was logged"
    for w in words:
        assert w in errors[-1], errors[-1]
    return errors[-1]


def test_do_step_before_initialization_is_an_illegal_call(make_slave):
    logged = make_slave()
    msg = expect_error(logged, lambda: logged.slave.doStep(0.0, 1e-3), "Illegal call sequence",
                       "fmi2DoStep")
    assert "Instantiated" in msg


def test_unknown_value_reference_is_rejected_with_its_number(make_slave, vr):
    logged = initialized(make_slave, vr)
    expect_error(logged, lambda: logged.slave.getReal([9999]), "9999")
    expect_error(logged, lambda: logged.slave.setReal([vr["x1"], 777], [0.2, 0.3]), "777")
    # The valid part of the rejected call was not applied either.
    assert logged.slave.getReal([vr["x1"]]) == [0.1]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_rejected_by_name_and_loses_nothing(make_slave, vr, bad):
    logged = initialized(make_slave, vr)
    before = logged.slave.getReal([vr["u"], vr["x1"]])
    expect_error(logged, lambda: logged.slave.setReal([vr["x1"]], [bad]), "x1", "finite")
    assert logged.slave.getReal([vr["u"], vr["x1"]]) == before
    logged.slave.doStep(0.0, 1e-3)


def test_u_min_not_below_u_max_fails_exit_of_initialization(make_slave, vr):
    logged = make_slave()
    s = logged.slave
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([vr["u_min"], vr["u_max"]], [5.0, 5.0])
    expect_error(logged, s.exitInitializationMode, "u_max", "u_min")
    # Still in initialization mode: a corrected value lets it finish.
    s.setReal([vr["u_min"]], [-5.0])
    s.exitInitializationMode()
    s.doStep(0.0, 1e-3)


@pytest.mark.parametrize("name, value, word", [
    ("c1", -1.0, "c1"), ("prnn_rate", 0.0, "prnn_rate"), ("R", -0.5, "R"),
    ("rls_forgetting", 1.5, "rls_forgetting"), ("l", 0.0, "l"), ("m_c", -1.0, "m_c"),
])
def test_invalid_parameters_are_rejected_by_name(make_slave, vr, name, value, word):
    logged = make_slave()
    s = logged.slave
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    # Outside the declared range: rejected when set, and nothing changes.
    before = s.getReal([vr[name]])
    expect_error(logged, lambda: s.setReal([vr[name]], [value]), f"invalid parameter {word} =")
    assert s.getReal([vr[name]]) == before
    s.exitInitializationMode()


def declared_parameters(md):
    return [v for v in md.modelVariables if v.causality == "parameter" and v.type == "Real"]


def test_every_parameter_accepts_its_declared_min_and_max_and_nothing_beyond(make_slave, md, vr):
    """FMI's min and max are inclusive: each declared bound is accepted when set, and the next
    double beyond it is rejected with the parameter's name. At exit of initialization (other
    parameters at their defaults) each bound is accepted too, except where a rule between two
    parameters cannot hold at that end: a lower bound at the largest value its partner may take
    (u_min = max, theta*_min = max) and the mirror case; there the rule's error names both."""
    crossing = {("u_min", "max"), ("u_max", "min"), ("theta2_min", "max"), ("theta2_max", "min"),
                ("theta3_min", "max"), ("theta3_max", "min")}
    checked = 0
    for v in declared_parameters(md):
        assert v.min is not None and v.max is not None, f"{v.name} declares its range"
        lo, hi = float(v.min), float(v.max)
        for side, bound, outside in [("min", lo, math.nextafter(lo, -math.inf)),
                                     ("max", hi, math.nextafter(hi, math.inf))]:
            logged = make_slave()
            s = logged.slave
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            expect_error(logged, lambda: s.setReal([vr[v.name]], [outside]),
                         f"invalid parameter {v.name} =")
            # The estimator's box must hold the initial estimates only while it adapts.
            s.setInteger([vr["rls_mode"]], [0])
            s.setReal([vr[v.name]], [bound])
            assert s.getReal([vr[v.name]]) == [bound]
            if (v.name, side) in crossing:
                partner = v.name.replace("min", "MAX").replace("max", "min").replace("MAX", "max")
                expect_error(logged, s.exitInitializationMode, v.name, partner)
            else:
                s.exitInitializationMode()
                assert s.getReal([vr[v.name]]) == [bound]
                s.terminate()
            checked += 1
    assert checked == 2 * len(declared_parameters(md))


def test_invalid_integer_parameter_is_rejected(make_slave, vr):
    logged = make_slave()
    msg = expect_error(logged, lambda: logged.slave.setInteger([vr["rls_mode"]], [7]), "rls_mode")
    assert "must be one of 0 (off), 1 (paper), 2 (robust), 3 (disturbance), 4 (disturbance_only), 5 (informed)" in msg


def test_modes_are_enumerations_with_named_items_set_through_the_integer_setter(make_slave, md, vr):
    types = {t.name: t for t in md.typeDefinitions}
    by_name = {v.name: v for v in md.modelVariables}
    for name, type_name, items in [
        ("rls_mode", "RlsMode", ["off", "paper", "robust", "disturbance", "disturbance_only", "informed"]),
        ("acceleration_source", "AccelerationSource", ["finite_difference", "measured"]),
        ("phi_start", "PhiStart", ["zero", "warm"]),
        ("force_source", "ForceSource", ["command", "input"]),
    ]:
        assert by_name[name].type == "Enumeration"
        assert by_name[name].declaredType.name == type_name
        assert [i.name for i in types[type_name].items] == items
        assert [int(i.value) for i in types[type_name].items] == list(range(len(items)))
    logged = make_slave()
    s = logged.slave
    s.setInteger([vr["rls_mode"], vr["phi_start"]], [1, 0])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    assert s.getInteger([vr["rls_mode"], vr["phi_start"]]) == [1, 0]


def test_a_freed_instance_handle_never_reaches_the_instance_that_follows(make_slave, vr):
    """Instantiate A, free A, instantiate B: the allocator may hand B A's memory, but A's handle
    stays dead and calls through it change nothing in B."""
    a = make_slave()
    stale = a.slave.component
    lib = a.slave.dll
    # fmi2FreeInstance directly: fmpy's freeInstance would also unload the shared library.
    lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    lib.fmi2FreeInstance(stale)
    b = initialized(make_slave, vr)
    lib.fmi2SetReal.restype = ctypes.c_int
    lib.fmi2SetReal.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    vrs = (ctypes.c_uint * 1)(vr["x1"])
    val = (ctypes.c_double * 1)(0.7)
    assert lib.fmi2SetReal(stale, vrs, 1, val) == ERROR
    assert b.slave.getReal([vr["x1"], vr["S1"]]) == [0.1, 0.1]
    assert lib.fmi2SetReal(b.slave.component, vrs, 1, val) == 0


def test_a_freed_state_handle_never_reaches_the_state_that_follows(make_slave, vr):
    logged = initialized(make_slave, vr)
    s = logged.slave
    first = s.getFMUstate()
    s.freeFMUstate(first)
    s.doStep(0.0, 1e-3)
    second = s.getFMUstate()
    expect_error(logged, lambda: s.setFMUstate(first), "FMUstate")
    expect_error(logged, lambda: s.serializeFMUstate(first), "FMUstate")
    s.setFMUstate(second)
    s.freeFMUstate(second)


def test_a_state_serialized_before_initialization_comes_back(make_slave, vr):
    """u_max = -20 is legal in Instantiated mode (parameters are judged at exit of
    initialization): the state holding it serializes and deserializes; the rule still applies
    where the standard applies it."""
    logged = make_slave()
    s = logged.slave
    s.setReal([vr["u_max"]], [-20.0])
    state = s.getFMUstate()
    blob = s.serializeFMUstate(state)
    restored = s.deSerializeFMUstate(blob)
    s.setFMUstate(restored)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    assert s.getReal([vr["u_max"]]) == [-20.0]
    expect_error(logged, s.exitInitializationMode, "invalid parameter u_max = -20")
    s.freeFMUstate(state)
    s.freeFMUstate(restored)


def test_tunable_gain_change_between_steps_is_validated_at_once(make_slave, vr):
    logged = initialized(make_slave, vr)
    s = logged.slave
    # The error names the parameter that was set, not its partner.
    msg = expect_error(logged, lambda: s.setReal([vr["u_min"]], [20.0]), "invalid parameter u_min")
    assert "must be < u_max" in msg
    assert s.getReal([vr["u_min"]]) == [-10.0]
    # Both bounds moved in one call is fine.
    s.setReal([vr["u_min"], vr["u_max"]], [20.0, 30.0])
    assert 20.0 <= s.getReal([vr["u"]])[0] <= 30.0


def test_fixed_parameter_cannot_be_set_after_initialization(make_slave, vr):
    logged = initialized(make_slave, vr)
    expect_error(logged, lambda: logged.slave.setReal([vr["m_c"]], [2.0]), "m_c", "fixed")
    assert logged.slave.getReal([vr["m_c"]]) == [1.0]


def test_outputs_cannot_be_set(make_slave, vr):
    logged = initialized(make_slave, vr)
    expect_error(logged, lambda: logged.slave.setReal([vr["u"]], [1.0]), "u", "output")


def test_null_array_with_nonzero_count_is_an_error(make_slave, vr):
    logged = initialized(make_slave, vr)
    s = logged.slave
    buf = (ctypes.c_double * 3)()
    vrs = (ctypes.c_uint * 3)(0, 1, 2)
    lib = s.dll
    lib.fmi2GetReal.restype = ctypes.c_int
    lib.fmi2GetReal.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    assert lib.fmi2GetReal(s.component, None, 3, buf) == ERROR
    assert "vr is NULL" in logged.errors()[-1]
    assert lib.fmi2GetReal(s.component, vrs, 3, None) == ERROR
    assert "value is NULL" in logged.errors()[-1]
    lib.fmi2SetReal.restype = ctypes.c_int
    lib.fmi2SetReal.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p]
    assert lib.fmi2SetReal(s.component, vrs, 3, None) == ERROR
    # A zero count with NULL arrays is a legal no-op.
    assert lib.fmi2GetReal(s.component, None, 0, None) == 0


def test_null_instance_returns_error_without_crashing(make_slave):
    logged = make_slave()
    lib = logged.slave.dll
    lib.fmi2DoStep.restype = ctypes.c_int
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    assert lib.fmi2DoStep(None, 0.0, 1e-3, 1) == ERROR
    # A pointer that is not an instance is rejected too.
    junk = (ctypes.c_char * 64)()
    assert lib.fmi2DoStep(ctypes.addressof(junk), 0.0, 1e-3, 1) == ERROR


def test_do_step_at_the_wrong_time_or_with_bad_step_changes_nothing(make_slave, vr):
    logged = initialized(make_slave, vr)
    s = logged.slave
    s.doStep(0.0, 1e-3)
    before = s.getReal([vr["phi"], vr["u"]])
    expect_error(logged, lambda: s.doStep(0.5, 1e-3), "currentCommunicationPoint")
    expect_error(logged, lambda: s.doStep(1e-3, 0.0), "communicationStepSize")
    expect_error(logged, lambda: s.doStep(1e-3, -1e-3), "communicationStepSize")
    expect_error(logged, lambda: s.doStep(1e-3, math.nan), "communicationStepSize")
    assert s.getReal([vr["phi"], vr["u"]]) == before
    s.doStep(1e-3, 2e-3)
    assert s.getRealStatus(2) == pytest.approx(3e-3, abs=1e-15)


def test_wrong_guid_and_model_exchange_are_refused(make_slave, md):
    logged = make_slave()
    lib = logged.slave.dll
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                                    ctypes.c_char_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int]
    cb = ctypes.byref(logged.callbacks)
    wrong = b"{00000000-0000-0000-0000-000000000000}"
    assert lib.fmi2Instantiate(b"bad", 1, wrong, b"", cb, 0, 0) is None
    assert "fmuGUID" in logged.errors()[-1]
    assert lib.fmi2Instantiate(b"me", 0, md.guid.encode(), b"", cb, 0, 0) is None
    assert "Co-Simulation" in logged.errors()[-1]
    assert lib.fmi2Instantiate(b"nocb", 1, md.guid.encode(), b"", None, 0, 0) is None


def test_corrupt_truncated_or_foreign_state_blobs_are_rejected(make_slave, vr):
    logged = initialized(make_slave, vr)
    s = logged.slave
    s.doStep(0.0, 1e-3)
    state = s.getFMUstate()
    blob = bytearray(s.serializeFMUstate(state))
    before = s.getReal([vr["phi"], vr["theta3_hat"]])
    flipped = bytearray(blob)
    flipped[len(blob) // 2] ^= 0xFF
    other_version = bytearray(blob)
    other_version[8] += 1
    for bad, word in [(blob[:-9], "checksum"), (flipped, "checksum"),
                      (other_version, "version"), (bytearray(b"garbage"), "magic")]:
        expect_error(logged, lambda: s.deSerializeFMUstate(bytes(bad)), word)
    assert s.getReal([vr["phi"], vr["theta3_hat"]]) == before
    s.freeFMUstate(state)


def test_unsupported_functions_return_error_with_a_message(make_slave, vr):
    logged = initialized(make_slave, vr)
    s = logged.slave
    expect_error(logged, lambda: s.getDirectionalDerivative([vr["u"]], [vr["x1"]], [1.0]),
                 "directional")
    expect_error(logged, lambda: s.setRealInputDerivatives([vr["x1"]], [1], [1.0]),
                 "input derivatives")


def test_debug_logging_reports_calls_and_rejects_unknown_categories(make_slave, vr):
    logged = make_slave(logging_on=True)
    s = logged.slave
    s.setupExperiment(startTime=0.0)
    assert any("fmi2SetupExperiment" in m for _, c, m in logged.messages if c == "logCalls")
    expect_error(logged, lambda: s.setDebugLogging(True, ["noSuchCategory"]), "noSuchCategory")
    s.setDebugLogging(False, [])
    n = len(logged.messages)
    s.enterInitializationMode()
    assert len(logged.messages) == n
