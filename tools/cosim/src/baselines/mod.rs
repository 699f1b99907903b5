//! One controller interface for the master, [`ControlLaw`], and the controllers behind it:
//! PRNN-ABC through its packaged FMU and the baselines computed in the master, grouped by what
//! they know ([`Knowledge`]).
//!
//! | name | knows | law |
//! |---|---|---|
//! | `prnn-abc-no-rls` | fixed model | the FMU without adaptation (`rls_mode = 0`) |
//! | `exact-qp` | fixed model | `clip(-P/Q)`, the exact QP minimiser the network converges to (eq. 19-23, ERRATA B.3) |
//! | `saturated-backstepping` | fixed model | `clip(-E/B)`, the QP's minimiser for `R = 0` (ERRATA 11, B.3) |
//! | `lqr` | fixed model | `u = clip(u_ff - K z)` on the linearised pole, `K` from the discrete Riccati equation |
//! | `mpc` | fixed model | constrained linear MPC on the same model, Clarabel every period (see [`Mpc`]) |
//! | `prnn-abc-dob` | + disturbance estimate | the FMU with the disturbance estimate alone (`rls_mode = 4`) |
//! | `exact-qp-dob` | + disturbance estimate | `exact-qp` with `A + d-hat` |
//! | `lqr-dob` | + disturbance estimate | `lqr` with the feedforward `-d-hat / b` |
//! | `mpc-dob` | + disturbance estimate | offset-free `mpc`: its prediction carries `d-hat` |
//! | `prnn-abc` | + parameter adaptation | the FMU at its default, the informed estimator (`rls_mode = 5`): `theta2`, `theta3` identified with a prior at the model, `d-hat` as in `prnn-abc-dob` |
//! | `prnn-abc-disturbance-rls` | + parameter adaptation | the FMU with the disturbance RLS (`rls_mode = 3`): `d-hat` and `theta2`, `theta3` in one RLS |
//! | `prnn-abc-robust` | + parameter adaptation | the FMU with the robust estimator (`rls_mode = 2`), no `d-hat` |
//! | `prnn-abc-paper-rls` | + parameter adaptation | the FMU with the paper's estimator (`rls_mode = 1`, eq. 36-40, ERRATA 14-16), no `d-hat` |
//! | `lqr-adaptive` | + parameter adaptation | certainty-equivalence `lqr-dob`: the LQR redesigned on `prnn-abc`'s informed estimates `theta-hat`, with its `d-hat` (see [`LqrAdaptive`]) |
//!
//! Every controller reads the scenario's `[controller]` table the one way the FMU does: the
//! start values are decoded by the FMU's own variable table (crate `prnn-abc-fmu`: its names,
//! types, defaults, the ranges of [`prnn_abc::limits`], and the FMU's check of the whole set,
//! e.g. `u_min < u_max`), so a value is accepted or refused alike by the FMU and by every
//! baseline, with the same message naming the variable ([`controller_params`]).
//!
//! The baselines but `lqr-adaptive` use the controller's model as the scenario gives it (the `[controller]` keys
//! `g`, `m_c`, `m`, `l`, the gains `c1`, `c2`, the weights `T`, `R` and the bounds `u_min`,
//! `u_max`; missing keys take the FMU's defaults) and never adapt it. The `-dob` baselines take
//! `d-hat` from [`prnn_abc::observer::DisturbanceObserver`], the disturbance estimate of
//! `rls_mode = 3` with the parameters held at the model (the same code, random walk, `q`, `p0`
//! and acceleration source: the `[controller]` keys `rls_disturbance_drift`, `rls_p0`,
//! `acceleration_source`). `lqr-adaptive` runs the controller crate's informed estimator
//! (`rls_mode = 5`, with the `[controller]` keys `rls_p0`, `rls_disturbance_drift`, `rls_noise`,
//! `rls_prior_spread`, `rls_identification_drift`, `rls_jump_threshold`), fed as the FMU feeds it.

pub mod adaptive;
pub mod backstepping;
pub mod fmu;
pub mod law;
pub mod linear;
pub mod lqr;
pub mod make;
pub mod mpc;

pub use adaptive::*;
pub use backstepping::*;
pub use fmu::*;
pub use law::*;
pub use lqr::*;
pub use make::*;
pub use mpc::*;
