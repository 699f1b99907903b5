//! fmi-import, the FMI 2.0 and FMI 3.0 Co-Simulation importer of prnn-cosim: checks an FMU
//! from its archive's bytes as hostile ([`inspect`]: the zip archive within [`ImportLimits`],
//! the model description before and while it is parsed, FMI 2.0 with fmi-schema and FMI 3.0
//! with serde, see [`fmi3_description`], and the header of this platform's binary), unzips it,
//! loads the binary with libloading ([`Fmu::load`]) and drives instances through one interface
//! whatever the version. The FMU's messages reach the user through a logger; an error status
//! becomes an `Err` carrying the FMU's message. SSP files are checked the same way
//! ([`ssp::inspect`]). Floors from the bottom: [`cleanup`] and [`archive`]; [`xml_check`],
//! [`binary`] and [`start`]; the model descriptions; [`ssp`] and the loaded FMU.
#![warn(missing_docs)]

pub mod archive;
pub mod binary;
pub mod cleanup;
pub mod description;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod logger;
pub mod model_description;
pub mod ssp;
pub mod start;
pub mod xml_check;

pub use archive::ImportLimits;
pub use description::{inspect, Description};

pub use instance::*;
pub use logger::{status_name, LogMessage, LogSink};
pub use model_description::*;
