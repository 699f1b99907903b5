//! The generic FMI layer: one implementation of FMI 2.0 and FMI 3.0 Co-Simulation that serves
//! every model of the workspace.
//!
//! A model implements [`CoSimModel`] over its variable table ([`model`]) and never sees a C type
//! or an FMI version. What does not depend on the version lives once: the table types, opaque
//! handles ([`handles`]), the instance with its guard and step checks ([`instance`]), batch
//! get/set with commit-on-success ([`access`]), the life-cycle states ([`lifecycle`]), FMU-state
//! snapshots with their encoding ([`snapshot`]) and an instance's FMU states ([`fmu_states`]). [`fmi2`] and [`fmi3`] hold only what differs: C types, call-sequence tables,
//! the exported functions ([`export_fmi2!`], [`export_fmi3!`]).
#![warn(missing_docs)]

pub mod access;
pub mod codec;
pub mod fmi2;
pub mod fmi3;
pub mod fmu_states;
pub mod handles;
pub mod instance;
pub mod lifecycle;
pub mod model;
pub mod snapshot;

pub use instance::{State, Status};
pub use model::*;
