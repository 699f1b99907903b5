//! PRNN-ABC: projection recurrent neural network based adaptive backstepping control of a single
//! inverted pendulum on a cart, after Sarbaz, with the corrections listed in the project's errata.
//!
//! The pure modules ([`model`], [`backstepping`], [`qp`], [`prnn`], [`rls`], [`controller`],
//! [`plant`]) have no FFI and know nothing of FMI; the FMU (crate `prnn-abc-fmu`) serves them
//! through the generic FMI layer (crate `fmi-export`).
//!
//! The crate is `no_std` without its default feature `std`, and needs no allocator: the same
//! code runs in the FMUs and on a microcontroller (`firmware/`, [`sil`]). With `std` the only
//! difference is nalgebra's own `std` feature.
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

pub mod backstepping;
pub mod controller;
pub mod error;
pub mod inputs;
pub mod limits;
pub mod math;
pub mod model;
pub mod observer;
pub mod plant;
pub mod prnn;
pub mod qp;
pub mod rls;
pub mod sil;
pub mod sim;

pub use controller::{
    AccelerationSource, Controller, ControllerParams, ForceSource, Inputs, Outputs, PhiStart,
};
pub use error::ParamError;
pub use model::{CartPoleState, ModelParams, PoleState};
pub use plant::{AnalyticPlant, Plant};
