"""One variable table, one controller: the FMI 2.0 and the FMI 3.0 FMU, run through the same
closed loop with the Python plant of reference.py, give identical outputs at every step (bit for
bit), in the estimator modes, with both acceleration sources and both network starts, with a
variable step and bounds moved between steps."""

import math

import numpy as np
import pytest

import reference as ref
from fmi3_support import *  # noqa: F401,F403  (the fixtures)

OUT = ["u", "u_prnn", "u_qp", "phi", "S1", "S2", "V", "theta1_hat", "theta2_hat", "theta3_hat",
       "d_hat"]
INPUTS = ["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot"]


class Fmi2:
    def __init__(self, slave):
        self.s = slave

    def init(self, reals, ints):
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        if ints:
            self.s.setInteger(list(ints), list(ints.values()))
        self.s.setReal(list(reals), list(reals.values()))
        self.s.exitInitializationMode()

    def set(self, refs, values):
        self.s.setReal(refs, values)

    def get(self, refs):
        return self.s.getReal(refs)

    def step(self, t, h):
        self.s.doStep(t, h)


class Fmi3:
    def __init__(self, slave):
        self.s = slave

    def init(self, reals, ints):
        self.s.enterInitializationMode(startTime=0.0)
        if ints:
            self.s.setInt64(list(ints), list(ints.values()))
        self.s.setFloat64(list(reals), list(reals.values()))
        self.s.exitInitializationMode()

    def set(self, refs, values):
        self.s.setFloat64(refs, values)

    def get(self, refs):
        return self.s.getFloat64(refs)

    def step(self, t, h):
        assert self.s.doStep(t, h) == (False, False, False, t + h)


def closed_loop(fmu, vr, mode, source, phi_start, steps=1500):
    """Tracking a sine from 0.3 rad with a wrong model under a sine and a step disturbance; h
    alternates between 1 and 2 ms, the bounds move at 0.6 s; returns the outputs per step."""
    ints = {} if mode is None else {vr["rls_mode"]: mode, vr["acceleration_source"]: source,
                                    vr["phi_start"]: phi_start}
    fmu.init({vr["x1"]: 0.3, vr["m_c"]: 1.5, vr["l"]: 0.4, vr["u_min"]: -8.0, vr["u_max"]: 6.0},
             ints)
    in_vrs = [vr[n] for n in INPUTS]
    out_vrs = [vr[n] for n in OUT]
    state = np.array([0.3, 0.0, 0.0, 0.0])
    x2_dot = 0.0
    t = 0.0
    outputs = []
    for k in range(steps):
        a = math.pi / 30
        fmu.set(in_vrs, [state[0], state[1], x2_dot, a * math.sin(t), a * math.cos(t),
                         -a * math.sin(t)])
        if k == 400:
            fmu.set([vr["u_min"], vr["u_max"]], [-4.0, 4.0])
        out = fmu.get(out_vrs)
        outputs.append(out)
        h = 1e-3 if k % 3 else 2e-3
        d = 0.1 * math.sin(2 * t) + (1.0 if t > 0.8 else 0.0)
        state = ref.rk4(state, out[0], d, h)
        x2_dot = ref.pole_derivative(state, out[0], d)[1]
        fmu.step(t, h)
        t += h
    return outputs


@pytest.mark.parametrize("mode, source, phi_start", [
    (0, 0, 1), (None, None, None),  # off, and the defaults (no enumeration set)
    (3, 0, 1), (1, 0, 1), (2, 0, 1), (3, 1, 1), (2, 1, 0), (0, 0, 0),
])
def test_fmi2_and_fmi3_give_identical_outputs_at_every_step(make_slave, vr, make_slave3, vr3,
                                                           mode, source, phi_start):
    # The same value references in both (test_fmi3_validation checks the XMLs).
    assert vr == {n: r for n, r in vr3.items() if n in vr}
    two = closed_loop(Fmi2(make_slave().slave), vr, mode, source, phi_start)
    three = closed_loop(Fmi3(make_slave3().slave), vr3, mode, source, phi_start)
    assert len(two) == len(three) == 1500
    for k, (a, b) in enumerate(zip(two, three)):
        assert a == b, (k, a, b)
    # The loop exercised what it should: the bound was hit, the estimator moved (when on).
    u = np.array([o[0] for o in two])
    assert np.max(np.abs(u)) >= 4.0
    if mode != 0:  # None: the default, the informed estimator
        assert two[-1][OUT.index("theta3_hat")] != two[0][OUT.index("theta3_hat")]


def test_the_default_mode_is_the_same_in_both(make_slave, vr, make_slave3, vr3):
    a, b = make_slave().slave, make_slave3().slave
    a.setupExperiment(startTime=0.0)
    a.enterInitializationMode()
    b.enterInitializationMode(startTime=0.0)
    names = ["rls_mode", "acceleration_source", "phi_start", "force_source"]
    assert a.getInteger([vr[n] for n in names]) == b.getInt64([vr3[n] for n in names]) \
        == [5, 0, 1, 0]
