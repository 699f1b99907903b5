"""PrnnAbc stepped through fmpy's low-level API against an analytic cart-pole written here in
Python (reference.rk4): the project's regulation and tracking requirements."""

import math

import numpy as np
import pytest

import reference as ref

H = 1e-3


def run(make_slave, vr, x1_0, bound, t_end, amplitude=0.0, omega=1.0):
    s = make_slave().slave
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setInteger([vr["rls_mode"]], [0])
    s.setReal([vr["u_min"], vr["u_max"], vr["x1"]], [-bound, bound, x1_0])
    s.exitInitializationMode()
    state = np.array([x1_0, 0.0, 0.0, 0.0])
    in_vrs = [vr[n] for n in ["x1", "x2", "x1d", "x1d_dot", "x1d_ddot"]]
    n = int(round(t_end / H))
    times, errors, forces = [], [], []
    for k in range(n + 1):
        t = k * H
        x1d = amplitude * math.sin(omega * t)
        x1d_dot = amplitude * omega * math.cos(omega * t)
        x1d_ddot = -amplitude * omega * omega * math.sin(omega * t)
        s.setReal(in_vrs, [state[0], state[1], x1d, x1d_dot, x1d_ddot])
        (u,) = s.getReal([vr["u"]])
        times.append(t)
        errors.append(state[0] - x1d)
        forces.append(u)
        if k == n:
            break
        state = ref.rk4(state, u, 0.0, H)
        s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
    return np.array(times), np.array(errors), np.array(forces)


def settling_time(times, errors):
    band = 0.02 * abs(errors[0])
    outside = np.nonzero(np.abs(errors) > band)[0]
    return times[outside[-1] + 1] if len(outside) else 0.0


@pytest.mark.parametrize("x1_0, bound", [(0.2, 10.0), (0.5, 10.0), (1.0, 30.0)])
def test_regulation_settles_in_two_seconds_without_overshoot(make_slave, vr, x1_0, bound):
    times, errors, forces = run(make_slave, vr, x1_0, bound, 4.0)
    assert settling_time(times, errors) < 2.0
    overshoot = max(0.0, -errors.min() / x1_0) * 100
    assert overshoot < 1.0
    assert np.all(np.abs(forces) <= bound)
    # The bound is actually used from the larger angles.
    if x1_0 >= 0.5:
        assert np.max(np.abs(forces)) == bound


def test_tracking_slow_sine_with_four_newtons(make_slave, vr):
    times, errors, forces = run(make_slave, vr, 0.0, 4.0, 10.0, amplitude=math.pi / 30)
    rms = math.sqrt(np.mean(errors[times >= 5.0] ** 2))
    assert rms < 1e-3
    assert np.all(np.abs(forces) <= 4.0)
