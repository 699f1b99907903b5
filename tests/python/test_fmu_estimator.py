"""The FMU's estimator step by step against the independent one of reference.py: the FMU runs in
closed loop with the Python plant (reference.rk4), and at every communication point the
estimates theta*_hat and d_hat it outputs are compared with those of reference.Estimator fed the
same samples (x1, x2, the measured acceleration, u), in every estimator mode and with both
acceleration sources."""

import math

import numpy as np
import pytest

import reference as ref

H = 1e-3
# The controller's model: m_c, m and l 1.5 times the plant's (the defaults).
MODEL = dict(m_c=1.5, m=0.15, l=0.75)


def theta_of(m_c, m, l):
    return np.array([m / (m_c + m), 1.0 / l, 1.0 / (l * (m_c + m))])


CASES = [(mode, source, 1.0, 0.0) for mode in [0, 1, 2, 3, 4, 5] for source in [0, 1]]
# With forgetting the covariance grows in the directions without excitation, so the trace bound
# of the projecting modes acts.
CASES += [(2, 0, 0.98, 0.0), (3, 0, 0.995, 0.0), (3, 1, 0.995, 0.0)]
# Noise on the measured acceleration, which the informed mode estimates.
CASES += [(3, 1, 1.0, 0.3), (5, 1, 1.0, 0.3)]


@pytest.mark.parametrize("mode, source, mu, noise", CASES)
def test_estimates_match_the_reference_estimator_at_every_step(make_slave, vr, mode, source, mu,
                                                               noise):
    s = make_slave().slave
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setInteger([vr["rls_mode"], vr["acceleration_source"]], [mode, source])
    s.setReal([vr[k] for k in MODEL] + [vr["u_min"], vr["u_max"], vr["x1"], vr["rls_forgetting"]],
              list(MODEL.values()) + [-4.0, 4.0, 0.2, mu])
    s.exitInitializationMode()
    est = ref.Estimator(mode, theta_of(**MODEL), mu=mu)
    state = np.array([0.2, 0.0, 0.0, 0.0])
    in_vrs = [vr[n] for n in ["x1", "x2", "x2_dot", "x1d", "x1d_dot", "x1d_ddot"]]
    out_vrs = [vr[n] for n in ["u", "theta1_hat", "theta2_hat", "theta3_hat", "d_hat"]]
    amp, u_prev, d_prev = math.pi / 30, 0.0, 0.0
    z0, moved = est.z.copy(), 0.0
    rng = np.random.default_rng(7)
    raised = 0  # samples at which the noise estimate exceeds rls_noise
    for k in range(3001):
        t = k * H
        # The acceleration under the force and disturbance held over the last step.
        _, x2_dot = ref.pole_derivative(state, u_prev, d_prev)
        x2_dot += noise * rng.standard_normal()
        s.setReal(in_vrs, [state[0], state[1], x2_dot, amp * math.sin(t), amp * math.cos(t),
                           -amp * math.sin(t)])
        u, *fmu_z = s.getReal(out_vrs)
        # The FMU's outputs at t reflect every sample before t; the reference has seen the same.
        np.testing.assert_allclose(fmu_z, est.z, rtol=1e-9, atol=1e-12,
                                   err_msg=f"mode {mode}, source {source}, t = {t}")
        moved = max(moved, np.max(np.abs(np.array(fmu_z) - z0)))
        est.sample(state[0], state[1], x2_dot, u, H, measured=source == 1)
        raised += est.dd_ms / 6.0 > est.sigma ** 2
        d = 0.5 if t >= 1.0 else 0.1 * math.sin(2 * t)
        if mode == 5 and t >= 2.0:
            # Once the parameters are known, a step the jump test must see.
            d = 2.5
        state = ref.rk4(state, u, d, H)
        u_prev, d_prev = u, d
        s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
    # The comparison is not between two frozen estimators.
    if mode == 0:
        assert moved == 0.0
    else:
        assert moved > 1e-2
    if mu < 1.0:
        assert est.capped > 0
    # A step of d passes the informed mode's jump test; with noise its estimate is above the
    # floor rls_noise most of the time.
    if mode == 5:
        assert est.jumps > 0
        if noise > 0:
            assert raised > 2500


@pytest.mark.parametrize("mode", [None, 3, 4, 5])
def test_the_disturbance_modes_estimate_a_constant_disturbance(make_slave, vr, mode):
    """d_hat of the default mode (5, informed) and of modes 3, 4 and 5 set explicitly follows a
    constant d with the exact model, in rad/s^2."""
    s = make_slave().slave
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    if mode is None:
        (default,) = s.getInteger([vr["rls_mode"]])
        assert default == ref.DEFAULT_RLS_MODE == 5
    else:
        s.setInteger([vr["rls_mode"]], [mode])
    s.exitInitializationMode()
    state = np.array([0.0, 0.0, 0.0, 0.0])
    in_vrs = [vr[n] for n in ["x1", "x2", "x1d", "x1d_dot", "x1d_ddot"]]
    amp = math.pi / 30
    for k in range(8001):
        t = k * H
        s.setReal(in_vrs, [state[0], state[1], amp * math.sin(t), amp * math.cos(t),
                           -amp * math.sin(t)])
        u, d_hat, s1 = s.getReal([vr["u"], vr["d_hat"], vr["S1"]])
        state = ref.rk4(state, u, 1.0, H)
        s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
    assert abs(d_hat - 1.0) < 0.05
    assert abs(s1) < 1e-3
