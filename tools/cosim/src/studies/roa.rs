//! Regions of attraction: the grid maps of the report, and the set of states from which any
//! controller can bring the pole upright under the force bound at all.
//!
//! # The recoverable set
//! With the force bounded by `|u| <= u_max` and a constant disturbance `d`, the pole subsystem
//! `x1' = x2`, `x2' = A(x1, x2) + B(x1) u + d` (eq. 1-3) has a saturated equilibrium on each side
//! of the upright: the angle `x1e` at which the full force that opposes the fall just holds the
//! pole, `A(x1e, 0) + B(x1e) u_s + d = 0`. Both are saddles. From a state beyond the stable
//! manifold of one of them the pole falls whatever the force; from a state between the two
//! manifolds the full opposing force turns it back, so the set that can be brought upright is the
//! strip between them (the null-controllable region of a planar anti-stable system with a bounded
//! input; T. Hu, Z. Lin, *Control Systems with Actuator Saturation*, 2001, ch. 2). The manifolds
//! are integrated backwards in time from each saddle along its stable eigenvector, with RK4 at
//! 0.1 ms. A controller's region can only be a part of this set; its share of the set is the
//! figure that compares controllers, the share of a grid mostly measures the grid.

use crate::baselines::ControllerKind;
use crate::import::Fmu;
use crate::studies::sweep::{self, Sweep};
use anyhow::Result;
use prnn_abc::model::{ModelParams, PoleState};
use serde::Serialize;
use std::f64::consts::FRAC_PI_2;

/// One region-of-attraction map.
#[derive(Debug, Clone, Serialize)]
pub struct RoaMap {
    /// The controller's name.
    pub controller: String,
    /// The controller's model error (its m_c, m, l are 1 + this times the plant's).
    pub model_error: f64,
    /// The constant disturbance in rad/s^2.
    pub disturbance: f64,
    /// Initial angles in rad (columns).
    pub x1: Vec<f64>,
    /// Initial rates in rad/s (rows).
    pub x2: Vec<f64>,
    /// `balanced[row][column]`: the run from `(x1[column], x2[row])` is balanced within 5 s.
    pub balanced: Vec<Vec<bool>>,
    /// `recoverable[row][column]`: the state lies in the recoverable set.
    pub recoverable: Vec<Vec<bool>>,
    /// Fraction of the grid balanced.
    pub fraction: f64,
    /// Balanced cells of the recoverable set over its cells.
    pub share_of_recoverable: f64,
    /// Balanced cells outside the recoverable set (0 unless the set is computed wrongly, or a
    /// cell lies on its boundary).
    pub balanced_outside: usize,
}

/// Runs the grid `x1s` x `x2s` (rad, rad/s) for `controller` with `model_error` and a constant
/// disturbance `d` (rad/s^2) at the bound `u_max` (N), each run `stop_time` s long on the analytic
/// plant; a cell is balanced if the pole is within 0.02 rad of the upright for good within 5 s.
#[allow(clippy::too_many_arguments)]
pub fn grid_map(
    controller: ControllerKind,
    model_error: f64,
    d: f64,
    u_max: f64,
    x1s: &[f64],
    x2s: &[f64],
    stop_time: f64,
    fmu: Option<&Fmu>,
    bar: Option<&indicatif::ProgressBar>,
) -> Result<RoaMap> {
    let list = |v: &[f64]| {
        let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        format!("[{}]", items.join(", "))
    };
    let text = format!(
        "[parameters]\ncontroller = \"{}\"\nmodel_error = {model_error:?}\ndisturbance_constant = {d:?}\nu_max = {u_max:?}\nstop_time = {stop_time:?}\nx1 = {}\nx2 = {}\n",
        controller.name(),
        list(x1s),
        list(x2s)
    );
    let sw = Sweep::parse(&text)?;
    let ids: Vec<usize> = (0..sw.len()).collect();
    let outcomes = sweep::run_ids(&sw, &ids, fmu, None, bar)?;
    // A grid varies its last parameter fastest: x2 (after x1 in the parameters' order), so run
    // i1 * n2 + i2 starts from (x1s[i1], x2s[i2]).
    let n2 = x2s.len();
    let balanced: Vec<Vec<bool>> = (0..n2)
        .map(|i2| {
            (0..x1s.len())
                .map(|i1| {
                    let (_, o) = &outcomes[i1 * n2 + i2];
                    !o.fell && o.balance_time <= 5.0
                })
                .collect()
        })
        .collect();
    let set = RecoverableSet::new(&ModelParams::default(), u_max, d);
    let recoverable: Vec<Vec<bool>> = x2s
        .iter()
        .map(|&x2| x1s.iter().map(|&x1| set.contains(x1, x2)).collect())
        .collect();
    let cells = |f: &dyn Fn(bool, bool) -> bool| {
        balanced
            .iter()
            .flatten()
            .zip(recoverable.iter().flatten())
            .filter(|(&b, &r)| f(b, r))
            .count()
    };
    let total = x1s.len() * n2;
    let in_set = cells(&|_, r| r);
    Ok(RoaMap {
        controller: controller.name().to_string(),
        model_error,
        disturbance: d,
        x1: x1s.to_vec(),
        x2: x2s.to_vec(),
        fraction: cells(&|b, _| b) as f64 / total as f64,
        share_of_recoverable: cells(&|b, r| b && r) as f64 / in_set.max(1) as f64,
        balanced_outside: cells(&|b, r| b && !r),
        balanced,
        recoverable,
    })
}

/// The strip between the stable manifolds of the two saturated equilibria (see the module
/// documentation).
#[derive(Debug, Clone)]
pub struct RecoverableSet {
    /// The saturated equilibrium angles, left and right, in rad.
    pub equilibria: (f64, f64),
    /// The right saddle's stable manifold, points `(x1, x2)` sorted by `x1`: the upper boundary.
    pub upper: Vec<(f64, f64)>,
    /// The left saddle's stable manifold, sorted by `x1`: the lower boundary.
    pub lower: Vec<(f64, f64)>,
}

impl RecoverableSet {
    /// The set for the plant `model` under `|u| <= u_max` (N) and the constant disturbance `d`
    /// (rad/s^2).
    pub fn new(model: &ModelParams, u_max: f64, d: f64) -> Self {
        let accel = |x1: f64, x2: f64, u: f64| {
            let p = PoleState { x1, x2 };
            model.a(p) + model.b(p) * u + d
        };
        // The force that opposes a fall to positive angles: B u < 0.
        let b0 = model.b(PoleState { x1: 0.0, x2: 0.0 });
        let u_right = -b0.signum() * u_max;
        let right = bisect(|x| accel(x, 0.0, u_right), 0.0, FRAC_PI_2 - 1e-9);
        let left = bisect(|x| accel(x, 0.0, -u_right), -FRAC_PI_2 + 1e-9, 0.0);
        let manifold = |x1e: f64, u: f64| {
            let eps = 1e-6;
            let j21 = (accel(x1e + eps, 0.0, u) - accel(x1e - eps, 0.0, u)) / (2.0 * eps);
            let s = j21.max(0.0).sqrt();
            let mut points = vec![(x1e, 0.0)];
            for dir in [-1.0, 1.0] {
                let delta = 1e-7;
                let mut z = (x1e + dir * delta, -dir * delta * s);
                let h = 1e-4;
                // Backwards in time: z' = -f(z).
                let f = |z: (f64, f64)| (-z.1, -accel(z.0, z.1, u));
                for _ in 0..400_000 {
                    if z.0.abs() >= FRAC_PI_2 || z.1.abs() > 100.0 {
                        break;
                    }
                    points.push(z);
                    let k1 = f(z);
                    let k2 = f((z.0 + 0.5 * h * k1.0, z.1 + 0.5 * h * k1.1));
                    let k3 = f((z.0 + 0.5 * h * k2.0, z.1 + 0.5 * h * k2.1));
                    let k4 = f((z.0 + h * k3.0, z.1 + h * k3.1));
                    z = (
                        z.0 + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
                        z.1 + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
                    );
                }
            }
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            points
        };
        Self {
            equilibria: (left, right),
            upper: manifold(right, u_right),
            lower: manifold(left, -u_right),
        }
    }

    /// The upper boundary at `x1` (rad) in rad/s: `+inf` left of the manifold's end, `-inf`
    /// right of it.
    pub fn upper_at(&self, x1: f64) -> f64 {
        interpolate(&self.upper, x1, f64::INFINITY, f64::NEG_INFINITY)
    }

    /// The lower boundary at `x1` (rad) in rad/s: `+inf` left of the manifold's end, `-inf`
    /// right of it.
    pub fn lower_at(&self, x1: f64) -> f64 {
        interpolate(&self.lower, x1, f64::INFINITY, f64::NEG_INFINITY)
    }

    /// Whether the state `(x1, x2)` (rad, rad/s) can be brought upright.
    pub fn contains(&self, x1: f64, x2: f64) -> bool {
        x1.abs() < FRAC_PI_2 && x2 < self.upper_at(x1) && x2 > self.lower_at(x1)
    }
}

fn bisect(g: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let g_lo = g(lo);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (g(mid) < 0.0) == (g_lo < 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Linear interpolation in `points` (sorted by x); `before` left of the first point, `after`
/// right of the last.
fn interpolate(points: &[(f64, f64)], x: f64, before: f64, after: f64) -> f64 {
    match points.iter().position(|p| p.0 >= x) {
        None => after,
        Some(0) if x < points[0].0 => before,
        Some(0) => points[0].1,
        Some(i) => {
            let (a, b) = (points[i - 1], points[i]);
            a.1 + (b.1 - a.1) * (x - a.0) / (b.0 - a.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use prnn_abc::plant::{AnalyticPlant, Plant};
    use prnn_abc::CartPoleState;

    #[test]
    fn the_saturated_equilibria_hold_the_pole_at_full_force() {
        // At the default model and 10 N: tan x1e = u_max / (g (m_c + m)) for d = 0 (ERRATA 8).
        let set = RecoverableSet::new(&ModelParams::default(), 10.0, 0.0);
        let expected = (10.0f64 / (9.8 * 1.1)).atan();
        assert!(
            (set.equilibria.1 - expected).abs() < 1e-9,
            "{:?}",
            set.equilibria
        );
        assert!((set.equilibria.0 + expected).abs() < 1e-9);
        // Symmetric without a disturbance; a positive d moves both to the left.
        assert!((set.upper_at(0.0) + set.lower_at(0.0)).abs() < 1e-6);
        let pushed = RecoverableSet::new(&ModelParams::default(), 10.0, 1.0);
        assert!(pushed.equilibria.1 < set.equilibria.1 && pushed.equilibria.0 < set.equilibria.0);
    }

    /// Full opposing force from just inside the boundary turns the pole back; from just outside
    /// it falls: an RK4 run of the analytic plant (the project's plant, not this module's
    /// integrator) on either side of the upper boundary.
    #[test]
    fn the_boundary_separates_states_full_force_saves_from_states_it_does_not() {
        let model = ModelParams::default();
        for d in [0.0, 1.0] {
            let set = RecoverableSet::new(&model, 10.0, d);
            let u = -model.b(PoleState { x1: 0.0, x2: 0.0 }).signum() * 10.0;
            for x1 in [-0.8, -0.3, 0.0, 0.4] {
                let w = set.upper_at(x1);
                for (x2, saved) in [(w - 0.05, true), (w + 0.05, false)] {
                    let state = CartPoleState {
                        x1,
                        x2,
                        ..CartPoleState::default()
                    };
                    let mut plant = AnalyticPlant::new(model, state, 4);
                    plant.set_force(u);
                    plant.set_disturbance(d);
                    // Saved: the rate turns negative before the pole passes the equilibrium.
                    let mut turned = false;
                    for _ in 0..20_000 {
                        plant.step(1e-3);
                        if plant.x2() < 0.0 && plant.x1() < set.equilibria.1 {
                            turned = true;
                            break;
                        }
                        if plant.x1() > FRAC_PI_2 {
                            break;
                        }
                    }
                    assert_eq!(turned, saved, "d = {d}, ({x1}, {x2}), boundary {w}");
                    assert_eq!(set.contains(x1, x2), saved);
                }
            }
        }
    }
}
#[cfg(test)]
mod independent {
    /// The figures of an independent rebuild of the plant (filed with the comparison issue):
    /// |x2| < 3.39 rad/s at x1 = 0, and 543 of the 31 x 31 cells of the report's grid.
    #[test]
    fn the_set_matches_an_independent_computation() {
        let set = super::RecoverableSet::new(&prnn_abc::ModelParams::default(), 10.0, 0.0);
        assert!(
            (set.upper_at(0.0) - 3.39).abs() < 0.005,
            "{}",
            set.upper_at(0.0)
        );
        let mut cells = 0;
        for i in 0..31 {
            for j in 0..31 {
                let x1 = -1.2 + 2.4 * f64::from(i) / 30.0;
                let x2 = -4.0 + 8.0 * f64::from(j) / 30.0;
                cells += usize::from(set.contains(x1, x2));
            }
        }
        assert_eq!(cells, 543);
    }
}
