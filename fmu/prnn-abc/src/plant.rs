//! The plant interface shared by the analytic model and the rigid-body plants, and the analytic
//! plant itself (RK4 with the force held over the step).

use crate::model::{CartPoleState, Dynamics, ModelParams, PoleState};

/// A cart-pole plant that a co-simulation master or a test can drive.
///
/// The force and the disturbance are held constant over each [`Plant::step`]. Readings refer to
/// the state at the end of the last step.
pub trait Plant {
    /// Sets the horizontal force on the cart along +x, in N, held until it is set again.
    fn set_force(&mut self, u: f64);
    /// Sets the disturbance that enters `x2'` directly, in rad/s^2, held until it is set again.
    fn set_disturbance(&mut self, d: f64);
    /// Advances the plant by `h` seconds.
    fn step(&mut self, h: f64);
    /// Pole angle from upright in rad, counter-clockwise positive.
    fn x1(&self) -> f64;
    /// Pole angular velocity in rad/s.
    fn x2(&self) -> f64;
    /// Measured pole angular acceleration in rad/s^2 under the force currently held.
    fn x2_dot(&self) -> f64;
    /// Cart position along +x in m.
    fn cart_position(&self) -> f64;
    /// Cart velocity along +x in m/s.
    fn cart_velocity(&self) -> f64;

    /// All four state components at once.
    fn state(&self) -> CartPoleState {
        CartPoleState {
            x1: self.x1(),
            x2: self.x2(),
            xc: self.cart_position(),
            vc: self.cart_velocity(),
        }
    }
}

/// The analytic model of [`crate::model`] integrated by classic RK4 with a fixed number of
/// substeps per [`Plant::step`].
#[derive(Debug, Clone)]
pub struct AnalyticPlant {
    /// The physical parameters of the plant (may differ from the controller's model).
    pub params: ModelParams,
    /// The current state.
    pub state: CartPoleState,
    /// RK4 substeps per step; 1 or more.
    pub substeps: u32,
    u: f64,
    d: f64,
}

impl AnalyticPlant {
    /// A plant with parameters `params` starting at `state`, with `substeps` RK4 substeps per step
    /// (at least 1 is used).
    pub fn new(params: ModelParams, state: CartPoleState, substeps: u32) -> Self {
        Self {
            params,
            state,
            substeps: substeps.max(1),
            u: 0.0,
            d: 0.0,
        }
    }

    /// The force currently held, in N.
    pub fn force(&self) -> f64 {
        self.u
    }

    /// The disturbance currently held, in rad/s^2.
    pub fn disturbance(&self) -> f64 {
        self.d
    }
}

/// One classic RK4 step of length `h` of `f` from `x`.
pub fn rk4_step(
    f: impl Fn(&CartPoleState) -> CartPoleState,
    x: &CartPoleState,
    h: f64,
) -> CartPoleState {
    let [next] = rk4_steps(|_, x| f(x), &[*x], h);
    next
}

/// [`rk4_step`] of `N` states at once, `f(i, x)` the derivative of the `i`-th: each state gets
/// the operations of [`rk4_step`] on its own numbers (the same bits), stage by stage for all
/// states together, so that the processor overlaps their chains of dependent operations.
#[inline]
pub fn rk4_steps<const N: usize>(
    f: impl Fn(usize, &CartPoleState) -> CartPoleState,
    x: &[CartPoleState; N],
    h: f64,
) -> [CartPoleState; N] {
    let add = |a: &CartPoleState, k: &CartPoleState, s: f64| CartPoleState {
        x1: a.x1 + s * k.x1,
        x2: a.x2 + s * k.x2,
        xc: a.xc + s * k.xc,
        vc: a.vc + s * k.vc,
    };
    let k1: [CartPoleState; N] = core::array::from_fn(|i| f(i, &x[i]));
    let k2: [CartPoleState; N] = core::array::from_fn(|i| f(i, &add(&x[i], &k1[i], h / 2.0)));
    let k3: [CartPoleState; N] = core::array::from_fn(|i| f(i, &add(&x[i], &k2[i], h / 2.0)));
    let k4: [CartPoleState; N] = core::array::from_fn(|i| f(i, &add(&x[i], &k3[i], h)));
    core::array::from_fn(|i| {
        let (x, k1, k2, k3, k4) = (&x[i], &k1[i], &k2[i], &k3[i], &k4[i]);
        CartPoleState {
            x1: x.x1 + h / 6.0 * (k1.x1 + 2.0 * k2.x1 + 2.0 * k3.x1 + k4.x1),
            x2: x.x2 + h / 6.0 * (k1.x2 + 2.0 * k2.x2 + 2.0 * k3.x2 + k4.x2),
            xc: x.xc + h / 6.0 * (k1.xc + 2.0 * k2.xc + 2.0 * k3.xc + k4.xc),
            vc: x.vc + h / 6.0 * (k1.vc + 2.0 * k2.vc + 2.0 * k3.vc + k4.vc),
        }
    })
}

impl AnalyticPlant {
    /// Steps `a` and `b` by `h` (s) together: each gets exactly what [`Plant::step`] would give
    /// it (the same bits), with the stages of their integrators interleaved
    /// ([`rk4_steps`]): a sweep that runs two runs in lockstep spends less time per period on
    /// the plant (measured: 1.37x the throughput of one plant at a time). Plants with different
    /// substeps are stepped one after the other.
    pub fn step_pair(a: &mut AnalyticPlant, b: &mut AnalyticPlant, h: f64) {
        if a.substeps != b.substeps {
            a.step(h);
            b.step(h);
            return;
        }
        let dt = h / f64::from(a.substeps);
        let dynamics = [Dynamics::new(&a.params), Dynamics::new(&b.params)];
        let (u, d) = ([a.u, b.u], [a.d, b.d]);
        let mut x = [a.state, b.state];
        for _ in 0..a.substeps {
            x = rk4_steps(|i, x| dynamics[i].derivative(x, u[i], d[i]), &x, dt);
        }
        [a.state, b.state] = x;
    }
}

impl Plant for AnalyticPlant {
    fn set_force(&mut self, u: f64) {
        self.u = u;
    }

    fn set_disturbance(&mut self, d: f64) {
        self.d = d;
    }

    fn step(&mut self, h: f64) {
        let dt = h / f64::from(self.substeps);
        let (dynamics, u, d) = (Dynamics::new(&self.params), self.u, self.d);
        for _ in 0..self.substeps {
            self.state = rk4_step(|x| dynamics.derivative(x, u, d), &self.state, dt);
        }
    }

    fn x1(&self) -> f64 {
        self.state.x1
    }

    fn x2(&self) -> f64 {
        self.state.x2
    }

    fn x2_dot(&self) -> f64 {
        let pole = PoleState {
            x1: self.state.x1,
            x2: self.state.x2,
        };
        self.params.pole_acceleration(pole, self.u, self.d)
    }

    fn cart_position(&self) -> f64 {
        self.state.xc
    }

    fn cart_velocity(&self) -> f64 {
        self.state.vc
    }
}
