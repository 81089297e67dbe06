//! Outputs: JSON records and plots. Writers read run and plan records only; they never
//! reach back into the algorithms. Every file is written to a temporary name in the same
//! directory and renamed, so a reader never sees a half-written file.

#[cfg(feature = "plots")]
pub mod charts;
#[cfg(feature = "plots")]
pub mod compare;
pub mod html;
#[cfg(feature = "mcap")]
pub mod mcap;
#[cfg(feature = "plots")]
pub mod plot;

pub use crate::files::{write_atomic, write_json};
