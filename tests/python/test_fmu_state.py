"""FMU state: get/set and serialize/deserialize restore everything, reset restores the state
right after instantiation, and instances in one process are independent."""

import math

import numpy as np

import reference as ref

H = 1e-3
OUT = ["u", "u_prnn", "u_qp", "phi", "S1", "S2", "V", "theta1_hat", "theta2_hat", "theta3_hat"]


def start(slave, vr, x1_0=0.3, m_c=1.5):
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    # Robust RLS with a wrong model, so that the estimator state matters.
    slave.setReal([vr["x1"], vr["m_c"]], [x1_0, m_c])
    slave.exitInitializationMode()


def drive(slave, vr, state, t0, steps, inputs_log=None, replay=None):
    """Closes the loop with the Python plant from `state` at time t0; returns outputs per step."""
    in_vrs = [vr[n] for n in ["x1", "x2", "x1d", "x1d_dot", "x1d_ddot"]]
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
        slave.setReal(in_vrs, inp)
        out = slave.getReal(out_vrs)
        outputs.append(out)
        state = ref.rk4(state, out[0], 0.1 * math.sin(2 * t), H)
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=H)
    return outputs, state


def test_get_step_set_step_again_is_identical(make_slave, vr):
    s = make_slave().slave
    start(s, vr)
    _, state = drive(s, vr, np.array([0.3, 0, 0, 0]), 0.0, 200)
    saved = s.getFMUstate()
    log = []
    first, _ = drive(s, vr, state, 0.2, 100, inputs_log=log)
    s.setFMUstate(saved)
    second, _ = drive(s, vr, state, 0.2, 100, replay=log)
    assert first == second
    s.freeFMUstate(saved)


def test_serialized_state_continues_bit_identically_in_another_instance(make_slave, vr):
    a = make_slave("a").slave
    start(a, vr)
    _, state = drive(a, vr, np.array([0.3, 0, 0, 0]), 0.0, 150)
    saved = a.getFMUstate()
    blob = a.serializeFMUstate(saved)
    log = []
    first, _ = drive(a, vr, state, 0.15, 100, inputs_log=log)

    b = make_slave("b").slave
    restored = b.deSerializeFMUstate(blob)
    b.setFMUstate(restored)
    second, _ = drive(b, vr, state, 0.15, 100, replay=log)
    assert first == second
    a.freeFMUstate(saved)
    b.freeFMUstate(restored)


def test_reset_restores_the_state_right_after_instantiation(make_slave, vr):
    a = make_slave().slave
    start(a, vr)
    first, _ = drive(a, vr, np.array([0.3, 0, 0, 0]), 0.0, 100)
    a.reset()
    start(a, vr)
    second, _ = drive(a, vr, np.array([0.3, 0, 0, 0]), 0.0, 100)
    assert first == second


def test_two_instances_in_one_process_are_independent(make_slave, vr):
    alone = []
    for x1_0 in (0.3, -0.2):
        s = make_slave().slave
        start(s, vr, x1_0=x1_0)
        alone.append(drive(s, vr, np.array([x1_0, 0, 0, 0]), 0.0, 100)[0])

    a, b = make_slave().slave, make_slave().slave
    start(a, vr, x1_0=0.3)
    start(b, vr, x1_0=-0.2)
    sa, sb = np.array([0.3, 0, 0, 0]), np.array([-0.2, 0, 0, 0])
    outs_a, outs_b = [], []
    for k in range(100):
        oa, sa = drive(a, vr, sa, k * H, 1)
        ob, sb = drive(b, vr, sb, k * H, 1)
        outs_a += oa
        outs_b += ob
    assert outs_a == alone[0]
    assert outs_b == alone[1]
