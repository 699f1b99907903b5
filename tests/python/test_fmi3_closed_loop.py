"""The FMI 3.0 FMU stepped through fmpy's FMU3Slave against the analytic cart-pole of
reference.py (the regulation and tracking requirements of test_fmu_closed_loop.py), and its FMU
state: get/set and serialize/deserialize continue bit-identically, reset restores the state
right after instantiation."""

import ctypes
import math

import numpy as np
import pytest

import reference as ref
from fmi3_support import *  # noqa: F401,F403  (the fixtures)
from test_fmu_closed_loop import settling_time

H = 1e-3
INPUTS = ["x1", "x2", "x1d", "x1d_dot", "x1d_ddot"]
OUT = ["u", "u_prnn", "u_qp", "phi", "S1", "S2", "V", "theta1_hat", "theta2_hat", "theta3_hat",
       "d_hat"]


def run(make_slave3, vr, x1_0, bound, t_end, amplitude=0.0, omega=1.0):
    s = make_slave3().slave
    s.enterInitializationMode(startTime=0.0)
    s.setInt64([vr["rls_mode"]], [0])
    s.setFloat64([vr["u_min"], vr["u_max"], vr["x1"]], [-bound, bound, x1_0])
    s.exitInitializationMode()
    state = np.array([x1_0, 0.0, 0.0, 0.0])
    in_vrs = [vr[n] for n in INPUTS]
    n = int(round(t_end / H))
    times, errors, forces = [], [], []
    for k in range(n + 1):
        t = k * H
        x1d = amplitude * math.sin(omega * t)
        s.setFloat64(in_vrs, [state[0], state[1], x1d, amplitude * omega * math.cos(omega * t),
                              -amplitude * omega * omega * math.sin(omega * t)])
        (u,) = s.getFloat64([vr["u"]])
        times.append(t)
        errors.append(state[0] - x1d)
        forces.append(u)
        if k == n:
            break
        state = ref.rk4(state, u, 0.0, H)
        s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
    return np.array(times), np.array(errors), np.array(forces)


@pytest.mark.parametrize("x1_0, bound", [(0.2, 10.0), (0.5, 10.0), (1.0, 30.0)])
def test_regulation_settles_in_two_seconds_without_overshoot(make_slave3, vr3, x1_0, bound):
    times, errors, forces = run(make_slave3, vr3, x1_0, bound, 4.0)
    assert settling_time(times, errors) < 2.0
    assert max(0.0, -errors.min() / x1_0) * 100 < 1.0
    assert np.all(np.abs(forces) <= bound)
    if x1_0 >= 0.5:
        assert np.max(np.abs(forces)) == bound


def test_tracking_slow_sine_with_four_newtons(make_slave3, vr3):
    times, errors, forces = run(make_slave3, vr3, 0.0, 4.0, 10.0, amplitude=math.pi / 30)
    assert math.sqrt(np.mean(errors[times >= 5.0] ** 2)) < 1e-3
    assert np.all(np.abs(forces) <= 4.0)


def start(slave, vr, x1_0=0.3, m_c=1.5):
    slave.enterInitializationMode(startTime=0.0)
    # The default estimator (informed) with a wrong model, so that its state matters.
    slave.setFloat64([vr["x1"], vr["m_c"]], [x1_0, m_c])
    slave.exitInitializationMode()


def drive(slave, vr, state, t0, steps, inputs_log=None, replay=None):
    """Closes the loop with the Python plant from `state` at time t0; returns outputs per step."""
    in_vrs = [vr[n] for n in INPUTS]
    out_vrs = [vr[n] for n in OUT]
    outputs = []
    for k in range(steps):
        t = t0 + k * H
        if replay is None:
            inp = [state[0], state[1], 0.05 * math.sin(t), 0.05 * math.cos(t), -0.05 * math.sin(t)]
        else:
            inp = replay[k]
        if inputs_log is not None:
            inputs_log.append(inp)
        slave.setFloat64(in_vrs, inp)
        out = slave.getFloat64(out_vrs)
        outputs.append(out)
        state = ref.rk4(state, out[0], 0.1 * math.sin(2 * t), H)
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=H)
    return outputs, state


def test_get_step_set_step_again_is_identical(make_slave3, vr3):
    s = make_slave3().slave
    start(s, vr3)
    _, state = drive(s, vr3, np.array([0.3, 0, 0, 0]), 0.0, 200)
    saved = s.getFMUState()
    log = []
    first, _ = drive(s, vr3, state, 0.2, 100, inputs_log=log)
    s.setFMUState(saved)
    second, _ = drive(s, vr3, state, 0.2, 100, replay=log)
    assert first == second
    # The adaptation was active, so the equality covers the estimator's state too.
    assert first[0][OUT.index("theta3_hat")] != first[-1][OUT.index("theta3_hat")]
    s.freeFMUState(saved)


def test_serialized_state_continues_bit_identically_in_another_instance(make_slave3, vr3):
    a = make_slave3("a").slave
    start(a, vr3)
    _, state = drive(a, vr3, np.array([0.3, 0, 0, 0]), 0.0, 150)
    saved = a.getFMUState()
    blob = a.serializeFMUState(saved)
    log = []
    first, _ = drive(a, vr3, state, 0.15, 100, inputs_log=log)

    b = make_slave3("b").slave
    restored = b.deserializeFMUState(blob)
    b.setFMUState(restored)
    second, _ = drive(b, vr3, state, 0.15, 100, replay=log)
    assert first == second
    # The restored instance also serializes to the same bytes.
    assert b.serializeFMUState(restored) == blob
    a.freeFMUState(saved)
    b.freeFMUState(restored)


def test_get_fmu_state_into_an_existing_state_overwrites_it(make_slave3, vr3):
    s = make_slave3().slave
    start(s, vr3)
    _, state = drive(s, vr3, np.array([0.3, 0, 0, 0]), 0.0, 50)
    saved = s.getFMUState()
    _, state = drive(s, vr3, state, 0.05, 50)
    # FMI 3.0: a non-NULL *FMUState is updated in place.
    s.fmi3GetFMUState(s.component, ctypes.byref(saved))
    log = []
    first, _ = drive(s, vr3, state, 0.1, 30, inputs_log=log)
    s.setFMUState(saved)
    second, _ = drive(s, vr3, state, 0.1, 30, replay=log)
    assert first == second
    s.freeFMUState(saved)


def test_reset_restores_the_state_right_after_instantiation(make_slave3, vr3):
    a = make_slave3().slave
    start(a, vr3)
    first, _ = drive(a, vr3, np.array([0.3, 0, 0, 0]), 0.0, 100)
    a.reset()
    start(a, vr3)
    second, _ = drive(a, vr3, np.array([0.3, 0, 0, 0]), 0.0, 100)
    assert first == second


def test_two_instances_in_one_process_are_independent(make_slave3, vr3):
    alone = []
    for x1_0 in (0.3, -0.2):
        s = make_slave3().slave
        start(s, vr3, x1_0=x1_0)
        alone.append(drive(s, vr3, np.array([x1_0, 0, 0, 0]), 0.0, 100)[0])
    a, b = make_slave3().slave, make_slave3().slave
    start(a, vr3, x1_0=0.3)
    start(b, vr3, x1_0=-0.2)
    sa, sb = np.array([0.3, 0, 0, 0]), np.array([-0.2, 0, 0, 0])
    outs_a, outs_b = [], []
    for k in range(100):
        oa, sa = drive(a, vr3, sa, k * H, 1)
        ob, sb = drive(b, vr3, sb, k * H, 1)
        outs_a += oa
        outs_b += ob
    assert outs_a == alone[0]
    assert outs_b == alone[1]
