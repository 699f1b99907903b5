//! The test harness shared by the FMU crates' tests (the plants', and PrnnAbc's input and output
//! batches): [`harness`] drives any model through the FMI 2.0 or the FMI 3.0 functions of the
//! generic layer (in process), with FMU states; [`model_structure`] checks what a model's
//! generated modelDescription.xml declares of its outputs. Used as a dev-dependency only.
#![warn(missing_docs)]

pub mod harness;
pub mod model_structure;
