"""The FMU's outputs and network flow against the independent implementation in reference.py,
for many random inputs and parameter sets (RLS off)."""

import math

import numpy as np
import pytest
from fmpy import simulate_fmu

import reference as ref

INPUTS = ["x1", "x2", "x1d", "x1d_dot", "x1d_ddot"]
OUTPUTS = ["u", "u_prnn", "u_qp", "phi", "S1", "S2", "V"]


def random_case(rng):
    u_max = rng.uniform(1.0, 30.0)
    p = dict(
        c1=rng.uniform(1, 10), c2=rng.uniform(1, 10), T=rng.uniform(0.5, 5),
        R=10 ** rng.uniform(-3, -1), prnn_rate=10 ** rng.uniform(2, 3.7),
        u_min=-u_max * rng.uniform(0.5, 1.5), u_max=u_max,
        g=9.8, m_c=rng.uniform(0.5, 2), m=rng.uniform(0.05, 0.5), l=rng.uniform(0.2, 1.0),
    )
    return p


def random_inputs(rng):
    return dict(x1=rng.uniform(-1.2, 1.2), x2=rng.uniform(-3, 3), x1d=rng.uniform(-0.3, 0.3),
                x1d_dot=rng.uniform(-1, 1), x1d_ddot=rng.uniform(-2, 2))


def set_values(slave, vr, values):
    names = list(values)
    slave.setReal([vr[n] for n in names], [values[n] for n in names])


def get_outputs(slave, vr):
    return dict(zip(OUTPUTS, slave.getReal([vr[n] for n in OUTPUTS])))


def close(a, b, rtol, atol):
    return abs(a - b) <= atol + rtol * abs(b)


def check_outputs(out, p, inputs, phi_expected):
    t = ref.terms(p, **inputs)
    atol = 1e-13 * (1 + t["scale"])
    assert close(out["S1"], t["S1"], 1e-12, 1e-15)
    assert close(out["S2"], t["S2"], 1e-12, 1e-14 * (1 + abs(p["c1"] * t["S1"])))
    assert close(out["V"], t["V"], 1e-12, 1e-14)
    # u_qp = clip(-T B E / (T B^2 + R)): relative 1e-12 of the scale of the terms of E.
    assert close(out["u_qp"], t["u_qp"], 1e-12, atol * abs(t["B"]) * p["T"] / t["Q"])
    assert close(out["phi"], phi_expected, 1e-10, 1e-10 * (1 + abs(t["P"])))
    # u_prnn = (phi - P)/Q (eq. 32) and u is its projection onto [u_min, u_max].
    u_prnn = (out["phi"] - t["P"]) / t["Q"]
    assert close(out["u_prnn"], u_prnn, 1e-10, 1e-10 * (1 + abs(t["P"]) / t["Q"]))
    assert out["u"] == min(max(out["u_prnn"], p["u_min"]), p["u_max"])
    return t


@pytest.mark.parametrize("seed", range(40))
def test_outputs_and_network_flow_match_the_independent_equations(make_slave, vr, seed):
    rng = np.random.default_rng(seed)
    p = random_case(rng)
    phi_start = int(seed % 2)
    s = make_slave().slave
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    set_values(s, vr, p)
    s.setInteger([vr["rls_mode"], vr["phi_start"]], [0, phi_start])
    inputs = random_inputs(rng)
    set_values(s, vr, inputs)
    s.exitInitializationMode()

    t0 = ref.terms(p, **inputs)
    phi = ref.prnn_equilibrium(t0["P"], t0["Q"], p["u_min"], p["u_max"]) if phi_start else 0.0
    check_outputs(get_outputs(s, vr), p, inputs, phi)

    time = 0.0
    for _ in range(3):
        h = rng.uniform(1e-4, 5e-3)
        t = ref.terms(p, **inputs)
        phi = ref.prnn_flow(phi, t["P"], t["Q"], p["u_min"], p["u_max"], p["prnn_rate"], h)
        s.doStep(currentCommunicationPoint=time, communicationStepSize=h)
        time += h
        # New inputs and, sometimes, new tunable bounds for the next interval.
        inputs = random_inputs(rng)
        set_values(s, vr, inputs)
        if rng.uniform() < 0.5:
            p["u_max"] = rng.uniform(1.0, 30.0)
            p["u_min"] = -rng.uniform(1.0, 30.0)
            set_values(s, vr, {"u_min": p["u_min"], "u_max": p["u_max"]})
        check_outputs(get_outputs(s, vr), p, inputs, phi)


def test_network_starts_at_zero_and_violates_the_bound_when_the_paper_says_so(make_slave, vr):
    """ERRATA B.1: with phi(0) = 0 the first raw output is the unconstrained -P/Q."""
    s = make_slave().slave
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setInteger([vr["rls_mode"], vr["phi_start"]], [0, 0])
    set_values(s, vr, {"x1": 0.5})
    s.exitInitializationMode()
    out = get_outputs(s, vr)
    t = ref.terms(ref.DEFAULTS, 0.5, 0.0, 0.0, 0.0, 0.0)
    # Leaning towards -x needs a push towards -x beyond the bound.
    assert -t["P"] / t["Q"] < -10
    assert close(out["u_prnn"], -t["P"] / t["Q"], 1e-12, 1e-12)
    assert out["u"] == -10.0 and out["u_qp"] == -10.0


def test_simulate_fmu_with_an_input_signal_gives_the_equations_outputs(fmu_path):
    c1 = 4.0
    signal = np.array(
        [(0.0, 0.1, 0.2, 0.0), (1.0, 0.1, 0.2, 0.0)],
        dtype=[("time", float), ("x1", float), ("x2", float), ("x1d", float)],
    )
    result = simulate_fmu(fmu_path, stop_time=0.5, output_interval=0.01, input=signal,
                          start_values={"rls_mode": 0, "c1": c1},
                          output=["u", "u_qp", "S1", "S2", "phi"])
    p = dict(ref.DEFAULTS, c1=c1)
    t = ref.terms(p, 0.1, 0.2, 0.0, 0.0, 0.0)
    assert len(result) == 51
    assert np.allclose(result["S1"], 0.1, rtol=0, atol=1e-15)
    assert np.allclose(result["S2"], 0.2 + c1 * 0.1, rtol=1e-14)
    # The constraint is inactive: the warm-started network rests at phi = 0 and u = -P/Q.
    assert -10 < t["u_qp"] < 10
    assert np.allclose(result["phi"], 0.0, atol=1e-12)
    assert np.allclose(result["u"], t["u_qp"], rtol=1e-12)
    assert np.allclose(result["u_qp"], t["u_qp"], rtol=1e-12)


def test_u_does_not_depend_on_x2_dot_but_the_measured_estimator_uses_it(make_slave, vr):
    def run(source, x2_dot):
        s = make_slave().slave
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setInteger([vr["acceleration_source"]], [source])
        s.setReal([vr["x1"], vr["m_c"]], [0.2, 1.5])
        s.exitInitializationMode()
        outs = []
        for k in range(3):
            s.setReal([vr["x1"], vr["x2"], vr["x2_dot"]], [0.2 - 0.01 * k, -0.1 * k, x2_dot])
            outs.append(s.getReal([vr["u"], vr["theta3_hat"]]))
            s.doStep(k * 1e-3, 1e-3)
        return outs

    # Finite differences: x2_dot is ignored entirely.
    assert run(0, 0.0) == run(0, 123.0)
    # Measured: the estimate after the second step follows x2_dot, but u at the same point
    # (computed before that update) does not.
    a, b = run(1, 0.0), run(1, 123.0)
    assert a[1][0] == b[1][0]
    assert a[2][1] != b[2][1]
