"""The FMI 3.0 FMU's outputs and network flow against the independent implementation in
reference.py (as test_fmu_equations.py does for FMI 2.0), and fmpy's simulate_fmu on it."""

import numpy as np
import pytest
from fmpy import simulate_fmu

import reference as ref
from fmi3_support import *  # noqa: F401,F403  (the fixtures)
from test_fmu_equations import OUTPUTS, check_outputs, close, random_case, random_inputs


def set_values(slave, vr, values):
    names = list(values)
    slave.setFloat64([vr[n] for n in names], [values[n] for n in names])


def get_outputs(slave, vr):
    return dict(zip(OUTPUTS, slave.getFloat64([vr[n] for n in OUTPUTS])))


@pytest.mark.parametrize("seed", range(40))
def test_outputs_and_network_flow_match_the_independent_equations(make_slave3, vr3, seed):
    rng = np.random.default_rng(seed)
    p = random_case(rng)
    phi_start = int(seed % 2)
    s = make_slave3().slave
    s.enterInitializationMode(startTime=0.0)
    set_values(s, vr3, p)
    # Enumerations are accessed with fmi3SetInt64 in FMI 3.0.
    s.setInt64([vr3["rls_mode"], vr3["phi_start"]], [0, phi_start])
    inputs = random_inputs(rng)
    set_values(s, vr3, inputs)
    s.exitInitializationMode()

    t0 = ref.terms(p, **inputs)
    phi = ref.prnn_equilibrium(t0["P"], t0["Q"], p["u_min"], p["u_max"]) if phi_start else 0.0
    check_outputs(get_outputs(s, vr3), p, inputs, phi)

    time = 0.0
    for _ in range(3):
        h = rng.uniform(1e-4, 5e-3)
        t = ref.terms(p, **inputs)
        phi = ref.prnn_flow(phi, t["P"], t["Q"], p["u_min"], p["u_max"], p["prnn_rate"], h)
        # No event, no termination, no early return; the step ended at t + h.
        assert s.doStep(currentCommunicationPoint=time, communicationStepSize=h) == \
            (False, False, False, time + h)
        time += h
        inputs = random_inputs(rng)
        set_values(s, vr3, inputs)
        if rng.uniform() < 0.5:
            p["u_max"] = rng.uniform(1.0, 30.0)
            p["u_min"] = -rng.uniform(1.0, 30.0)
            set_values(s, vr3, {"u_min": p["u_min"], "u_max": p["u_max"]})
        check_outputs(get_outputs(s, vr3), p, inputs, phi)


def test_network_starts_at_zero_and_violates_the_bound_when_the_paper_says_so(make_slave3, vr3):
    """ERRATA B.1: with phi(0) = 0 the first raw output is the unconstrained -P/Q."""
    s = make_slave3().slave
    s.enterInitializationMode(startTime=0.0)
    s.setInt64([vr3["rls_mode"], vr3["phi_start"]], [0, 0])
    set_values(s, vr3, {"x1": 0.5})
    s.exitInitializationMode()
    out = get_outputs(s, vr3)
    t = ref.terms(ref.DEFAULTS, 0.5, 0.0, 0.0, 0.0, 0.0)
    assert -t["P"] / t["Q"] < -10
    assert close(out["u_prnn"], -t["P"] / t["Q"], 1e-12, 1e-12)
    assert out["u"] == -10.0 and out["u_qp"] == -10.0


def test_enumeration_start_values_are_the_declared_ones(make_slave3, md3, vr3):
    s = make_slave3().slave
    s.enterInitializationMode(startTime=0.0)
    names = ["rls_mode", "acceleration_source", "phi_start", "force_source"]
    starts = {v.name: int(v.start) for v in md3.modelVariables if v.name in names}
    # informed (5), finite_difference, warm, command.
    assert s.getInt64([vr3[n] for n in names]) == [starts[n] for n in names] == [5, 0, 1, 0]
    reals = [v for v in md3.modelVariables if v.type == "Float64" and v.start is not None]
    assert s.getFloat64([v.valueReference for v in reals]) == [float(v.start) for v in reals]


def test_simulate_fmu_with_start_values_and_an_input_signal(fmu3_path):
    c1 = 4.0
    signal = np.array(
        [(0.0, 0.1, 0.2, 0.0), (1.0, 0.1, 0.2, 0.0)],
        dtype=[("time", float), ("x1", float), ("x2", float), ("x1d", float)],
    )
    result = simulate_fmu(fmu3_path, stop_time=0.5, output_interval=0.01, input=signal,
                          start_values={"rls_mode": 0, "c1": c1},
                          output=["u", "u_qp", "S1", "S2", "phi"])
    p = dict(ref.DEFAULTS, c1=c1)
    t = ref.terms(p, 0.1, 0.2, 0.0, 0.0, 0.0)
    assert len(result) == 51
    assert np.allclose(result["time"], np.arange(51) * 0.01, rtol=0, atol=1e-12)
    assert np.allclose(result["S1"], 0.1, rtol=0, atol=1e-15)
    assert np.allclose(result["S2"], 0.2 + c1 * 0.1, rtol=1e-14)
    assert -10 < t["u_qp"] < 10
    assert np.allclose(result["phi"], 0.0, atol=1e-12)
    assert np.allclose(result["u"], t["u_qp"], rtol=1e-12)
    assert np.allclose(result["u_qp"], t["u_qp"], rtol=1e-12)


def test_simulate_fmu_applies_enumeration_start_values(fmu3_path):
    """rls_mode = 0 keeps the estimates at the model under a force that would adapt them."""
    signal = np.array([(0.0, 0.3, -0.5), (1.0, 0.1, 0.5)],
                      dtype=[("time", float), ("x1", float), ("x2", float)])
    out = ["theta2_hat", "theta3_hat", "d_hat"]
    off = simulate_fmu(fmu3_path, stop_time=0.2, output_interval=0.01, input=signal,
                       start_values={"rls_mode": 0}, output=out)
    on = simulate_fmu(fmu3_path, stop_time=0.2, output_interval=0.01, input=signal,
                      start_values={"rls_mode": 3}, output=out)
    assert np.all(off["theta2_hat"] == 1 / 0.5)
    assert np.all(off["theta3_hat"] == 1 / (0.5 * 1.1))
    assert np.all(off["d_hat"] == 0.0)
    assert np.any(on["d_hat"] != 0.0)
