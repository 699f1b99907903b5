//! PRNN-ABC: projection recurrent neural network based adaptive backstepping control of a single
//! inverted pendulum on a cart, after Sarbaz, with the corrections listed in the project's errata.
//!
//! The pure modules ([`model`], [`backstepping`], [`qp`], [`prnn`], [`rls`], [`controller`],
//! [`plant`]) have no FFI. The FMI layer is built on top of them.
#![warn(missing_docs)]

pub mod backstepping;
pub mod codec;
pub mod controller;
pub mod cosim;
pub mod error;
pub mod fmi2;
pub mod model;
pub mod plant;
pub mod prnn;
pub mod prnn_fmu;
pub mod qp;
pub mod rls;
pub mod sim;

pub use controller::{AccelerationSource, Controller, ControllerParams, Inputs, Outputs, PhiStart};
pub use error::ParamError;
pub use model::{CartPoleState, ModelParams, PoleState};
pub use plant::{AnalyticPlant, Plant};

#[cfg(feature = "fmi2-export")]
export_fmi2!(crate::prnn_fmu::PrnnAbcModel);
