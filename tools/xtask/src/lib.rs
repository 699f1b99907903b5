//! The chores of the prnn-abc workspace, above the master (`prnn-cosim`), which never uses them:
//! packaging the FMUs for every platform ([`package`]) with their FMI-LS-REF reference results
//! ([`reference`]) and the shipped SSP files, and the soak run ([`soak`]).
#![warn(missing_docs)]

pub mod package;
pub mod reference;
pub mod soak;
