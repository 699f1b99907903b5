//! Sweeps: many closed-loop runs described by a TOML file, run in parallel, optionally as one
//! shard of a batch job, and the merge of shards.
//!
//! ```toml
//! description = "what the sweep shows"
//! # Without `runs`: a grid, every combination of the lists below (the last key varies fastest).
//! # With `runs` (and `seed`): a seeded random sample of `runs` draws; a list of numbers is then
//! # a uniform choice among its values and { min = .., max = .. } a uniform draw, while a list of
//! # names (controller, plant) is crossed with the sample: every draw runs with each of them.
//! runs = 10000
//! seed = 1
//!
//! [parameters]          # a value (fixed), a list, or { min, max } (samples only)
//! controller = ["prnn-abc", "exact-qp"]
//! plant = "analytic"    # analytic or rapier
//! x1 = { min = -0.5, max = 0.5 }
//!
//! [tuning.lqr]          # optional: fixed values for one controller's runs only
//! lqr_r = 0.949
//! [tuning.prnn-abc]
//! c1 = 3.0
//! c2 = 3.0
//! ```
//!
//! A `[tuning.<controller>]` table replaces, in that controller's runs only, the values of the
//! parameters it names (numbers, not `controller` or `plant`), after the draw: the drawn values
//! of every other parameter are the same as without it, so controllers tuned to different gains
//! still meet the same draws. `runs.csv` shows the values each run used.
//!
//! The parameters, in the order of the columns of `runs.csv`, with their defaults:
//! `controller` (`prnn-abc`, see [`crate::baselines`]), `plant` (`analytic`), `x1` (0.2 rad),
//! `x2` (0 rad/s), `model_error` (0: the controller's `m_c`, `m`, `l` are `1 + model_error`
//! times the plant's), `u_max` (10 N; the bound is `[-u_max, u_max]`), `c1`, `c2` (5 1/s),
//! `prnn_rate` (1000 1/s), `step_size` (0.001 s), `disturbance` (0 rad/s^2: the amplitude of
//! `d = disturbance sin(disturbance_omega t)`), `disturbance_omega` (2 rad/s), `stop_time` (10 s),
//! `analytic_substeps` (4), `model_error_m_c`, `model_error_m`, `model_error_l` (0: each scales
//! one parameter of the controller's model by `1 + e` on top of `model_error`, so that
//! `m/(m_c+m)` is wrong too), `disturbance_constant` (0 rad/s^2: a constant `d` from t = 0; not
//! with `disturbance`), `noise_x1` (0 rad), `noise_x2` (0 rad/s), `noise_x2_dot` (0 rad/s^2: the
//! standard deviations of white Gaussian noise on what the controller measures), `delay` (0: whole
//! communication steps by which the measurement lags) and `acceleration_source` (0: the
//! estimators' finite difference, 1: the measured `x2_dot`), `lqr_r` (0.01 1/N^2: the force
//! weight of the `lqr` and `mpc` baselines, see [`crate::baselines::linear::Weights`]), `actuator_lag` (0 s:
//! the time constant of a first-order lag between the command and the force on the cart) and
//! `cart_friction` (0 N: a Coulomb friction force at the cart, smoothed as `F_c tanh(vc / v_s)`
//! with `v_s = 1e-3 m/s`); the last two are dynamics no controller models, on the analytic plant
//! only (the scenario's `plant.actuator_lag` and `plant.cart_friction`, see
//! [`crate::master::unmodelled`]; a rapier run with either nonzero is an error).
//!
//! The values of a sample's draw are drawn one parameter after the other in this order, one
//! number each whether the parameter varies or not, so a parameter appended at the end leaves
//! every earlier column of every run as it was.
//!
//! The noise of a sample's draw is seeded from `(seed, draw)`, so every controller of a draw sees
//! the same noise sequence; in a grid every run sees the sequence of seed 0.
//!
//! In a sample with `C` combinations of the name lists, run `i` is draw `i / C` with combination
//! `i mod C`; a draw's values come from a generator seeded with `(seed, draw)` only, so a run is
//! the same whichever shard or thread runs it, and every controller sees the same draws. Shard
//! `K/N` holds the runs with `(i + floor(i / N)) mod N = K`: every part gets the same number of
//! runs (to one), and since the assignment shifts by one every `N` ids, a part does not hold
//! one controller only when the number of controllers divides `N`.
//!
//! A sweep that is killed loses nothing: each run's row is written as the run ends, whole, to
//! `runs.partial.csv` ([`partial`]), and the same command with `--resume` runs only the runs
//! that are missing; `runs.csv` and `summary.json` are written at the end, each through a
//! temporary name renamed into place when whole, so a folder never holds a `runs.csv` that
//! looks complete and is not. A crash inside a third-party FMU (a segfault in `doStep`) takes
//! the process down with it: `--resume` is then the way back.

mod execute;
mod file;
mod merge;
pub mod partial;
mod results;
mod shard;

pub use execute::*;
pub use file::*;
pub use merge::*;
pub use results::*;
pub use shard::*;
