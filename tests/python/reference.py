"""An independent NumPy/SciPy implementation of the PRNN-ABC equations, written from the paper
and its errata (not from the Rust code): the model A, B (eq. 1-3), the backstepping terms
(eq. 4-18), the QP (eq. 19-23) and the network ODE (eq. 31-32, errata 6-9), the last integrated
numerically with event location at the projection's kinks."""

import math
import struct

import numpy as np
from scipy.integrate import solve_ivp

DEFAULTS = dict(
    c1=5.0, c2=5.0, T=1.0, R=0.01, prnn_rate=1000.0, u_min=-10.0, u_max=10.0,
    g=9.8, m_c=1.0, m=0.1, l=0.5,
)

# The estimator's defaults, as the FMU documents them: rls_mode = informed (5) and
# force_source = command (0; 1 is input, the measured force u_applied).
DEFAULT_RLS_MODE = 5
FORCE_COMMAND, FORCE_INPUT = 0, 1
DEFAULT_FORCE_SOURCE = FORCE_COMMAND
# Inputs are clamped to +-INPUT_LIMIT before use (the FMU's documented saturation).
INPUT_LIMIT = 1e100


def theta_of(m_c, m, l):
    """theta = [m / (m_c + m), 1 / l, 1 / (l (m_c + m))] of a model (eq. 33)."""
    return np.array([m / (m_c + m), 1.0 / l, 1.0 / (l * (m_c + m))])


def model_ab(x1, x2, g, m_c, m, l):
    """A and B of eq. 3 in the paper's own form."""
    mt = m_c + m
    s, c = math.sin(x1), math.cos(x1)
    den = l * (4.0 / 3.0 - m * c * c / mt)
    a = (g * s - m * l * x2 * x2 * c * s / mt) / den
    b = (c / mt) / den
    return a, b


def terms(p, x1, x2, x1d, x1d_dot, x1d_ddot):
    """S1, S2, V, E, P, Q and the clipped QP solution."""
    a, b = model_ab(x1, x2, p["g"], p["m_c"], p["m"], p["l"])
    s1 = x1 - x1d
    s2 = x2 - x1d_dot + p["c1"] * s1
    e = a - x1d_ddot + (p["c1"] + p["c2"]) * s2 + (1.0 - p["c1"] ** 2) * s1
    P = p["T"] * b * e
    Q = p["T"] * b * b + p["R"]
    u_qp = min(max(-P / Q, p["u_min"]), p["u_max"])
    scale = abs(a) + abs(x1d_ddot) + abs((p["c1"] + p["c2"]) * s2) + abs((1 - p["c1"] ** 2) * s1)
    return dict(S1=s1, S2=s2, V=0.5 * s1 * s1 + 0.5 * s2 * s2, E=e, P=P, Q=Q, u_qp=u_qp,
                B=b, scale=scale)


def prnn_rhs(phi, P, Q, u_min, u_max, lam):
    u = (phi - P) / Q
    return lam * (min(max(u - phi, u_min), u_max) - u)


def prnn_equilibrium(P, Q, u_min, u_max):
    return Q * min(max(-P / Q, u_min), u_max) + P


def prnn_flow(phi0, P, Q, u_min, u_max, lam, h):
    """phi(h) of the network ODE with P, Q frozen, by DOP853 restarted at every kink."""
    def w(phi):
        return (phi - P) / Q - phi

    def ev_lo(t, y):
        return w(y[0]) - u_min

    def ev_hi(t, y):
        return w(y[0]) - u_max

    ev_lo.terminal = ev_hi.terminal = True
    t, phi = 0.0, float(phi0)
    for _ in range(5):
        if t >= h:
            break
        sol = solve_ivp(lambda _t, y: [prnn_rhs(y[0], P, Q, u_min, u_max, lam)], (t, h), [phi],
                        method="DOP853", rtol=1e-13, atol=1e-14 * (1 + abs(phi)),
                        events=[ev_lo, ev_hi])
        phi = sol.y[0, -1]
        if sol.status == 1:
            # Stopped at a kink: step just past it so the event does not fire again at once.
            t = sol.t[-1]
            tiny = min(1e-12 * h, h - t)
            phi += tiny * prnn_rhs(phi, P, Q, u_min, u_max, lam)
            t += tiny
        else:
            t = h
    return phi


def pole_derivative(state, u, d, g=9.8, m_c=1.0, m=0.1, l=0.5):
    """The cart-pole (x1, x2, xc, vc)' for force u and disturbance d (rad/s^2)."""
    x1, x2, xc, vc = state
    a, b = model_ab(x1, x2, g, m_c, m, l)
    x2_dot = a + b * u + d
    mt = m_c + m
    xc_dd = (u + m * l * (x2_dot * math.cos(x1) - x2 * x2 * math.sin(x1))) / mt
    return np.array([x2, x2_dot, vc, xc_dd]), x2_dot


def rk4(state, u, d, h, **params):
    f = lambda s: pole_derivative(s, u, d, **params)[0]
    k1 = f(state)
    k2 = f(state + 0.5 * h * k1)
    k3 = f(state + 0.5 * h * k2)
    k4 = f(state + h * k3)
    return state + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


# The FMU computes sine and cosine with the fdlibm polynomials (through musl and Rust's libm
# crate) on every platform, so that its results do not depend on the C library. On
# |x| <= pi/4, where the pole stays in the estimator tests, they need no argument reduction and are
# written out here from fdlibm's published kernels (__kernel_sin, __kernel_cos). They differ from
# the host's math.sin and math.cos by at most an ulp; the estimator tests compare at 1e-9, and an ulp
# of a regressor grows past that in the ill-conditioned directions of an RLS with forgetting. Beyond
# pi/4 the host's functions are used.

_S = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
      2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
_C = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
      -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)


def _high_word(x):
    return (struct.unpack("<Q", struct.pack("<d", x))[0] >> 32) & 0x7FFFFFFF


def sin(x):
    """Sine as the FMU computes it (fdlibm's kernel on |x| <= pi/4)."""
    ix = _high_word(x)
    if ix > 0x3FE921FB:
        return math.sin(x)
    if ix < 0x3E500000:
        return x
    z = x * x
    w = z * z
    r = _S[1] + z * (_S[2] + z * _S[3]) + z * w * (_S[4] + z * _S[5])
    return x + z * x * (_S[0] + z * r)


def cos(x):
    """Cosine as the FMU computes it (fdlibm's kernel on |x| <= pi/4)."""
    ix = _high_word(x)
    if ix > 0x3FE921FB:
        return math.cos(x)
    if ix < 0x3E46A09E:
        return 1.0
    z = x * x
    w = z * z
    r = z * (_C[0] + z * (_C[1] + z * _C[2])) + w * w * (_C[3] + z * (_C[4] + z * _C[5]))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + z * r)


# The estimator (paper eq. 35-40 with ERRATA 13-16, B.6, B.7), written from the paper, the errata
# and docs/estimator.md's description of the modes, with plain NumPy arrays.

def rls_regressor(y, x1, x2, u, g):
    """Pi of eq. 35-36 (ERRATA 13-14) for the acceleration y at state (x1, x2) under force u."""
    s, c = sin(x1), cos(x1)
    return np.array([0.75 * (y * c * c - x2 * x2 * c * s), 0.75 * g * s, 0.75 * c * u])


class Estimator:
    """RLS in mode 0 (off), 1 (paper: all three parameters, ERRATA 15-16 with forgetting mu),
    2 (robust: theta1 frozen, theta2 and theta3 projected onto their boxes, trace of M at most its
    initial value), 3 (robust plus the disturbance d as a fourth parameter with regressor
    1 - 3/4 theta1 cos^2 x1 and a random walk of variance rate q: M_dd += q h before each update)
    or 4 (the disturbance of mode 3 alone: theta held at the model, trace of M at most p0),
    or 5 (informed: theta2, theta3 from a Kalman filter of [theta2, theta3, d_i] with the prior
    N(theta0, (rho theta0)^2) for the parameters and N(0, p0) for d_i, measurement variance
    sigma^2, a random walk of d_i with variance rate q_i, and a jump test that raises the variance
    of d_i by (e^2 - kappa^2 S) / pi_d^2, at most to p0, when e^2 > kappa^2 S; sigma^2 is the larger of
    the given sigma^2 and the mean square of the second difference of y over 6, a running mean
    over the first samples and an exponential one over 0.5 s after; then the mode-4 update of d
    at the new theta; across the identification update the law's d keeps its offset from d_i:
    o = d - d_i before it, d = d_i + o after it, and then the mode-4 update of d runs).

    The regressor's force for the step that ended at a sample is the force_source's: the command
    u given with the previous sample (FORCE_COMMAND, the default), or the measured u_applied given
    with this sample (FORCE_INPUT), the command again when u_applied is not finite (counted in
    `substituted`).

    The state is z = [theta1, theta2, theta3, d] with covariance M (4x4); mode 5 also has the
    identification filter's w = [theta2, theta3, d_i] with covariance W (3x3)."""

    def __init__(self, mode=DEFAULT_RLS_MODE, theta0=None, p0=100.0, mu=1.0, q=1.0, g=9.8,
                 box2=(0.1, 20.0), box3=(0.01, 100.0), sigma=0.03, rho=0.5, q_i=0.01, kappa=4.0,
                 force_source=DEFAULT_FORCE_SOURCE):
        if theta0 is None:
            theta0 = theta_of(DEFAULTS["m_c"], DEFAULTS["m"], DEFAULTS["l"])
        self.mode, self.mu, self.q, self.g = mode, mu, q, g
        self.force_source = force_source
        self.substituted = 0  # updates with FORCE_INPUT whose u_applied was not finite
        self.box2, self.box3 = box2, box3
        self.p0, self.sigma, self.q_i, self.kappa = p0, sigma, q_i, kappa
        self.z = np.array([theta0[0], theta0[1], theta0[2], 0.0])
        adapted = {0: [0, 0, 0, 0], 1: [1, 1, 1, 0], 2: [0, 1, 1, 0], 3: [0, 1, 1, 1],
                   4: [0, 0, 0, 1], 5: [0, 0, 0, 1]}[mode]
        self.M = np.diag(np.array(adapted, dtype=float) * p0)
        self.max_trace = np.trace(self.M)
        self.d_i = 0.0
        self.W = np.diag([(rho * theta0[1]) ** 2, (rho * theta0[2]) ** 2, p0])
        self.ys = [0.0, 0.0]  # the last two acceleration samples, the newer last
        self.seen = 0  # samples the identification filter has seen
        self.dd_ms = 0.0  # mean square of their second difference
        self.prev = None
        self.capped = 0  # updates at which the trace bound acted
        self.jumps = 0  # updates at which the jump test raised the variance of d_i

    def sample(self, x1, x2, x2_dot, u, h, measured, u_applied=math.nan, force_source=None):
        """Feeds the sample at a communication point: the state (x1, x2), the measured
        acceleration x2_dot, the force u applied from this point on and the step h that follows.
        The update uses the step that ended here (ERRATA B.6): the finite difference of x2 with
        the regressor at the midpoint, or the measured x2_dot at the current state, both with the
        force held over that step: the command u of the previous sample, or with force_source
        FORCE_INPUT (this call's, else the estimator's) the measured u_applied of this sample
        when it is finite."""
        source = self.force_source if force_source is None else force_source
        if self.prev is not None:
            px1, px2, pu, ph = self.prev
            force = pu
            if source == FORCE_INPUT:
                if math.isfinite(u_applied):
                    force = min(max(u_applied, -INPUT_LIMIT), INPUT_LIMIT)
                else:
                    self.substituted += 1
            if measured:
                y, rx1, rx2 = x2_dot, x1, x2
            else:
                y, rx1, rx2 = (x2 - px2) / ph, 0.5 * (x1 + px1), 0.5 * (x2 + px2)
            self._update(y, rls_regressor(y, rx1, rx2, force, self.g), rx1, ph)
        self.prev = (x1, x2, u, h)

    def _noise_variance(self, y, h):
        """The noise variance for the sample y: max(sigma^2, mean((y_k - 2 y_k-1 + y_k-2)^2) / 6),
        the mean running over the first samples and exponential over 0.5 s after them."""
        r = self.sigma ** 2
        if self.seen >= 2:
            dd = y - 2.0 * self.ys[1] + self.ys[0]
            a = max(h / 0.5, 1.0 / (self.seen - 1))
            self.dd_ms += a * (dd * dd - self.dd_ms)
            r = max(r, self.dd_ms / 6.0)
        self.ys = [self.ys[1], y]
        self.seen += 1
        return r

    def _identify(self, y, pi, pi_d, h):
        phi = np.array([pi[1], pi[2], pi_d])
        e = y - pi @ self.z[:3] - pi_d * self.d_i
        r = self._noise_variance(y, h)
        W = self.W.copy()
        W[2, 2] += self.q_i * h
        S = r + phi @ W @ phi
        if e * e > self.kappa ** 2 * S:
            raised = min(W[2, 2] + (e * e - self.kappa ** 2 * S) / pi_d ** 2, self.p0)
            if raised > W[2, 2]:
                W[2, 2] = raised
                S = r + phi @ W @ phi
                self.jumps += 1
        gain = W @ phi / S
        w = np.array([self.z[1], self.z[2], self.d_i]) + gain * e
        self.W = W - np.outer(gain, phi @ W)
        self.z[1] = min(max(w[0], self.box2[0]), self.box2[1])
        self.z[2] = min(max(w[1], self.box3[0]), self.box3[1])
        self.d_i = w[2]

    def _update(self, y, pi, x1, h):
        if self.mode == 0:
            return
        phi = np.append(pi, 1.0 - 0.75 * self.z[0] * cos(x1) ** 2)
        if self.mode == 5:
            # The law's d keeps its offset from the identification filter's d_i.
            offset = self.z[3] - self.d_i
            self._identify(y, pi, phi[3], h)
            self.z[3] = self.d_i + offset
        M = self.M.copy()
        if self.mode in (3, 4, 5):
            M[3, 3] += self.q * h
        e = y - phi @ self.z
        gain = M @ phi / (self.mu + phi @ M @ phi)
        z = self.z + gain * e
        M = (M - np.outer(gain, phi @ M)) / self.mu
        if self.mode in (2, 3, 5):
            z[1] = min(max(z[1], self.box2[0]), self.box2[1])
            z[2] = min(max(z[2], self.box3[0]), self.box3[1])
        if self.mode >= 2:
            tr = np.trace(M)
            if tr > self.max_trace:
                M *= self.max_trace / tr
                self.capped += 1
        self.z, self.M = z, M
